// ImuPreintegrator: noise-free reproduction of an analytic trajectory, bias Jacobians against
// numerical differences, first-order bias correction, the propagated covariance against Monte
// Carlo, the straddling-sample split at keyframe times, the IMU-frame rotation, bad input.
#include "vio/imu/preintegration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tests/imu/imu_test_utils.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy::vio {
namespace {

using test::AnalyticTrajectory;
using test::sampleTrajectory;
using test::testParams;
using test::toNs;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Deltas {
  Rot3 R;
  Eigen::Vector3d p, v;
};

// Pose-free errors of a prediction against the truth: rotation angle, position, velocity.
struct StateError {
  double rot, pos, vel;
};
StateError stateError(const NavState& predicted, const NavState& truth) {
  return {truth.attitude().boxminus(predicted.attitude()).norm(),
          (truth.position() - predicted.position()).norm(),
          (truth.velocity() - predicted.velocity()).norm()};
}

StateError predictionError(double rate_hz, ImuInterpolation interp) {
  const AnalyticTrajectory traj;
  const double t0 = 0.3, t1 = 1.3;
  const ImuBias bias(Eigen::Vector3d(0.1, -0.2, 0.05), Eigen::Vector3d(0.01, 0.02, -0.015));
  const auto samples = sampleTrajectory(traj, t0, t1, rate_hz, bias);
  ImuParams params = testParams();
  params.gravity_w = traj.gravity;
  ImuPreintegrator pim(params, bias);
  const Status st = pim.integrateInterval(samples, toNs(t0), toNs(t1), interp);
  EXPECT_TRUE(st.isOk()) << st.toString();
  EXPECT_NEAR(pim.deltaT(), t1 - t0, 1e-12);
  return stateError(pim.predict(traj.state(t0), bias), traj.state(t1));
}

TEST(ImuPreintegration, NoiseFreeAnalyticTrajectoryIsReproduced) {
  // The scheme is second order (preintegration.cc): at 200 Hz the 1 s prediction is within
  // tens of micrometres (EuRoC's accelerometer noise alone gives ~1 mm), doubling the rate
  // divides the error by 4, and at 51.2 kHz it is down to the precision of the arithmetic.
  const StateError e200 = predictionError(200.0, ImuInterpolation::kLinear);
  const StateError e400 = predictionError(400.0, ImuInterpolation::kLinear);
  const StateError e51k = predictionError(51200.0, ImuInterpolation::kLinear);
  EXPECT_LT(e200.rot, 5e-6);
  EXPECT_LT(e200.pos, 2e-5);
  EXPECT_LT(e200.vel, 4e-5);
  EXPECT_GT(e200.rot / e400.rot, 3.5);
  EXPECT_GT(e200.pos / e400.pos, 3.5);
  EXPECT_GT(e200.vel / e400.vel, 3.5);
  EXPECT_LT(e51k.rot, 1e-10);
  EXPECT_LT(e51k.pos, 3e-10);
  EXPECT_LT(e51k.vel, 5e-10);
}

TEST(ImuPreintegration, ZeroOrderHoldConvergesAtFirstOrder) {
  // Holding each sample over its interval is a first-order approximation of the smooth
  // signal: the error halves with the rate (and the preintegrator adds no error of its own).
  const StateError e200 = predictionError(200.0, ImuInterpolation::kZeroOrderHold);
  const StateError e400 = predictionError(400.0, ImuInterpolation::kZeroOrderHold);
  EXPECT_GT(e200.vel / e400.vel, 1.8);
  EXPECT_LT(e200.vel / e400.vel, 2.2);
  EXPECT_LT(e200.vel, 3e-2);
}

// Random, strongly rotating samples (rates up to 4 rad/s: > π in total over 1 s).
std::vector<ImuSample> randomSamples(std::mt19937& rng, int n, double dt) {
  std::vector<ImuSample> out(n);
  for (int k = 0; k < n; ++k) {
    out[k].t_ns = toNs(k * dt);
    out[k].acc = canopy::test::randomVector<3>(rng, 3.0) + Eigen::Vector3d(0.0, 0.0, 9.81);
    out[k].gyro = canopy::test::randomVector<3>(rng, 1.0) + Eigen::Vector3d(2.5, -1.5, 1.0);
  }
  return out;
}

Deltas integrateAt(const ImuParams& params, const ImuBias& bias,
                   const std::vector<ImuSample>& samples, double dt) {
  ImuPreintegrator pim(params, bias);
  for (const ImuSample& s : samples) EXPECT_TRUE(pim.integrate(s.acc, s.gyro, dt).isOk());
  return {pim.deltaR(), pim.deltaP(), pim.deltaV()};
}

void checkBiasJacobians(const ImuParams& params, std::mt19937& rng) {
  const double dt = 0.005;
  const auto samples = randomSamples(rng, 200, dt);
  const ImuBias b0 = canopy::test::randomImuBias(rng, 0.3, 0.05);
  ImuPreintegrator pim(params, b0);
  for (const ImuSample& s : samples) ASSERT_TRUE(pim.integrate(s.acc, s.gyro, dt).isOk());
  EXPECT_GT(pim.deltaR().log().norm(), 1.0);

  const auto with_gyro = [&](const Eigen::Vector3d& bg) {
    return integrateAt(params, ImuBias(b0.acc, bg), samples, dt);
  };
  const auto with_acc = [&](const Eigen::Vector3d& ba) {
    return integrateAt(params, ImuBias(ba, b0.gyro), samples, dt);
  };
  using canopy::test::jacobianMatchesNumerical;
  EXPECT_TRUE(jacobianMatchesNumerical<Rot3>(
      pim.dR_dbg(), [&](const Eigen::Vector3d& bg) { return with_gyro(bg).R; }, b0.gyro, 1e-7));
  EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(
      pim.dP_dbg(), [&](const Eigen::Vector3d& bg) { return with_gyro(bg).p; }, b0.gyro, 1e-6));
  EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(
      pim.dV_dbg(), [&](const Eigen::Vector3d& bg) { return with_gyro(bg).v; }, b0.gyro, 1e-6));
  EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(
      pim.dP_dba(), [&](const Eigen::Vector3d& ba) { return with_acc(ba).p; }, b0.acc, 1e-8));
  EXPECT_TRUE(jacobianMatchesNumerical<Eigen::Vector3d>(
      pim.dV_dba(), [&](const Eigen::Vector3d& ba) { return with_acc(ba).v; }, b0.acc, 1e-8));
  // ΔR does not depend on the accelerometer bias.
  EXPECT_TRUE(jacobianMatchesNumerical<Rot3>(
      Eigen::Matrix3d::Zero(), [&](const Eigen::Vector3d& ba) { return with_acc(ba).R; }, b0.acc,
      1e-12));
}

TEST(ImuPreintegration, BiasJacobiansMatchNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 3; ++trial) checkBiasJacobians(testParams(), rng);
}

TEST(ImuPreintegration, BiasJacobiansMatchNumericalWithRotatedImu) {
  std::mt19937 rng(8);
  ImuParams params = testParams();
  params.T_b_s = Pose3(canopy::test::randomRot3(rng), Eigen::Vector3d::Zero());
  for (int trial = 0; trial < 2; ++trial) checkBiasJacobians(params, rng);
}

TEST(ImuPreintegration, FirstOrderBiasCorrectionErrorIsQuadratic) {
  std::mt19937 rng(11);
  const double dt = 0.005;
  const auto samples = randomSamples(rng, 100, dt);
  const ImuBias b0 = canopy::test::randomImuBias(rng);
  ImuPreintegrator pim(testParams(), b0);
  for (const ImuSample& s : samples) ASSERT_TRUE(pim.integrate(s.acc, s.gyro, dt).isOk());
  double prev_err = 0.0;
  for (double scale : {1e-2, 5e-3}) {
    const ImuBias::Tangent d =
        scale * (Eigen::Matrix<double, 6, 1>() << 1, -2, 1.5, 0.1, 0.2, -0.1).finished();
    const ImuBias b = b0.boxplus(d);
    const Deltas exact = integrateAt(testParams(), b, samples, dt);
    const double err = exact.R.boxminus(pim.correctedDeltaR(b)).norm() +
                       (exact.p - pim.correctedDeltaP(b)).norm() +
                       (exact.v - pim.correctedDeltaV(b)).norm();
    if (prev_err > 0.0) {
      EXPECT_GT(prev_err / err, 3.5) << "halving δb must quarter the error";
    }
    EXPECT_LT(err, 1e-3 * scale / 1e-2);
    prev_err = err;
  }
}

TEST(ImuPreintegration, CovarianceIsSymmetricPositiveDefinite) {
  std::mt19937 rng(3);
  ImuPreintegrator pim(ImuParams::euroc());
  for (const ImuSample& s : randomSamples(rng, 10, 0.005)) {
    ASSERT_TRUE(pim.integrate(s.acc, s.gyro, 0.005).isOk());
  }
  const Matrix15d& C = pim.covariance();
  EXPECT_EQ((C - C.transpose()).cwiseAbs().maxCoeff(), 0.0);
  Eigen::LLT<Matrix15d> llt(C);
  EXPECT_EQ(llt.info(), Eigen::Success);
}

Deltas compose(const ImuPreintegrator& a, const ImuPreintegrator& b) {
  return {a.deltaR() * b.deltaR(), a.deltaP() + b.deltaT() * a.deltaV() + a.deltaR() * b.deltaP(),
          a.deltaV() + a.deltaR() * b.deltaV()};
}

// The keyframe at t1 falls inside a sample interval. The split pieces are the documented
// ones (checked exactly against integrate() calls), and [t0, t1] followed by [t1, t2]
// integrates the same signal as [t0, t2].
void checkStraddlingSplit(ImuInterpolation interp) {
  const AnalyticTrajectory traj;
  const ImuBias bias(Eigen::Vector3d(0.05, 0.1, -0.1), Eigen::Vector3d(0.003, -0.002, 0.004));
  const auto samples = sampleTrajectory(traj, 0.0, 1.0, 200.0, bias);
  // Keyframes 1.7 ms and 3.1 ms into sample intervals.
  const std::int64_t t0 = samples[3].t_ns + 1700000, t1 = samples[60].t_ns + 3100000;
  const std::int64_t t2 = samples[150].t_ns;  // exactly on a sample
  const ImuParams params = testParams();

  ImuPreintegrator first(params, bias), second(params, bias), whole(params, bias);
  ASSERT_TRUE(first.integrateInterval(samples, t0, t1, interp).isOk());
  ASSERT_TRUE(second.integrateInterval(samples, t1, t2, interp).isOk());
  ASSERT_TRUE(whole.integrateInterval(samples, t0, t2, interp).isOk());
  EXPECT_EQ(first.numSamples(), 58);  // [t0, s4], 56 full intervals, [s60, t1]
  EXPECT_NEAR(first.deltaT(), 1e-9 * static_cast<double>(t1 - t0), 1e-15);
  EXPECT_NEAR(first.deltaT() + second.deltaT(), whole.deltaT(), 1e-15);

  // The first piece by hand: sample 3's interval cut at t0.
  ImuPreintegrator manual(params, bias);
  const ImuSample& s3 = samples[3];
  const ImuSample& s4 = samples[4];
  const double piece = 1e-9 * static_cast<double>(s4.t_ns - t0);
  if (interp == ImuInterpolation::kZeroOrderHold) {
    ASSERT_TRUE(manual.integrate(s3.acc, s3.gyro, piece).isOk());
  } else {
    const double u = (0.5 * static_cast<double>(t0 + s4.t_ns) - static_cast<double>(s3.t_ns)) /
                     static_cast<double>(s4.t_ns - s3.t_ns);
    ASSERT_TRUE(
        manual.integrate((1 - u) * s3.acc + u * s4.acc, (1 - u) * s3.gyro + u * s4.gyro, piece)
            .isOk());
  }
  ImuPreintegrator first_piece(params, bias);
  ASSERT_TRUE(first_piece.integrateInterval(samples, t0, s4.t_ns, interp).isOk());
  EXPECT_EQ(first_piece.numSamples(), 1);
  // The same arithmetic up to rounding: aarch64 contracts a*b+c into fused multiply-adds
  // where x86-64 does not, so equality is to a few ulps, not bitwise.
  EXPECT_TRUE(first_piece.deltaR().isApprox(manual.deltaR(), 1e-14));
  EXPECT_LT((first_piece.deltaV() - manual.deltaV()).norm(), 1e-15 * (1.0 + manual.deltaV().norm()));
  EXPECT_LT((first_piece.deltaP() - manual.deltaP()).norm(), 1e-15 * (1.0 + manual.deltaP().norm()));

  // Splitting one interval in two changes the midpoint scheme (and, for kLinear, the
  // midpoint value) of that one step only: O(dt³).
  const Deltas c = compose(first, second);
  EXPECT_LT(whole.deltaR().boxminus(c.R).norm(), 1e-7);
  EXPECT_LT((whole.deltaP() - c.p).norm(), 1e-7);
  EXPECT_LT((whole.deltaV() - c.v).norm(), 1e-7);
  // And both follow the trajectory, to the accuracy of the signal model (first order for the
  // zero-order hold of a smooth signal, second order for kLinear).
  const NavState pred = whole.predict(traj.state(1e-9 * t0), bias);
  const StateError e = stateError(pred, traj.state(1e-9 * t2));
  const bool linear = interp == ImuInterpolation::kLinear;
  EXPECT_LT(e.rot, linear ? 1e-5 : 5e-3);
  EXPECT_LT(e.vel, linear ? 1e-4 : 2e-2);
}

TEST(ImuPreintegration, StraddlingSampleSplitLinear) {
  checkStraddlingSplit(ImuInterpolation::kLinear);
}

TEST(ImuPreintegration, StraddlingSampleSplitZeroOrderHold) {
  checkStraddlingSplit(ImuInterpolation::kZeroOrderHold);
}

TEST(ImuPreintegration, RotatedImuFrameEqualsBodyFrameSamples) {
  std::mt19937 rng(5);
  const AnalyticTrajectory traj;
  const Rot3 R_b_s = canopy::test::randomRot3(rng);
  // The same bias, expressed in each IMU's frame.
  const ImuBias bias_s(Eigen::Vector3d(0.1, 0.2, -0.1), Eigen::Vector3d(0.01, 0.0, -0.02));
  const ImuBias bias_b(R_b_s * bias_s.acc, R_b_s * bias_s.gyro);
  const auto samples_s = sampleTrajectory(traj, 0.0, 0.5, 200.0, bias_s, R_b_s);
  const auto samples_b = sampleTrajectory(traj, 0.0, 0.5, 200.0, bias_b);
  ImuParams params_s = testParams();
  params_s.T_b_s = Pose3(R_b_s, Eigen::Vector3d::Zero());
  ImuPreintegrator pim_s(params_s, bias_s), pim_b(testParams(), bias_b);
  ASSERT_TRUE(pim_s.integrateInterval(samples_s, 0, toNs(0.5)).isOk());
  ASSERT_TRUE(pim_b.integrateInterval(samples_b, 0, toNs(0.5)).isOk());
  EXPECT_LT(pim_s.deltaR().boxminus(pim_b.deltaR()).norm(), 1e-12);
  EXPECT_LT((pim_s.deltaP() - pim_b.deltaP()).norm(), 1e-12);
  EXPECT_LT((pim_s.deltaV() - pim_b.deltaV()).norm(), 1e-12);
  // Bias Jacobians are with respect to the IMU-frame bias: ∂/∂b_s = ∂/∂b_b · R_b_s.
  EXPECT_LT((pim_s.dV_dba() - pim_b.dV_dba() * R_b_s.matrix()).norm(), 1e-12);
  EXPECT_LT((pim_s.dR_dbg() - pim_b.dR_dbg() * R_b_s.matrix()).norm(), 1e-12);
  EXPECT_LT((pim_s.navCovariance() - pim_b.navCovariance()).norm(),
            1e-9 * pim_b.navCovariance().norm());
}

TEST(ImuPreintegration, ResetStartsANewInterval) {
  std::mt19937 rng(9);
  const ImuBias b1 = canopy::test::randomImuBias(rng);
  ImuPreintegrator pim(testParams());
  for (const ImuSample& s : randomSamples(rng, 20, 0.005)) {
    ASSERT_TRUE(pim.integrate(s.acc, s.gyro, 0.005).isOk());
  }
  pim.reset(b1);
  EXPECT_EQ(pim.numSamples(), 0);
  EXPECT_EQ(pim.deltaT(), 0.0);
  EXPECT_TRUE(pim.deltaR().isApprox(Rot3(), 0.0));
  EXPECT_TRUE(pim.deltaP().isZero(0.0));
  EXPECT_TRUE(pim.deltaV().isZero(0.0));
  EXPECT_TRUE(pim.covariance().isZero(0.0));
  EXPECT_TRUE(pim.dR_dbg().isZero(0.0));
  EXPECT_EQ(pim.biasLin().vector(), b1.vector());
  // An empty interval (Δt = 0) predicts the state it starts from.
  const NavState x(Rot3::exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3),
                   Eigen::Vector3d(0.5, 0, 0));
  EXPECT_TRUE(pim.predict(x, b1).isApprox(x, 0.0));
}

bool contains(const Status& st, const std::string& part) {
  return st.message().find(part) != std::string::npos;
}

void expectUnchanged(const ImuPreintegrator& pim) {
  EXPECT_EQ(pim.numSamples(), 0);
  EXPECT_TRUE(pim.covariance().isZero(0.0));
}

TEST(ImuPreintegration, BadInputIsAStatus) {
  ImuPreintegrator pim(testParams());
  const Eigen::Vector3d a(0, 0, 9.81), w(0.1, 0, 0);
  for (double dt : {0.0, -0.005, kNaN, std::numeric_limits<double>::infinity()}) {
    const Status st = pim.integrate(a, w, dt);
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument) << dt;
    EXPECT_TRUE(contains(st, "dt")) << st.toString();
  }
  EXPECT_EQ(pim.integrate(Eigen::Vector3d(kNaN, 0, 0), w, 0.005).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(pim.integrate(a, Eigen::Vector3d(0, kNaN, 0), 0.005).code(),
            StatusCode::kInvalidArgument);
  expectUnchanged(pim);

  std::vector<ImuSample> samples(10);
  for (int k = 0; k < 10; ++k) samples[k] = {1000000000LL + 5000000LL * k, a, w};
  const std::int64_t t0 = samples[0].t_ns, t9 = samples[9].t_ns;

  // Time going backwards, or repeating.
  std::vector<ImuSample> back = samples;
  back[5].t_ns = back[3].t_ns;
  Status st = pim.integrateInterval(back, t0, t9);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(contains(st, "backwards")) << st.toString();
  EXPECT_TRUE(contains(st, std::to_string(back[5].t_ns))) << st.toString();
  // A NaN sample.
  std::vector<ImuSample> nan = samples;
  nan[4].gyro.y() = kNaN;
  st = pim.integrateInterval(nan, t0, t9);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(contains(st, std::to_string(nan[4].t_ns))) << st.toString();
  // Empty or reversed interval.
  EXPECT_EQ(pim.integrateInterval(samples, t9, t0).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(pim.integrateInterval(samples, t0, t0).code(), StatusCode::kInvalidArgument);
  // Samples that do not cover the interval.
  st = pim.integrateInterval(samples, t0 - 1, t9);
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(contains(st, "do not cover")) << st.toString();
  EXPECT_EQ(pim.integrateInterval(samples, t0, t9 + 1).code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(pim.integrateInterval(samples.data(), 1, t0, t9).code(),
            StatusCode::kFailedPrecondition);
  expectUnchanged(pim);

  EXPECT_TRUE(pim.integrateInterval(samples, t0, t9).isOk());
  EXPECT_EQ(pim.numSamples(), 9);
}

TEST(ImuPreintegrationDeathTest, InvalidParamsAreACheckFailure) {
  ImuParams params;  // densities 0: not valid
  EXPECT_DEATH(ImuPreintegrator pim(params), "gyro_noise_density");
}

}  // namespace
}  // namespace canopy::vio
