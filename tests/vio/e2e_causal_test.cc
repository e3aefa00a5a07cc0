// The fixed-lag estimate against its causal twin: the same back end with every keyframe kept in
// the window (no marginalization: iSAM2 on all the factors so far). The per-keyframe estimate
// a front end gets can use only the measurements up to its keyframe, so the full window's
// per-keyframe estimate is the best any causal estimator of these factors reaches, and what
// the fixed-lag window approximates: they must agree. (Against the full-batch optimum, which
// also uses every later measurement, the per-keyframe estimate is 1.0-2.8x worse on these
// sequences for both, measured with tools/accuracy_table.sh: that gap is causality, not the
// window.)
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/spline_trajectory.h"
#include "tests/support/data_path.h"
#include "vio/tools/replay.h"

namespace canopy::vio {
namespace {

constexpr double kDurationS = 30.0;

// A sequence simulated along a EuRoC ground truth (../shared/data/openvins_euroc_mav/), with a
// simulated IMU or (imu_file not empty) the recorded one.
Expected<datasets::Simulator> simulate(const std::string& truth_file, const std::string& imu_file,
                                       std::uint64_t seed) {
  const datasets::SimulatorConfig config;  // EuRoC-like cameras: 1 px, 1 % outliers
  if (!imu_file.empty()) {
    return datasets::simulateRecording(truth_file, imu_file, config, seed, kDurationS);
  }
  Expected<std::vector<datasets::StampedPose>> poses = datasets::readTrajectoryFile(truth_file);
  if (!poses.isOk()) return poses.status();
  Expected<datasets::SplineTrajectory> spline = datasets::SplineTrajectory::fit(
      *poses, static_cast<std::int64_t>(config.knot_spacing_s * 1e9),
      static_cast<std::int64_t>(config.max_gap_s * 1e9));
  if (!spline.isOk()) return spline.status();
  return datasets::Simulator::create(std::move(spline).value(), config, seed, kDurationS);
}

struct Twins {
  ReplaySummary fixed_lag, full_window;
};

// Replays one simulation twice with `config`: as it is, and with the window longer than the
// sequence.
Twins replayTwins(const std::string& truth_rel, const std::string& imu_rel,
                  const std::string& config, std::uint64_t seed) {
  Twins twins;
  const std::string imu_path = imu_rel.empty() ? "" : canopy::test::dataPath(imu_rel);
  Expected<datasets::Simulator> sim = simulate(canopy::test::dataPath(truth_rel), imu_path, seed);
  EXPECT_TRUE(sim.isOk()) << sim.status().toString();
  if (!sim.isOk()) return twins;
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() /
      ("canopy_vio_causal_" +
       std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
  std::filesystem::remove_all(dir);
  datasets::Simulator simulator = std::move(sim).value();
  const Expected<datasets::SimulationStats> stats =
      datasets::writeSimulationEuroc(&simulator, dir.string());
  EXPECT_TRUE(stats.isOk()) << stats.status().toString();
  Expected<BackendParams> params = loadBackendParams(std::string(CANOPY_CONFIG_DIR) + config);
  EXPECT_TRUE(params.isOk()) << params.status().toString();
  if (!stats.isOk() || !params.isOk()) return twins;
  BackendParams full = *params;
  full.lag_s = kDurationS + 1.0;
  full.lag_keyframes = 0;
  for (auto [p, out] : {std::pair{&*params, &twins.fixed_lag}, {&full, &twins.full_window}}) {
    ReplayOptions o;
    o.dataset = dir.string();
    o.params = p;
    Expected<ReplaySummary> s = runReplay(o);
    EXPECT_TRUE(s.isOk()) << s.status().toString();
    if (s.isOk()) *out = std::move(s).value();
  }
  std::filesystem::remove_all(dir);
  std::printf(
      "{\"test\": \"%s\", \"keyframes\": %d, \"ate_rmse_m\": %.5f, \"full_window_ate_rmse_m\": "
      "%.5f, \"ratio\": %.3f}\n",
      ::testing::UnitTest::GetInstance()->current_test_info()->name(), twins.fixed_lag.keyframes,
      twins.fixed_lag.ate_rmse_m, twins.full_window.ate_rmse_m,
      twins.fixed_lag.ate_rmse_m / twins.full_window.ate_rmse_m);
  return twins;
}

// Same keyframes, no failures, and the per-keyframe ATE within 5 % of the full window's. A
// window that loses information fails it: a 1 s window (5 keyframes) gives 0.0099 m against
// 0.0067 m on MH_01 (+48 %), 0.0249 m against 0.0223 m on V1_02 (+12 %).
void expectTwins(const Twins& t) {
  ASSERT_TRUE(t.fixed_lag.has_groundtruth);
  ASSERT_TRUE(t.full_window.has_groundtruth);
  EXPECT_EQ(t.fixed_lag.keyframes, 150);  // 30 s at one keyframe per 0.2 s
  EXPECT_EQ(t.full_window.keyframes, t.fixed_lag.keyframes);
  EXPECT_EQ(t.fixed_lag.failed_keyframes, 0);
  EXPECT_EQ(t.full_window.failed_keyframes, 0);
  EXPECT_NEAR(t.fixed_lag.ate_rmse_m, t.full_window.ate_rmse_m, 0.05 * t.full_window.ate_rmse_m);
}

// Measured: 0.0066 m (fixed-lag) / 0.0067 m (full window); the batch optimum 0.0024 m.
TEST(VioE2eCausal, FixedLagOnlineEqualsTheFullWindowOnMH01) {
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/MH_01_easy.txt");
  expectTwins(replayTwins("openvins_euroc_mav/MH_01_easy.txt", "", "/backend/euroc.yaml", 1));
}

// The recorded IMU, where the per-keyframe estimate is furthest from the batch optimum
// (1.65x). Measured: 0.0225 m / 0.0223 m; the batch optimum 0.0136 m.
TEST(VioE2eCausal, FixedLagOnlineEqualsTheFullWindowOnV1_02WithRecordedImu) {
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_02_medium.csv");
  CANOPY_SKIP_IF_NO_DATA("euroc_real_imu/V1_02_medium_imu0.csv");
  expectTwins(replayTwins("openvins_euroc_mav/V1_02_medium.csv",
                          "euroc_real_imu/V1_02_medium_imu0.csv", "/backend/euroc_real.yaml", 1));
}

}  // namespace
}  // namespace canopy::vio
