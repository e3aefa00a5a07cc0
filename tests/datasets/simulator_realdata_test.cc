// The simulator driven by real recorded trajectories: the EuRoC V1_02 ground truth (200 Hz,
// Vicon) and OpenVINS's trajectories. The noise-free IMU integrates back to the ground truth
// (< 1 mm over 10 s windows, with a higher-order integrator: V1_02's angular accelerations
// make the per-sample zero-order hold itself drift by up to a few mm in 10 s, printed for the
// record) and the spline follows the recorded poses.
#include <gtest/gtest.h>

#include <cstdio>

#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"
#include "tests/datasets/sim_test_util.h"
#include "tests/support/data_path.h"

namespace canopy::datasets {
namespace {

using canopy::test::dataPath;

Expected<Simulator> simulateFile(const std::string& relative, const SimulatorConfig& config,
                                 double duration) {
  Expected<std::vector<StampedPose>> poses = readTrajectoryFile(dataPath(relative));
  if (!poses.isOk()) return poses.status();
  Expected<SplineTrajectory> traj = SplineTrajectory::fit(*poses, 100000000, 1000000000);
  if (!traj.isOk()) return traj.status();
  return Simulator::create(std::move(traj).value(), config, 7, duration);
}

TEST(SimulatorRealData, V102NoiseFreeImuIntegratesToGroundTruth) {
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_02_medium.csv");
  const SimulatorConfig config = test::noiseFreeConfig();
  Expected<Simulator> sim = simulateFile("openvins_euroc_mav/V1_02_medium.csv", config, 0.0);
  ASSERT_TRUE(sim.isOk()) << sim.status().toString();
  const test::SimulationRun run = test::runSimulation(std::move(sim).value());
  ASSERT_GT(run.steps.size(), 16000u);
  // 10 s windows (2000 samples) starting every 10 s.
  for (std::size_t start = 0; start + 2005 <= run.steps.size(); start += 2000) {
    const std::vector<SimulationStep> window(run.steps.begin() + start,
                                             run.steps.begin() + start + 2005);
    const test::DriftResult cubic =
        test::integrateInterpolatedAndCompare(window, 0.005, config.gravity, 8);
    const test::DriftResult zoh =
        test::integrateAndCompare(window, 0.005, config.gravity, test::integrateZeroOrderHold);
    const test::DriftResult euler =
        test::integrateAndCompare(window, 0.005, config.gravity, test::integrateEuler);
    EXPECT_LT(cubic.max_position_error, 1e-3) << "window at " << start * 0.005 << " s";
    EXPECT_LT(cubic.max_rotation_error, 1e-5) << "window at " << start * 0.005 << " s";
    std::printf(
        "V1_02 window %5.1f s: 10 s drift cubic+substeps %.3g m, per-sample "
        "zero-order hold %.3g m, first-order %.3g m\n",
        start * 0.005, cubic.max_position_error, zoh.max_position_error, euler.max_position_error);
  }
}

// The spline (0.1 s knots) follows the 200 Hz Vicon poses of V1_02 to within its smoothing.
TEST(SimulatorRealData, V102SplineFollowsTheRecordedPoses) {
  CANOPY_SKIP_IF_NO_DATA("openvins_euroc_mav/V1_02_medium.csv");
  Expected<std::vector<StampedPose>> poses =
      readTrajectoryFile(dataPath("openvins_euroc_mav/V1_02_medium.csv"));
  ASSERT_TRUE(poses.isOk());
  Expected<SplineTrajectory> traj = SplineTrajectory::fit(*poses, 100000000, 1000000000);
  ASSERT_TRUE(traj.isOk());
  double sq_pos = 0, sq_rot = 0;
  int n = 0;
  for (const StampedPose& p : *poses) {
    if (p.t_ns < traj->startNs() || p.t_ns > traj->endNs()) continue;
    const TrajectoryPoint x = traj->evaluate(p.t_ns);
    sq_pos += (x.T_w_b.translation() - p.T_w_b.translation()).squaredNorm();
    sq_rot += (p.T_w_b.rotation().inverse() * x.T_w_b.rotation()).log().squaredNorm();
    ++n;
  }
  const double rmse_pos = std::sqrt(sq_pos / n), rmse_rot = std::sqrt(sq_rot / n);
  std::printf("V1_02 spline vs Vicon: %d poses, RMSE %.4f m, %.3f deg\n", n, rmse_pos,
              rmse_rot * 57.29577951308232);
  EXPECT_GT(n, 16000);
  EXPECT_LT(rmse_pos, 0.01);
  EXPECT_LT(rmse_rot, 0.02);
}

// Every OpenVINS trajectory simulates, and its frames see features.
TEST(SimulatorRealData, OpenVinsTrajectoriesSimulate) {
  CANOPY_SKIP_IF_NO_DATA("openvins_sim");
  for (const char* name : {"tum_corridor1_512_16_okvis.txt", "tum_magistrale1_512_16_vinsmono.txt",
                           "udel_arl_short.txt", "udel_gore.txt", "udel_gore_zupt.txt"}) {
    SCOPED_TRACE(name);
    Expected<Simulator> sim =
        simulateFile(std::string("openvins_sim/") + name, SimulatorConfig(), 10.0);
    ASSERT_TRUE(sim.isOk()) << sim.status().toString();
    const test::SimulationRun run = test::runSimulation(std::move(sim).value());
    EXPECT_EQ(run.stats.imu_samples, 2000);
    EXPECT_EQ(run.stats.frames, 200);
    EXPECT_GT(run.stats.meanObservationsPerFrame(), 10.0);
  }
}

}  // namespace
}  // namespace canopy::datasets
