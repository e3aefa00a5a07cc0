// Monte Carlo check of the preintegrated covariance (split from preintegration_test.cc:
// thousands of integrations, a second natively but minutes under qemu, so not `unit`).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tests/imu/imu_test_utils.h"
#include "tests/support/random.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio {
namespace {

using test::AnalyticTrajectory;
using test::testParams;

// Monte Carlo: noisy samples (white noise and, in kCombined, a bias random walk starting at
// the linearization bias) against the noise-free deltas; the empirical covariance of the
// error (δθ, δp, δv, δb) must match the propagated one block by block.
void checkCovarianceMonteCarlo(ImuPreintegrator::Mode mode) {
  std::mt19937 rng(21);
  const ImuParams params = testParams();
  const AnalyticTrajectory traj;
  const double dt = 0.005;
  const int n = 200;
  const ImuBias b0(Eigen::Vector3d(0.1, -0.1, 0.2), Eigen::Vector3d(0.01, -0.02, 0.03));
  std::vector<Eigen::Vector3d> f(n), w(n);
  for (int k = 0; k < n; ++k) {
    f[k] = traj.specificForceBody(k * dt);
    w[k] = traj.omegaBody(k * dt);
  }
  ImuPreintegrator truth(params, ImuBias(), mode);
  for (int k = 0; k < n; ++k) ASSERT_TRUE(truth.integrate(f[k], w[k], dt).isOk());

  const int runs = 4000;
  const bool walk = mode == ImuPreintegrator::Mode::kCombined;
  const double sg = params.gyro_noise_density / std::sqrt(dt);
  const double sa = params.accel_noise_density / std::sqrt(dt);
  const double sbg = params.gyro_random_walk * std::sqrt(dt);
  const double sba = params.accel_random_walk * std::sqrt(dt);
  const auto noise3 = [&](double s) {
    return Eigen::Vector3d(s * canopy::test::gaussian(rng), s * canopy::test::gaussian(rng),
                           s * canopy::test::gaussian(rng));
  };
  Matrix15d sum = Matrix15d::Zero();
  ImuPreintegrator noisy(params, b0, mode);
  for (int run = 0; run < runs; ++run) {
    noisy.reset(b0);
    ImuBias b = b0;
    for (int k = 0; k < n; ++k) {
      ASSERT_TRUE(
          noisy.integrate(f[k] + b.acc + noise3(sa), w[k] + b.gyro + noise3(sg), dt).isOk());
      if (walk) b = ImuBias(b.acc + noise3(sba), b.gyro + noise3(sbg));
    }
    Eigen::Matrix<double, 15, 1> e;
    e.segment<3>(0) = truth.deltaR().boxminus(noisy.deltaR());
    e.segment<3>(3) = truth.deltaP() - noisy.deltaP();
    e.segment<3>(6) = truth.deltaV() - noisy.deltaV();
    e.segment<6>(9) = b.boxminus(b0);
    sum += e * e.transpose();
  }
  const Matrix15d mc = sum / runs;
  const Matrix15d& cov = noisy.covariance();
  const int blocks = walk ? 5 : 3;
  for (int i = 0; i < blocks; ++i) {
    const Eigen::Matrix3d P = cov.block<3, 3>(3 * i, 3 * i);
    const Eigen::Matrix3d M = mc.block<3, 3>(3 * i, 3 * i);
    EXPECT_LT((M - P).norm() / P.norm(), 0.10) << "diagonal block " << i << "\npropagated\n"
                                               << P << "\nMonte Carlo\n"
                                               << M;
    for (int j = 0; j < i; ++j) {
      // Cross blocks, relative to the geometric mean of the two diagonal blocks: checks the
      // couplings (including their signs) the factor's whitening relies on.
      const Eigen::Matrix3d Pij = cov.block<3, 3>(3 * i, 3 * j);
      const Eigen::Matrix3d Mij = mc.block<3, 3>(3 * i, 3 * j);
      const double ref = std::sqrt(P.norm() * cov.block<3, 3>(3 * j, 3 * j).norm());
      EXPECT_LT((Mij - Pij).norm() / ref, 0.10) << "block (" << i << ", " << j << ")";
    }
  }
  if (!walk) {
    EXPECT_TRUE((cov.bottomRightCorner<6, 6>().isZero(0.0)));
  }
}

TEST(ImuPreintegration, CovarianceMatchesMonteCarloCombined) {
  checkCovarianceMonteCarlo(ImuPreintegrator::Mode::kCombined);
}

TEST(ImuPreintegration, CovarianceMatchesMonteCarloConstantBias) {
  checkCovarianceMonteCarlo(ImuPreintegrator::Mode::kConstantBias);
}

}  // namespace
}  // namespace canopy::vio
