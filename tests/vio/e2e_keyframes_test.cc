// Keyframe selection end to end (issue 17, section 3): the adaptive policy of
// config/backend/euroc_adaptive.yaml against the fixed 0.2 s interval (the defaults), on
// sequences simulated along six EuRoC ground-truth trajectories (../shared/data/
// openvins_euroc_mav/; EuRoC-like sensors, the simulator's IMU), in memory. Per sequence:
// keyframes per second, ATE (position+yaw alignment, at the keyframes), p50/p99 update time.
// The adaptive policy must make no more keyframes per second on any sequence and be no worse
// in ATE over the sequences (mean over sequences and seeds, within 5 %).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "datasets/simulator/simulation_writer.h"
#include "tests/support/data_path.h"
#include "tests/vio/sim_driver.h"
#include "vio/backend/backend_params.h"

namespace canopy::vio {
namespace {

constexpr double kDurationS = 30.0;  // of each sequence, from its start
const std::vector<std::uint64_t> kSeeds = {1, 2, 3, 4, 5, 6};
const char* const kSequences[] = {"V1_02_medium.csv", "V1_03_difficult.csv", "V2_01_easy.csv",
                                  "V2_02_medium.csv", "MH_01_easy.txt",      "MH_03_medium.txt"};

struct PolicyResult {
  double keyframes_per_s = 0.0;
  double ate_m = 0.0;  // mean over the seeds
  double p50_ms = 0.0, p99_ms = 0.0;  // over all keyframes of all seeds
};

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

PolicyResult runPolicy(const datasets::SplineTrajectory& trajectory, const BackendParams& params) {
  PolicyResult r;
  std::vector<double> ms;
  int keyframes = 0;
  for (std::uint64_t seed : kSeeds) {
    datasets::Simulator sim =
        datasets::Simulator::create(trajectory, datasets::SimulatorConfig(), seed, kDurationS)
            .value();
    const test::SimRun run = test::runSimulation(&sim, params);
    EXPECT_FALSE(std::isnan(run.ate_rmse_m));
    r.ate_m += run.ate_rmse_m / static_cast<double>(kSeeds.size());
    keyframes += static_cast<int>(run.outputs.size());
    for (const KeyframeOutput& o : run.outputs) ms.push_back(o.stats.seconds_total * 1e3);
  }
  r.keyframes_per_s = keyframes / (kDurationS * static_cast<double>(kSeeds.size()));
  r.p50_ms = percentile(ms, 0.5);
  r.p99_ms = percentile(ms, 0.99);
  return r;
}

TEST(VioE2eKeyframes, AdaptiveNoWorseThanFixedAtNoMoreKeyframes) {
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_02_medium.csv");
  const BackendParams fixed;
  Expected<BackendParams> adaptive =
      loadBackendParams(std::string(CANOPY_CONFIG_DIR) + "/backend/euroc_adaptive.yaml");
  ASSERT_TRUE(adaptive.isOk()) << adaptive.status().toString();
  ASSERT_TRUE(adaptive->keyframeCriteria().early());
  double ate_fixed = 0.0, ate_adaptive = 0.0;
  for (const char* name : kSequences) {
    Expected<std::vector<datasets::StampedPose>> poses =
        datasets::readTrajectoryFile(canopy::test::dataPath(std::string("openvins_euroc_mav/") + name));
    ASSERT_TRUE(poses.isOk()) << poses.status().toString();
    const datasets::SimulatorConfig config;
    Expected<datasets::SplineTrajectory> trajectory = datasets::SplineTrajectory::fit(
        *poses, static_cast<std::int64_t>(config.knot_spacing_s * 1e9),
        static_cast<std::int64_t>(config.max_gap_s * 1e9));
    ASSERT_TRUE(trajectory.isOk()) << trajectory.status().toString();
    const PolicyResult f = runPolicy(*trajectory, fixed);
    const PolicyResult a = runPolicy(*trajectory, *adaptive);
    std::printf(
        "{\"test\": \"keyframe_policy\", \"sequence\": \"%s\", \"fixed\": {\"keyframes_per_s\": "
        "%.2f, \"ate_m\": %.4f, \"p50_ms\": %.2f, \"p99_ms\": %.2f}, \"adaptive\": "
        "{\"keyframes_per_s\": %.2f, \"ate_m\": %.4f, \"p50_ms\": %.2f, \"p99_ms\": %.2f}}\n",
        name, f.keyframes_per_s, f.ate_m, f.p50_ms, f.p99_ms, a.keyframes_per_s, a.ate_m,
        a.p50_ms, a.p99_ms);
    EXPECT_LE(a.keyframes_per_s, f.keyframes_per_s) << name;
    ate_fixed += f.ate_m / std::size(kSequences);
    ate_adaptive += a.ate_m / std::size(kSequences);
  }
  std::printf("{\"test\": \"keyframe_policy\", \"mean_ate_fixed_m\": %.4f, "
              "\"mean_ate_adaptive_m\": %.4f}\n",
              ate_fixed, ate_adaptive);
  EXPECT_LE(ate_adaptive, 1.05 * ate_fixed);
}

}  // namespace
}  // namespace canopy::vio
