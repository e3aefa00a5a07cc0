// IMU-only fixed-lag smoothing of 60 s of simulated stationary data (EuRoC noise, constant
// biases): CombinedImuFactor between 5 Hz keyframes, zero-velocity and no-motion factors (what
// a stationarity detector adds), a 3 s window. The estimate must stay bounded and the biases
// must be recovered.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "tests/support/random.h"
#include "vio/imu/combined_imu_factor.h"

namespace canopy::vio {
namespace {

TEST(ImuFixedLagSmoother, StationaryMinuteStaysBoundedAndEstimatesBiases) {
  std::mt19937 rng(41);
  const ImuParams params = ImuParams::euroc();
  const Rot3 R_true = Rot3::exp(Eigen::Vector3d(0.05, -0.03, 0.7));
  const ImuBias bias_true(Eigen::Vector3d(0.05, -0.04, 0.08), Eigen::Vector3d(3e-3, -2e-3, 4e-3));
  const double dt = 0.005;
  const int samples_per_kf = 40;  // 5 Hz keyframes
  const int keyframes = 300;      // 60 s
  const std::int64_t kf_ns = 200000000;
  const double sa = params.accel_noise_density / std::sqrt(dt);
  const double sg = params.gyro_noise_density / std::sqrt(dt);
  const Eigen::Vector3d f_true = R_true.matrix().transpose() * (-params.gravity_w);
  const auto noise3 = [&](double s) {
    return Eigen::Vector3d(s * canopy::test::gaussian(rng), s * canopy::test::gaussian(rng),
                           s * canopy::test::gaussian(rng));
  };

  FixedLagSmootherOptions options;
  options.lag_ns = 3 * 1000000000LL;
  options.isam2.relinearize_threshold = 1e-3;
  options.isam2.relinearize_skip = 1;
  FixedLagSmoother smoother(options);

  const auto sigmas = [](double rot, double trans) {
    Eigen::VectorXd s(6);
    s << rot, rot, rot, trans, trans, trans;
    return NoiseModel::diagonal(s).value();
  };
  {
    FactorGraph graph;
    Values values;
    graph.emplace<PriorFactor<Pose3>>(X(0), Pose3(R_true, Eigen::Vector3d::Zero()),
                                      sigmas(1e-4, 1e-3));
    graph.emplace<PriorFactor<Eigen::Vector3d>>(V(0), Eigen::Vector3d::Zero(),
                                                NoiseModel::isotropic(3, 1e-2).value());
    Eigen::VectorXd bs(6);
    bs << 0.1, 0.1, 0.1, 0.01, 0.01, 0.01;
    graph.emplace<PriorFactor<ImuBias>>(B(0), ImuBias(), NoiseModel::diagonal(bs).value());
    ASSERT_TRUE(values.insert(X(0), Pose3(R_true, Eigen::Vector3d::Zero())).isOk());
    ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d::Zero().eval()).isOk());
    ASSERT_TRUE(values.insert(B(0), ImuBias()).isOk());
    const FixedLagResult res =
        smoother.update(std::move(graph), values, {{X(0), 0}, {V(0), 0}, {B(0), 0}});
    ASSERT_TRUE(res.status.isOk()) << res.status.toString();
  }

  Pose3 pose = Pose3(R_true, Eigen::Vector3d::Zero());
  Eigen::Vector3d vel = Eigen::Vector3d::Zero();
  ImuBias bias;
  double max_pos = 0.0, max_vel = 0.0;
  for (int k = 1; k <= keyframes; ++k) {
    ImuPreintegrator pim(params, bias);
    for (int s = 0; s < samples_per_kf; ++s) {
      ASSERT_TRUE(
          pim.integrate(f_true + bias_true.acc + noise3(sa), bias_true.gyro + noise3(sg), dt)
              .isOk());
    }
    FactorGraph graph;
    auto imu = CombinedImuFactor::create(X(k - 1), V(k - 1), B(k - 1), X(k), V(k), B(k), pim);
    ASSERT_TRUE(imu.isOk()) << imu.status().toString();
    graph.add(std::move(imu).value());
    graph.emplace<PriorFactor<Eigen::Vector3d>>(V(k), Eigen::Vector3d::Zero(),
                                                NoiseModel::isotropic(3, 1e-3).value());
    graph.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), Pose3(), sigmas(1e-4, 1e-4));
    Values values;
    const NavState pred = pim.predict(NavState(pose, vel), bias);
    ASSERT_TRUE(values.insert(X(k), pred.pose()).isOk());
    ASSERT_TRUE(values.insert(V(k), pred.velocity()).isOk());
    ASSERT_TRUE(values.insert(B(k), bias).isOk());
    const std::int64_t t = k * kf_ns;
    const FixedLagResult res =
        smoother.update(std::move(graph), values, {{X(k), t}, {V(k), t}, {B(k), t}});
    ASSERT_TRUE(res.status.isOk()) << "keyframe " << k << ": " << res.status.toString();
    ASSERT_TRUE(smoother.calculateEstimate(X(k), &pose).isOk());
    ASSERT_TRUE(smoother.calculateEstimate(V(k), &vel).isOk());
    ASSERT_TRUE(smoother.calculateEstimate(B(k), &bias).isOk());
    max_pos = std::max(max_pos, pose.translation().norm());
    max_vel = std::max(max_vel, vel.norm());
  }
  // Bounded: the window holds ~3 s of keyframes, and the state never wanders off.
  EXPECT_LE(smoother.calculateEstimate().size(), 3u * 17u);
  EXPECT_LT(max_pos, 0.01);
  EXPECT_LT(max_vel, 0.01);
  EXPECT_LT(pose.rotation().boxminus(R_true).norm(), 1e-3);
  // Biases: the gyro bias is fully observable; the accelerometer bias up to the tilt prior
  // (1e-4 rad·9.81 m/s² ≈ 1e-3 m/s² horizontally).
  EXPECT_LT((bias.gyro - bias_true.gyro).norm(), 2e-4) << bias.gyro.transpose();
  EXPECT_LT((bias.acc - bias_true.acc).norm(), 5e-3) << bias.acc.transpose();
}

}  // namespace
}  // namespace canopy::vio
