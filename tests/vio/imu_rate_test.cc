// The IMU-rate state (vio/backend/imu_rate.h): exact on noiseless constant-acceleration,
// constant-rotation motion; the covariance's keyframe part against a numerical Jacobian and
// the whole against a Monte-Carlo run with IMU noise; and Backend::predict against its batch
// twin, a fresh preintegration from the newest keyframe output.
#include "vio/backend/imu_rate.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <random>
#include <vector>

#include "tests/vio/sim_driver.h"
#include "vio/backend/backend.h"

namespace canopy::vio {
namespace {

constexpr std::int64_t kDt = 5'000'000;  // 200 Hz
constexpr std::int64_t kT0 = 1'000'000'000;

// R(t) = R0·Exp(ω·t), p(t) = p0 + v0·t + ½a·t², v(t) = v0 + a·t (world acceleration a).
struct Motion {
  Rot3 R0 = Rot3::exp(Eigen::Vector3d(0.2, -0.1, 0.4));
  Eigen::Vector3d w = Eigen::Vector3d(0.3, -0.5, 0.8);  // body rate [rad/s]
  Eigen::Vector3d p0 = Eigen::Vector3d(1.0, -2.0, 0.5);
  Eigen::Vector3d v0 = Eigen::Vector3d(0.4, 0.1, -0.2);
  Eigen::Vector3d a = Eigen::Vector3d(0.7, -0.3, 0.2);
  Eigen::Vector3d g = Eigen::Vector3d(0.0, 0.0, -9.81);
  ImuBias bias = ImuBias(Eigen::Vector3d(0.05, -0.02, 0.03), Eigen::Vector3d(0.004, 0.002, -0.003));

  double s(std::int64_t t_ns) const { return static_cast<double>(t_ns - kT0) * 1e-9; }
  NavState state(std::int64_t t_ns) const {
    const double t = s(t_ns);
    return NavState(R0 * Rot3::exp(w * t), p0 + v0 * t + 0.5 * a * t * t, v0 + a * t);
  }
  // Zero-order-hold sample k: the specific force at the middle of [t_k, t_k + dt], which the
  // preintegration's mid-step attitude rotates into exactly (a - g) (see preintegration.h).
  ImuSample sample(std::int64_t t_ns) const {
    const Rot3 R_mid = state(t_ns + kDt / 2).attitude();
    ImuSample out;
    out.t_ns = t_ns;
    out.acc = R_mid.matrix().transpose() * (a - g) + bias.acc;
    out.gyro = w + bias.gyro;
    return out;
  }
};

ImuParams quietImu() {
  ImuParams p = ImuParams::euroc();
  p.gravity_w = Motion().g;
  return p;
}

// The 15-dim difference b ⊟ a in the covariance's chart.
Eigen::Matrix<double, 15, 1> difference(const ImuRateState& b, const ImuRateState& a) {
  Eigen::Matrix<double, 15, 1> d;
  d.head<6>() = b.T_w_b.boxminus(a.T_w_b);
  d.segment<3>(6) = b.v_w - a.v_w;
  d.tail<6>() = b.bias.boxminus(a.bias);
  return d;
}

// Propagates from `state`/`bias` at kT0 over `n` samples of `samples` (the first at kT0).
ImuRateState propagate(const ImuParams& imu, const std::vector<ImuSample>& samples, int n,
                       const NavState& state, const ImuBias& bias,
                       const std::optional<Matrix15d>& cov) {
  ImuRatePropagator rate(imu, ImuInterpolation::kZeroOrderHold, 50'000'000);
  rate.anchor(3, kT0, state, bias, cov);
  for (int k = 1; k <= n; ++k) EXPECT_TRUE(rate.integrate(samples[k - 1], samples[k]).isOk());
  return rate.predict(samples[n].t_ns).value();
}

TEST(ImuRate, NoiselessConstantAccelerationAndRotationIsExact) {
  const Motion m;
  ImuRatePropagator rate(quietImu(), ImuInterpolation::kZeroOrderHold, 50'000'000);
  EXPECT_EQ(rate.predict(kT0).status().code(), StatusCode::kFailedPrecondition);
  rate.anchor(7, kT0, m.state(kT0), m.bias, std::nullopt);
  ImuSample prev = m.sample(kT0);
  double worst = 0.0;
  for (int k = 1; k <= 400; ++k) {  // 2 s
    const ImuSample s = m.sample(kT0 + k * kDt);
    ASSERT_TRUE(rate.integrate(prev, s).isOk());
    prev = s;
    const ImuRateState x = rate.predict(s.t_ns).value();
    const NavState truth = m.state(s.t_ns);
    EXPECT_EQ(x.keyframe_index, 7u);
    EXPECT_EQ(x.keyframe_t_ns, kT0);
    EXPECT_FALSE(x.covariance.has_value());
    worst = std::max({worst, (x.T_w_b.translation() - truth.position()).norm(),
                      (x.v_w - truth.velocity()).norm(),
                      x.T_w_b.rotation().boxminus(truth.attitude()).norm()});
    ASSERT_LT(worst, 1e-9) << "sample " << k;
  }
  EXPECT_EQ(rate.preintegrator().numSamples(), 400);  // one step per sample: incremental
  // Before the newest sample, and beyond the longest extrapolation: refused.
  EXPECT_EQ(rate.predict(prev.t_ns - 1).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(rate.predict(prev.t_ns + 50'000'001).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_TRUE(rate.predict(prev.t_ns + 2'000'000).isOk());
}

TEST(ImuRate, GapStopsThePropagationUntilTheNextAnchor) {
  const Motion m;
  ImuRatePropagator rate(quietImu(), ImuInterpolation::kZeroOrderHold, 50'000'000);
  rate.anchor(0, kT0, m.state(kT0), m.bias, std::nullopt);
  ASSERT_TRUE(rate.integrate(m.sample(kT0), m.sample(kT0 + 60'000'000)).isOk());
  const Status st = rate.predict(kT0 + 60'000'000).status();
  EXPECT_EQ(st.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(st.message().find("IMU gap from 1000000000 to 1060000000"), std::string::npos)
      << st.message();
  rate.anchor(1, kT0 + 60'000'000, m.state(kT0 + 60'000'000), m.bias, std::nullopt);
  EXPECT_TRUE(rate.predict(kT0 + 60'000'000).isOk());
}

TEST(ImuRate, KeyframePartOfTheCovarianceMatchesANumericalJacobian) {
  const Motion m;
  const ImuParams imu = quietImu();
  std::vector<ImuSample> samples;
  for (int k = 0; k <= 60; ++k) samples.push_back(m.sample(kT0 + k * kDt));
  const NavState x0 = m.state(kT0);
  const ImuRateState nominal = propagate(imu, samples, 60, x0, m.bias, std::nullopt);
  // J: columns the anchor perturbed in its 15-dim chart (central differences).
  Matrix15d J;
  const double eps = 1e-6;
  for (int i = 0; i < 15; ++i) {
    Eigen::Matrix<double, 15, 1> d = Eigen::Matrix<double, 15, 1>::Zero();
    ImuRateState plus, minus;
    for (int sign : {1, -1}) {
      d[i] = sign * eps;
      const Pose3 T = x0.pose().boxplus(d.head<6>());
      const NavState x(T, x0.velocity() + d.segment<3>(6));
      const ImuRateState r = propagate(imu, samples, 60, x, m.bias.boxplus(d.tail<6>()),
                                       std::nullopt);
      (sign > 0 ? plus : minus) = r;
    }
    J.col(i) = (difference(plus, nominal) - difference(minus, nominal)) / (2 * eps);
  }
  std::mt19937 rng(5);
  std::normal_distribution<double> n01;
  Matrix15d L;
  for (int r = 0; r < 15; ++r) {
    for (int c = 0; c < 15; ++c) L(r, c) = c <= r ? 0.1 * n01(rng) : 0.0;
  }
  const Matrix15d P0 = L * L.transpose() + 1e-4 * Matrix15d::Identity();
  const Matrix15d with = *propagate(imu, samples, 60, x0, m.bias, P0).covariance;
  const Matrix15d without =
      *propagate(imu, samples, 60, x0, m.bias, Matrix15d::Zero().eval()).covariance;
  const Matrix15d expected = J * P0 * J.transpose();
  // The bias columns: the numerical one re-integrates at the other bias, the analytic one is
  // the first-order correction (eq. 44): equal to O(δb·Δt²), far below this tolerance.
  EXPECT_LT((with - without - expected).cwiseAbs().maxCoeff(),
            1e-6 * expected.cwiseAbs().maxCoeff())
      << "analytic\n" << (with - without) << "\nnumerical\n" << expected;
}

TEST(ImuRate, CovarianceMatchesMonteCarloWithImuNoise) {
  const Motion m;
  ImuParams imu = quietImu();
  imu.gyro_noise_density = 2e-3;
  imu.accel_noise_density = 2e-2;
  imu.gyro_random_walk = 1e-12;  // the bias is constant here: its spread is the keyframe's
  imu.accel_random_walk = 1e-12;
  constexpr int kSamples = 40;  // 0.2 s, a keyframe interval
  std::vector<ImuSample> truth;
  for (int k = 0; k <= kSamples; ++k) truth.push_back(m.sample(kT0 + k * kDt));
  Eigen::Matrix<double, 15, 1> sigmas;
  // Keyframe sigmas of the size of what the IMU noise adds over the interval, so that the
  // run checks both parts.
  sigmas << 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2, 0.02, 0.02, 0.02, 1e-3, 1e-3,
      1e-3;
  const Matrix15d P0 = sigmas.cwiseAbs2().asDiagonal();
  const NavState x0 = m.state(kT0);
  const ImuRateState reference = propagate(imu, truth, kSamples, x0, m.bias, P0);
  ImuRateState exact;  // the true state and bias at the end
  const NavState xt = m.state(truth[kSamples].t_ns);
  exact.T_w_b = xt.pose();
  exact.v_w = xt.velocity();
  exact.bias = m.bias;

  std::mt19937 rng(11);
  std::normal_distribution<double> n01;
  const double sg = imu.gyro_noise_density / std::sqrt(kDt * 1e-9);
  const double sa = imu.accel_noise_density / std::sqrt(kDt * 1e-9);
  constexpr int kRuns = 3000;
  Matrix15d sample_cov = Matrix15d::Zero();
  std::vector<ImuSample> noisy = truth;
  for (int run = 0; run < kRuns; ++run) {
    Eigen::Matrix<double, 15, 1> d;
    for (int i = 0; i < 15; ++i) d[i] = sigmas[i] * n01(rng);
    for (int k = 0; k <= kSamples; ++k) {
      for (int i = 0; i < 3; ++i) {
        noisy[k].gyro[i] = truth[k].gyro[i] + sg * n01(rng);
        noisy[k].acc[i] = truth[k].acc[i] + sa * n01(rng);
      }
    }
    const NavState x(x0.pose().boxplus(d.head<6>()), x0.velocity() + d.segment<3>(6));
    const ImuRateState est =
        propagate(imu, noisy, kSamples, x, m.bias.boxplus(d.tail<6>()), std::nullopt);
    const Eigen::Matrix<double, 15, 1> e = difference(est, exact);
    sample_cov += e * e.transpose() / kRuns;
  }
  const Matrix15d& P = *reference.covariance;
  // Each variance within 12% (the estimate's own spread is √(2/3000) ≈ 2.6%), and the
  // correlations within 0.08 of the predicted ones.
  for (int i = 0; i < 15; ++i) {
    EXPECT_NEAR(sample_cov(i, i) / P(i, i), 1.0, 0.12) << "index " << i;
    for (int j = 0; j < i; ++j) {
      const double rho_mc = sample_cov(i, j) / std::sqrt(sample_cov(i, i) * sample_cov(j, j));
      const double rho = P(i, j) / std::sqrt(P(i, i) * P(j, j));
      EXPECT_NEAR(rho_mc, rho, 0.08) << "(" << i << ", " << j << ")";
    }
  }
  // The IMU noise's part is a large share of the rotation and velocity variances: the run
  // checks it, not only the keyframe's.
  const Matrix15d noise_only =
      *propagate(imu, truth, kSamples, x0, m.bias, Matrix15d::Zero().eval()).covariance;
  EXPECT_GT(noise_only(0, 0), 0.3 * P(0, 0));
  EXPECT_GT(noise_only(6, 6), 0.3 * P(6, 6));
}

TEST(ImuRate, BackendPredictEqualsAFreshPreintegrationFromTheNewestKeyframe) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 4.0, 0.0), 4.0, 3);
  BackendParams params;
  params.lag_s = 2.0;
  params.covariance_every_n_keyframes = 1;
  const ImuParams imu = test::imuParamsOf(sim);
  std::unique_ptr<Backend> backend = Backend::create(params, imu, test::cameraOf(sim)).value();
  const ImuParams inflated = params.inflate(imu);
  datasets::SimulationStep step;
  bool started = false;
  std::vector<ImuSample> samples;
  KeyframeOutput newest;
  bool has_keyframe = false;
  int checked = 0;
  double worst = 0.0, worst_truth = 0.0;
  while (sim.next(&step)) {
    samples.push_back({step.imu.t_ns, step.imu.acc, step.imu.gyro});
    test::feedStep(backend.get(), step, &started);
    KeyframeOutput out;
    while (backend->popOutput(&out)) {
      ASSERT_TRUE(out.status.isOk());
      ASSERT_TRUE(out.covariance.has_value());
      newest = out;
      has_keyframe = true;
    }
    const std::int64_t t = step.imu.t_ns;
    Expected<ImuRateState> x = backend->predict(t);
    if (!has_keyframe) {
      EXPECT_EQ(x.status().code(), StatusCode::kFailedPrecondition);
      continue;
    }
    ASSERT_TRUE(x.isOk()) << x.status().toString();
    EXPECT_EQ(x->keyframe_index, newest.index);
    ASSERT_TRUE(x->covariance.has_value());
    // The twin: integrateInterval over [t_k, t] of everything since the keyframe, at once.
    NavState twin(newest.T_w_b, newest.v_w);
    if (t > newest.t_ns) {
      ImuPreintegrator pim(inflated, newest.bias);
      ASSERT_TRUE(pim.integrateInterval(samples, newest.t_ns, t, params.imu_interpolation).isOk());
      twin = pim.predict(twin, newest.bias);
    }
    worst = std::max({worst, (x->T_w_b.translation() - twin.position()).norm(),
                      (x->v_w - twin.velocity()).norm(),
                      x->T_w_b.rotation().boxminus(twin.attitude()).norm()});
    worst_truth =
        std::max(worst_truth, (x->T_w_b.translation() - step.state.T_w_b.translation()).norm());
    const Eigen::LLT<Matrix15d> llt(*x->covariance);
    EXPECT_EQ(llt.info(), Eigen::Success) << "at " << t;
    ++checked;
  }
  EXPECT_GT(checked, 700);
  EXPECT_LT(worst, 1e-9);
  EXPECT_LT(worst_truth, 0.1);
}

}  // namespace
}  // namespace canopy::vio
