// CombinedImuFactor, ImuFactor and BiasBetweenFactor: analytic Jacobians of every key against
// numerical differences at random states with large rotations, zero error at the true states
// of a noise-free trajectory, the noise model equal to the preintegrated covariance, and the
// creation errors.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "tests/imu/imu_test_utils.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"
#include "vio/imu/bias_between_factor.h"
#include "vio/imu/combined_imu_factor.h"
#include "vio/imu/constant_velocity_factor.h"
#include "vio/imu/imu_factor.h"

namespace canopy::vio {
namespace {

using canopy::test::jacobianMatchesNumerical;
using test::AnalyticTrajectory;
using test::sampleTrajectory;
using test::testParams;
using test::toNs;
using Vector15d = Eigen::Matrix<double, 15, 1>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// A strongly rotating random preintegration over 0.5 s (rates up to ~3.5 rad/s).
ImuPreintegrator randomPreintegration(std::mt19937& rng, ImuPreintegrator::Mode mode) {
  ImuPreintegrator pim(testParams(), canopy::test::randomImuBias(rng), mode);
  const Eigen::Vector3d w0 = canopy::test::randomVector<3>(rng, 2.5);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector3d acc =
        canopy::test::randomVector<3>(rng, 3.0) + Eigen::Vector3d(0.0, 0.0, 9.81);
    const Eigen::Vector3d gyro = w0 + canopy::test::randomVector<3>(rng, 1.0);
    EXPECT_TRUE(pim.integrate(acc, gyro, 0.005).isOk());
  }
  return pim;
}

struct States {
  Pose3 T_i, T_j;
  Eigen::Vector3d v_i, v_j;
  ImuBias b_i, b_j;
};

States randomStates(std::mt19937& rng) {
  return {canopy::test::randomPose3(rng),          canopy::test::randomPose3(rng),
          canopy::test::randomVector<3>(rng, 3.0), canopy::test::randomVector<3>(rng, 3.0),
          canopy::test::randomImuBias(rng),        canopy::test::randomImuBias(rng)};
}

TEST(CombinedImuFactor, JacobiansOfAllSixKeysMatchNumerical) {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 12; ++trial) {
    const ImuPreintegrator pim = randomPreintegration(rng, ImuPreintegrator::Mode::kCombined);
    auto created = CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), pim);
    ASSERT_TRUE(created.isOk()) << created.status().toString();
    const CombinedImuFactor& f = **created;
    // Random states: the rotation residual is anywhere in the ball of radius π.
    const States s = randomStates(rng);
    CombinedImuFactor::Residual r;
    CombinedImuFactor::JPose J_T_i, J_T_j;
    CombinedImuFactor::JVel J_v_i, J_v_j;
    CombinedImuFactor::JBias J_b_i, J_b_j;
    ASSERT_TRUE(f.evaluate(s.T_i, s.v_i, s.b_i, s.T_j, s.v_j, s.b_j, &r, &J_T_i, &J_v_i, &J_b_i,
                           &J_T_j, &J_v_j, &J_b_j));
    const auto res = [&](const Pose3& T_i, const Eigen::Vector3d& v_i, const ImuBias& b_i,
                         const Pose3& T_j, const Eigen::Vector3d& v_j, const ImuBias& b_j) {
      CombinedImuFactor::Residual out;
      f.evaluate(T_i, v_i, b_i, T_j, v_j, b_j, &out, nullptr, nullptr, nullptr, nullptr, nullptr,
                 nullptr);
      return Vector15d(out);
    };
    const double tol = 1e-7;
    EXPECT_TRUE(jacobianMatchesNumerical<Vector15d>(
        J_T_i, [&](const Pose3& x) { return res(x, s.v_i, s.b_i, s.T_j, s.v_j, s.b_j); }, s.T_i,
        tol))
        << "trial " << trial;
    EXPECT_TRUE(jacobianMatchesNumerical<Vector15d>(
        J_v_i, [&](const Eigen::Vector3d& x) { return res(s.T_i, x, s.b_i, s.T_j, s.v_j, s.b_j); },
        s.v_i, tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector15d>(
        J_b_i, [&](const ImuBias& x) { return res(s.T_i, s.v_i, x, s.T_j, s.v_j, s.b_j); }, s.b_i,
        tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector15d>(
        J_T_j, [&](const Pose3& x) { return res(s.T_i, s.v_i, s.b_i, x, s.v_j, s.b_j); }, s.T_j,
        tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector15d>(
        J_v_j, [&](const Eigen::Vector3d& x) { return res(s.T_i, s.v_i, s.b_i, s.T_j, x, s.b_j); },
        s.v_j, tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector15d>(
        J_b_j, [&](const ImuBias& x) { return res(s.T_i, s.v_i, s.b_i, s.T_j, s.v_j, x); }, s.b_j,
        tol));
  }
}

TEST(CombinedImuFactor, JacobiansNearTheRotationResidualOfPi) {
  // States whose rotation residual is within 1e-3 rad of π, where Jr⁻¹ is most delicate.
  std::mt19937 rng(19);
  const ImuPreintegrator pim = randomPreintegration(rng, ImuPreintegrator::Mode::kCombined);
  const CombinedImuFactor f(X(0), V(0), B(0), X(1), V(1), B(1), pim, NoiseModel::unit(15));
  const ImuBias b_i = pim.biasLin();
  const Pose3 T_i = canopy::test::randomPose3(rng);
  const Eigen::Vector3d axis = canopy::test::randomUnitVector(rng);
  const Rot3 R_j = T_i.rotation() * pim.deltaR() * Rot3::exp((canopy::test::kPi - 1e-3) * axis);
  const Pose3 T_j(R_j, canopy::test::randomVector<3>(rng, 5.0));
  const Eigen::Vector3d v_i = canopy::test::randomVector<3>(rng, 2.0);
  const Eigen::Vector3d v_j = canopy::test::randomVector<3>(rng, 2.0);
  CombinedImuFactor::Residual r;
  CombinedImuFactor::JPose J_T_i, J_T_j;
  ASSERT_TRUE(f.evaluate(T_i, v_i, b_i, T_j, v_j, b_i, &r, &J_T_i, nullptr, nullptr, &J_T_j,
                         nullptr, nullptr));
  EXPECT_NEAR(r.head<3>().norm(), canopy::test::kPi - 1e-3, 1e-9);
  const auto res_i = [&](const Pose3& x) {
    CombinedImuFactor::Residual out;
    f.evaluate(x, v_i, b_i, T_j, v_j, b_i, &out, nullptr, nullptr, nullptr, nullptr, nullptr,
               nullptr);
    return Vector15d(out);
  };
  const auto res_j = [&](const Pose3& x) {
    CombinedImuFactor::Residual out;
    f.evaluate(T_i, v_i, b_i, x, v_j, b_i, &out, nullptr, nullptr, nullptr, nullptr, nullptr,
               nullptr);
    return Vector15d(out);
  };
  EXPECT_TRUE(canopy::test::jacobianNear(
      J_T_i, canopy::test::numericalJacobianRidders<Vector15d>(res_i, T_i, 1e-4), 1e-5));
  EXPECT_TRUE(canopy::test::jacobianNear(
      J_T_j, canopy::test::numericalJacobianRidders<Vector15d>(res_j, T_j, 1e-4), 1e-5));
}

TEST(ImuFactor, JacobiansOfAllFiveKeysMatchNumerical) {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 8; ++trial) {
    const ImuPreintegrator pim = randomPreintegration(rng, ImuPreintegrator::Mode::kConstantBias);
    auto created = ImuFactor::create(X(0), V(0), X(1), V(1), B(0), pim);
    ASSERT_TRUE(created.isOk()) << created.status().toString();
    const ImuFactor& f = **created;
    const States s = randomStates(rng);
    ImuFactor::Residual r;
    ImuFactor::JPose J_T_i, J_T_j;
    ImuFactor::JVel J_v_i, J_v_j;
    ImuFactor::JBias J_b_i;
    ASSERT_TRUE(
        f.evaluate(s.T_i, s.v_i, s.T_j, s.v_j, s.b_i, &r, &J_T_i, &J_v_i, &J_T_j, &J_v_j, &J_b_i));
    const auto res = [&](const Pose3& T_i, const Eigen::Vector3d& v_i, const Pose3& T_j,
                         const Eigen::Vector3d& v_j, const ImuBias& b_i) {
      ImuFactor::Residual out;
      f.evaluate(T_i, v_i, T_j, v_j, b_i, &out, nullptr, nullptr, nullptr, nullptr, nullptr);
      return Vector9d(out);
    };
    const double tol = 1e-7;
    EXPECT_TRUE(jacobianMatchesNumerical<Vector9d>(
        J_T_i, [&](const Pose3& x) { return res(x, s.v_i, s.T_j, s.v_j, s.b_i); }, s.T_i, tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector9d>(
        J_v_i, [&](const Eigen::Vector3d& x) { return res(s.T_i, x, s.T_j, s.v_j, s.b_i); }, s.v_i,
        tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector9d>(
        J_T_j, [&](const Pose3& x) { return res(s.T_i, s.v_i, x, s.v_j, s.b_i); }, s.T_j, tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector9d>(
        J_v_j, [&](const Eigen::Vector3d& x) { return res(s.T_i, s.v_i, s.T_j, x, s.b_i); }, s.v_j,
        tol));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector9d>(
        J_b_i, [&](const ImuBias& x) { return res(s.T_i, s.v_i, s.T_j, s.v_j, x); }, s.b_i, tol));
    // The combined factor's first nine rows are this factor's residual.
    const CombinedImuFactor combined(X(0), V(0), B(0), X(1), V(1), B(1), pim, NoiseModel::unit(15));
    CombinedImuFactor::Residual r15;
    combined.evaluate(s.T_i, s.v_i, s.b_i, s.T_j, s.v_j, s.b_j, &r15, nullptr, nullptr, nullptr,
                      nullptr, nullptr, nullptr);
    EXPECT_TRUE(r15.head<9>().isApprox(r, 1e-14));
    EXPECT_TRUE(r15.tail<6>().isApprox(s.b_j.boxminus(s.b_i), 1e-14));
  }
}

TEST(BiasBetweenFactor, ResidualJacobiansAndNoise) {
  std::mt19937 rng(29);
  const ImuParams params = testParams();
  auto created = BiasBetweenFactor::create(B(0), B(1), params, 0.25);
  ASSERT_TRUE(created.isOk()) << created.status().toString();
  const BiasBetweenFactor& f = **created;
  const ImuBias b_i = canopy::test::randomImuBias(rng), b_j = canopy::test::randomImuBias(rng);
  BiasBetweenFactor::Residual r;
  BiasBetweenFactor::JBias J_i, J_j;
  ASSERT_TRUE(f.evaluate(b_i, b_j, &r, &J_i, &J_j));
  EXPECT_TRUE(r.isApprox(b_j.vector() - b_i.vector(), 1e-15));
  const auto res_i = [&](const ImuBias& x) {
    BiasBetweenFactor::Residual out;
    f.evaluate(x, b_j, &out, nullptr, nullptr);
    return Vector6d(out);
  };
  const auto res_j = [&](const ImuBias& x) {
    BiasBetweenFactor::Residual out;
    f.evaluate(b_i, x, &out, nullptr, nullptr);
    return Vector6d(out);
  };
  EXPECT_TRUE(jacobianMatchesNumerical<Vector6d>(J_i, res_i, b_i, 1e-10));
  EXPECT_TRUE(jacobianMatchesNumerical<Vector6d>(J_j, res_j, b_j, 1e-10));
  // Random-walk covariance over 0.25 s.
  const Eigen::MatrixXd R = f.noiseModel().sqrtInformation();
  const Eigen::MatrixXd cov = (R.transpose() * R).inverse();
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(cov(i, i), params.accel_random_walk * params.accel_random_walk * 0.25, 1e-12);
    EXPECT_NEAR(cov(3 + i, 3 + i), params.gyro_random_walk * params.gyro_random_walk * 0.25, 1e-14);
  }
  EXPECT_EQ(BiasBetweenFactor::create(B(0), B(1), params, 0.0).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(ConstantVelocityFactor, ResidualAndJacobiansOfAllFourKeys) {
  std::mt19937 rng(31);
  auto created = ConstantVelocityFactor::create(X(0), V(0), X(1), V(1), 0.2, 0.1, 0.05);
  ASSERT_TRUE(created.isOk()) << created.status().toString();
  const ConstantVelocityFactor& f = **created;
  for (int trial = 0; trial < 20; ++trial) {
    const States s = randomStates(rng);
    ConstantVelocityFactor::Residual r;
    ConstantVelocityFactor::JPose J_Ti, J_Tj;
    ConstantVelocityFactor::JVel J_vi, J_vj;
    ASSERT_TRUE(f.evaluate(s.T_i, s.v_i, s.T_j, s.v_j, &r, &J_Ti, &J_vi, &J_Tj, &J_vj));
    EXPECT_TRUE(r.head<3>().isApprox(s.T_j.rotation().boxminus(s.T_i.rotation()), 1e-12));
    EXPECT_TRUE(r.tail<3>().isApprox(
        s.T_j.translation() - s.T_i.translation() - 0.1 * (s.v_i + s.v_j), 1e-12));
    auto res = [&](const Pose3& Ti, const Eigen::Vector3d& vi, const Pose3& Tj,
                   const Eigen::Vector3d& vj) {
      ConstantVelocityFactor::Residual out;
      f.evaluate(Ti, vi, Tj, vj, &out, nullptr, nullptr, nullptr, nullptr);
      return Vector6d(out);
    };
    EXPECT_TRUE(jacobianMatchesNumerical<Vector6d>(
        J_Ti, [&](const Pose3& x) { return res(x, s.v_i, s.T_j, s.v_j); }, s.T_i, 1e-8));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector6d>(
        J_vi, [&](const Eigen::Vector3d& x) { return res(s.T_i, x, s.T_j, s.v_j); }, s.v_i, 1e-8));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector6d>(
        J_Tj, [&](const Pose3& x) { return res(s.T_i, s.v_i, x, s.v_j); }, s.T_j, 1e-8));
    EXPECT_TRUE(jacobianMatchesNumerical<Vector6d>(
        J_vj, [&](const Eigen::Vector3d& x) { return res(s.T_i, s.v_i, s.T_j, x); }, s.v_j, 1e-8));
  }
  EXPECT_EQ(ConstantVelocityFactor::create(X(0), V(0), X(1), V(1), 0.0, 0.1, 0.05)
                .status()
                .code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ConstantVelocityFactor::create(X(0), V(0), X(1), V(1), 0.2, 0.1, std::nan(""))
                .status()
                .code(),
            StatusCode::kInvalidArgument);
}

TEST(CombinedImuFactor, ZeroErrorAtTrueStatesOfANoiseFreeTrajectory) {
  const AnalyticTrajectory traj;
  const double t0 = 0.2, t1 = 0.7;
  const ImuBias bias(Eigen::Vector3d(0.1, -0.05, 0.2), Eigen::Vector3d(0.01, 0.02, -0.01));
  const auto samples = sampleTrajectory(traj, t0, t1, 200.0, bias);
  ImuParams params = ImuParams::euroc();
  params.gravity_w = traj.gravity;
  // Preintegrated at a bias 0.01 m/s², 1e-3 rad/s off: the first-order correction brings it
  // to the true bias.
  const ImuBias lin =
      bias.boxplus((ImuBias::Tangent() << 0.01, -0.01, 0.01, 1e-3, 0, -1e-3).finished());
  ImuPreintegrator pim(params, lin);
  ASSERT_TRUE(pim.integrateInterval(samples, toNs(t0), toNs(t1)).isOk());
  auto created = CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), pim);
  ASSERT_TRUE(created.isOk());
  const NavState x0 = traj.state(t0), x1 = traj.state(t1);
  Values values;
  ASSERT_TRUE(values.insert(X(0), x0.pose()).isOk());
  ASSERT_TRUE(values.insert(V(0), x0.velocity()).isOk());
  ASSERT_TRUE(values.insert(B(0), bias).isOk());
  ASSERT_TRUE(values.insert(X(1), x1.pose()).isOk());
  ASSERT_TRUE(values.insert(V(1), x1.velocity()).isOk());
  ASSERT_TRUE(values.insert(B(1), bias).isOk());
  double error = -1.0;
  ASSERT_TRUE((*created)->error(values, &error).isOk());
  // ½‖r‖²_Σ with EuRoC noise: a 1σ error would be ~0.5 per dimension.
  EXPECT_LT(error, 1e-3);
  CombinedImuFactor::Residual r;
  (*created)->evaluate(x0.pose(), x0.velocity(), bias, x1.pose(), x1.velocity(), bias, &r, nullptr,
                       nullptr, nullptr, nullptr, nullptr, nullptr);
  EXPECT_LT(r.head<3>().norm(), 1e-5);
  EXPECT_LT(r.segment<3>(3).norm(), 1e-5);
  EXPECT_LT(r.segment<3>(6).norm(), 1e-5);
  EXPECT_EQ(r.tail<6>().norm(), 0.0);

  // At the state predict() gives, the nav residual vanishes to rounding.
  const NavState pred = pim.predict(x0, bias);
  (*created)->evaluate(x0.pose(), x0.velocity(), bias, pred.pose(), pred.velocity(), bias, &r,
                       nullptr, nullptr, nullptr, nullptr, nullptr, nullptr);
  EXPECT_LT(r.head<9>().norm(), 1e-12);
}

TEST(CombinedImuFactor, NoiseIsThePreintegratedCovarianceAndLinearizeWhitens) {
  std::mt19937 rng(31);
  const ImuPreintegrator pim = randomPreintegration(rng, ImuPreintegrator::Mode::kCombined);
  auto created = CombinedImuFactor::create(X(3), V(3), B(3), X(4), V(4), B(4), pim);
  ASSERT_TRUE(created.isOk());
  const CombinedImuFactor& f = **created;
  const Eigen::MatrixXd R = f.noiseModel().sqrtInformation();
  const Eigen::MatrixXd info = pim.covariance().inverse();
  EXPECT_LT((R.transpose() * R - info).norm(), 1e-8 * info.norm());

  const States s = randomStates(rng);
  Values values;
  ASSERT_TRUE(values.insert(X(3), s.T_i).isOk());
  ASSERT_TRUE(values.insert(V(3), s.v_i).isOk());
  ASSERT_TRUE(values.insert(B(3), s.b_i).isOk());
  ASSERT_TRUE(values.insert(X(4), s.T_j).isOk());
  ASSERT_TRUE(values.insert(V(4), s.v_j).isOk());
  ASSERT_TRUE(values.insert(B(4), s.b_j).isOk());
  JacobianFactor jf;
  ASSERT_TRUE(f.linearize(values, &jf).isOk());
  CombinedImuFactor::Residual r;
  CombinedImuFactor::JBias J_b_i;
  f.evaluate(s.T_i, s.v_i, s.b_i, s.T_j, s.v_j, s.b_j, &r, nullptr, nullptr, &J_b_i, nullptr,
             nullptr, nullptr);
  EXPECT_LT((jf.b() + R * r).norm(), 1e-9 * (R * r).norm());
  EXPECT_LT((jf.A(2) - R * J_b_i).norm(), 1e-9 * (R * J_b_i).norm());
  double error = 0.0;
  ASSERT_TRUE(f.error(values, &error).isOk());
  EXPECT_NEAR(error, 0.5 * r.dot(info * r), 1e-8 * error);
}

// A factor recycle() took back is re-filled by the next create() (the same object), and is
// then the factor a new one would be: the same keys, noise and linearization, bit for bit.
// Other factors are not pooled.
TEST(CombinedImuFactor, RecycledFactorIsReusedAndEqualsANewOne) {
  std::mt19937 rng(37);
  while (CombinedImuFactor::pooledFactors() > 0) {  // an empty pool (this thread's)
    (void)CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1),
                                    randomPreintegration(rng, ImuPreintegrator::Mode::kCombined));
  }
  const ImuPreintegrator first = randomPreintegration(rng, ImuPreintegrator::Mode::kCombined);
  const ImuPreintegrator second = randomPreintegration(rng, ImuPreintegrator::Mode::kCombined);
  auto old = CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), first);
  ASSERT_TRUE(old.isOk());
  const NonlinearFactor* address = old->get();
  CombinedImuFactor::recycle(std::move(old).value());
  CombinedImuFactor::recycle(BiasBetweenFactor::create(B(0), B(1), testParams(), 0.1).value());
  EXPECT_EQ(CombinedImuFactor::pooledFactors(), 1);
  auto reused = CombinedImuFactor::create(X(5), V(5), B(5), X(6), V(6), B(6), second);
  ASSERT_TRUE(reused.isOk());
  EXPECT_EQ(reused->get(), address);
  EXPECT_EQ(CombinedImuFactor::pooledFactors(), 0);
  const CombinedImuFactor fresh(X(5), V(5), B(5), X(6), V(6), B(6), second,
                                NoiseModel::fromCovariance(second.covariance()).value());
  const CombinedImuFactor& f = **reused;
  EXPECT_EQ(f.keys(), fresh.keys());
  EXPECT_TRUE(f.construction().isOk());
  EXPECT_EQ(f.noiseModel().sqrtInformation(), fresh.noiseModel().sqrtInformation());
  const States s = randomStates(rng);
  Values values;
  ASSERT_TRUE(values.insert(X(5), s.T_i).isOk());
  ASSERT_TRUE(values.insert(V(5), s.v_i).isOk());
  ASSERT_TRUE(values.insert(B(5), s.b_i).isOk());
  ASSERT_TRUE(values.insert(X(6), s.T_j).isOk());
  ASSERT_TRUE(values.insert(V(6), s.v_j).isOk());
  ASSERT_TRUE(values.insert(B(6), s.b_j).isOk());
  JacobianFactor a, b;
  ASSERT_TRUE(f.linearize(values, &a).isOk());
  ASSERT_TRUE(fresh.linearize(values, &b).isOk());
  EXPECT_EQ(a.matrix(), b.matrix());
}

TEST(ImuFactors, CreateRejectsTheWrongModeAndEmptyPreintegration) {
  const ImuParams params = testParams();
  ImuPreintegrator combined(params),
      constant(params, ImuBias(), ImuPreintegrator::Mode::kConstantBias);
  EXPECT_EQ(CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), combined).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(ImuFactor::create(X(0), V(0), X(1), V(1), B(0), constant).status().code(),
            StatusCode::kFailedPrecondition);
  // One sample drives δp and δv by the same noise (a singular covariance without
  // integration_sigma); from the second sample on the covariance is positive definite.
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector3d acc(0.1 * k, 0.0, 9.81), gyro(0.0, 0.2, 0.1);
    ASSERT_TRUE(combined.integrate(acc, gyro, 0.005).isOk());
    ASSERT_TRUE(constant.integrate(acc, gyro, 0.005).isOk());
  }
  const auto wrong1 = CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), constant);
  EXPECT_EQ(wrong1.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(wrong1.status().message().find("x0"), std::string::npos);
  EXPECT_EQ(ImuFactor::create(X(0), V(0), X(1), V(1), B(0), combined).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_TRUE(CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), combined).isOk());
  EXPECT_TRUE(ImuFactor::create(X(0), V(0), X(1), V(1), B(0), constant).isOk());
}

}  // namespace
}  // namespace canopy::vio
