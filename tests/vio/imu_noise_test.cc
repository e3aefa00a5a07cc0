// canopy_imu_noise's estimator (vio/tools/imu_noise.h) on simulated IMUs whose densities are
// known: it must recover them.
#include "vio/tools/imu_noise.h"

#include <gtest/gtest.h>

#include <vector>

#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulator.h"

namespace canopy::vio {
namespace {

struct Recording {
  std::vector<datasets::ImuSample> imu;
  std::vector<datasets::GroundTruthState> truth;
};

Recording simulate(datasets::SplineTrajectory traj, const datasets::SimulatorConfig& config,
                   double duration_s, std::uint64_t seed) {
  Recording rec;
  Expected<datasets::Simulator> sim =
      datasets::Simulator::create(std::move(traj), config, seed, duration_s);
  EXPECT_TRUE(sim.isOk()) << sim.status().toString();
  if (!sim.isOk()) return rec;
  datasets::Simulator simulator = std::move(sim).value();
  datasets::SimulationStep step;
  while (simulator.next(&step)) {
    rec.imu.push_back(step.imu);
    rec.truth.push_back(step.state);
  }
  return rec;
}

// Densities several times the datasheet's, as the real EuRoC IMU shows, and random walks
// large enough that the 2 s windows are dominated by them (the estimator must separate the
// two): σ_bg²·T²/3 is 5x σ_g² at T = 2 s for the gyro, 3x for the accelerometer.
datasets::SimulatorConfig noisyConfig() {
  datasets::SimulatorConfig c;
  c.gyro_noise_density = 1.0e-3;
  c.gyro_random_walk = 2.0e-3;
  c.acc_noise_density = 2.0e-2;
  c.acc_random_walk = 3.0e-2;
  return c;
}

TEST(ImuNoise, RecoversDensitiesAndRandomWalksOnAMovingTrajectory) {
  const datasets::SimulatorConfig config = noisyConfig();
  const double duration = 300.0;
  Expected<datasets::SplineTrajectory> traj = datasets::proceduralTrajectory(
      "lissajous", duration + 1.0, static_cast<std::int64_t>(config.knot_spacing_s * 1e9));
  ASSERT_TRUE(traj.isOk());
  const Recording rec = simulate(std::move(traj).value(), config, duration, 3);
  ImuNoiseOptions options;
  options.interpolation = ImuInterpolation::kZeroOrderHold;  // as the simulator holds a sample
  options.gravity_w = Eigen::Vector3d(0, 0, -config.gravity);
  Expected<ImuNoiseEstimate> e = estimateImuNoise(rec.imu, rec.truth, options);
  ASSERT_TRUE(e.isOk()) << e.status().toString();
  std::printf("gyro %.4e / %.4e, acc %.4e / %.4e, floors %.2e %.2e\n", e->gyro_noise_density,
              e->gyro_random_walk, e->accel_noise_density, e->accel_random_walk, e->rot_truth_floor,
              e->vel_truth_floor);
  // White-noise densities within 10 %, random walks within 25 % (the 2 s windows are few:
  // 150 of them give the walk's variance to about ±12 %, its square root to ±6 %, one σ).
  EXPECT_NEAR(e->gyro_noise_density, config.gyro_noise_density, 0.10 * config.gyro_noise_density);
  EXPECT_NEAR(e->accel_noise_density, config.acc_noise_density, 0.10 * config.acc_noise_density);
  EXPECT_NEAR(e->gyro_random_walk, config.gyro_random_walk, 0.25 * config.gyro_random_walk);
  EXPECT_NEAR(e->accel_random_walk, config.acc_random_walk, 0.25 * config.acc_random_walk);
  // The ground truth is exact: the fitted floor is the fit's noise only (measured: 6 % and 3 %
  // of the shortest windows' mean square; a third of it would be the ground truth's).
  EXPECT_LT(e->rot_truth_floor, 0.2 * e->lengths.front().rot_sq_mean);
  EXPECT_LT(e->vel_truth_floor, 0.2 * e->lengths.front().vel_sq_mean);
  // Each length alone ascribes everything to white noise: right for the shortest windows,
  // too high for the longest, where the walk dominates.
  EXPECT_NEAR(e->lengths.front().gyro_density_alone, config.gyro_noise_density,
              0.15 * config.gyro_noise_density);
  EXPECT_GT(e->lengths.back().gyro_density_alone, 1.5 * config.gyro_noise_density);
  EXPECT_FALSE(e->allan.found);  // the Lissajous figure never stops
}

TEST(ImuNoise, AllanDeviationOnAStaticSegment) {
  datasets::SimulatorConfig config = noisyConfig();
  config.gyro_random_walk = 1e-6;
  config.acc_random_walk = 1e-5;
  // 30 s at rest, then the Lissajous figure.
  std::vector<datasets::StampedPose> poses;
  const Expected<Pose3> start = datasets::proceduralPose("lissajous", 0.0);
  ASSERT_TRUE(start.isOk());
  for (int k = 0; k <= 300; ++k) {
    poses.push_back({datasets::kProceduralStartNs + k * 100000000LL, *start});
  }
  Expected<datasets::SplineTrajectory> traj = datasets::SplineTrajectory::fit(
      poses, static_cast<std::int64_t>(config.knot_spacing_s * 1e9), 1000000000LL);
  ASSERT_TRUE(traj.isOk()) << traj.status().toString();
  const Recording rec = simulate(std::move(traj).value(), config, 0.0, 5);
  ImuNoiseOptions options;
  options.interpolation = ImuInterpolation::kZeroOrderHold;
  options.gravity_w = Eigen::Vector3d(0, 0, -config.gravity);
  options.window_lengths_s = {0.1, 0.2, 0.5};
  Expected<ImuNoiseEstimate> e = estimateImuNoise(rec.imu, rec.truth, options);
  ASSERT_TRUE(e.isOk()) << e.status().toString();
  ASSERT_TRUE(e->allan.found);
  EXPECT_GT(e->allan.samples, 5000);
  EXPECT_NEAR(e->allan.gyro_noise_density, config.gyro_noise_density,
              0.10 * config.gyro_noise_density);
  EXPECT_NEAR(e->allan.accel_noise_density, config.acc_noise_density,
              0.10 * config.acc_noise_density);
  // The windows agree on the white noise.
  EXPECT_NEAR(e->gyro_noise_density, config.gyro_noise_density, 0.10 * config.gyro_noise_density);
  EXPECT_NEAR(e->accel_noise_density, config.acc_noise_density, 0.10 * config.acc_noise_density);
}

TEST(ImuNoise, RefusesTooShortARecording) {
  const datasets::SimulatorConfig config = noisyConfig();
  Expected<datasets::SplineTrajectory> traj = datasets::proceduralTrajectory(
      "circle", 6.0, static_cast<std::int64_t>(config.knot_spacing_s * 1e9));
  ASSERT_TRUE(traj.isOk());
  const Recording rec = simulate(std::move(traj).value(), config, 5.0, 1);
  ImuNoiseOptions options;
  options.window_lengths_s = {0.1, 1.0};  // 5 windows of 1 s: too few
  Expected<ImuNoiseEstimate> e = estimateImuNoise(rec.imu, rec.truth, options);
  ASSERT_FALSE(e.isOk());
  EXPECT_EQ(e.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(e.status().message().find("windows of 1.0"), std::string::npos) << e.status().message();
}

}  // namespace
}  // namespace canopy::vio
