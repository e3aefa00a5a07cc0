// canopy_bench_imu: nanoseconds per ImuPreintegrator::integrate call (both modes), per IMU
// sample of the IMU-rate state (ImuRatePropagator: the sample integrated, then the state at
// its time, with and without the 15x15 covariance; re-anchored every 40 samples, a 5 Hz
// keyframe at 200 Hz) and per factor linearization (CombinedImuFactor, ImuFactor:
// FixedSizeFactor::linearize into a reused JacobianFactor, i.e. evaluate + whitening; and the
// bare evaluate with Jacobians). One JSON object per line.
#include <chrono>
#include <cstdio>
#include <optional>

#include "vio/backend/imu_rate.h"
#include "vio/imu/combined_imu_factor.h"
#include "vio/imu/imu_factor.h"
#include "vio/imu/preintegration.h"

namespace {

using canopy::vio::ImuPreintegrator;
using Clock = std::chrono::steady_clock;

double nsPer(Clock::time_point t0, Clock::time_point t1, long n) {
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / static_cast<double>(n);
}

void benchIntegrate(ImuPreintegrator::Mode mode, const char* name) {
  const canopy::vio::ImuParams params = canopy::vio::ImuParams::euroc();
  ImuPreintegrator pim(params, canopy::ImuBias(), mode);
  const long n = 2000000;
  Eigen::Vector3d acc(0.3, -0.2, 9.81), gyro(0.5, -0.4, 1.2);
  double checksum = 0.0;
  const auto t0 = Clock::now();
  for (long k = 0; k < n; ++k) {
    if (k % 200 == 0) {  // keyframes at 1 Hz of a 200 Hz IMU
      checksum += pim.deltaP().x();
      pim.reset();
    }
    acc.x() = 0.3 + 1e-7 * static_cast<double>(k % 97);
    if (!pim.integrate(acc, gyro, 0.005).isOk()) return;
  }
  const auto t1 = Clock::now();
  std::printf(
      "{\"bench\": \"imu_integrate\", \"mode\": \"%s\", \"calls\": %ld, \"ns_per_call\": %.1f, "
      "\"checksum\": %.6g}\n",
      name, n, nsPer(t0, t1, n), checksum);
}

// Per sample: ImuRatePropagator::integrate, then predict() at the sample's time (unless
// `predict` is false); the anchor carries a covariance when `covariance` is true.
void benchImuRate(bool predict, bool covariance, const char* name) {
  using namespace canopy;
  using namespace canopy::vio;
  ImuRatePropagator rate(ImuParams::euroc(), ImuInterpolation::kLinear, 50'000'000);
  const std::optional<Matrix15d> cov =
      covariance ? std::optional<Matrix15d>(1e-4 * Matrix15d::Identity()) : std::nullopt;
  const long n = 1000000;
  ImuSample prev, s;
  s.acc = Eigen::Vector3d(0.3, -0.2, 9.81);
  s.gyro = Eigen::Vector3d(0.5, -0.4, 1.2);
  double checksum = 0.0;
  const auto t0 = Clock::now();
  for (long k = 0; k < n; ++k) {
    s.t_ns = k * 5'000'000;
    if (k % 40 == 0) {
      rate.anchor(static_cast<std::uint64_t>(k / 40), s.t_ns, NavState(), ImuBias(), cov);
    }
    s.acc.x() = 0.3 + 1e-7 * static_cast<double>(k % 97);
    if (k > 0 && !rate.integrate(prev, s).isOk()) return;
    prev = s;
    if (predict) {
      const Expected<ImuRateState> x = rate.predict(s.t_ns);
      if (!x.isOk()) return;
      checksum += x->T_w_b.translation().x() + (x->covariance ? (*x->covariance)(3, 3) : 0.0);
    }
  }
  const auto t1 = Clock::now();
  std::printf(
      "{\"bench\": \"imu_rate_state\", \"per_sample\": \"%s\", \"samples\": %ld, "
      "\"ns_per_sample\": %.1f, \"checksum\": %.6g}\n",
      name, n, nsPer(t0, t1, n), checksum);
}

}  // namespace

int main() {
  using namespace canopy;
  using namespace canopy::vio;
  benchIntegrate(ImuPreintegrator::Mode::kCombined, "combined");
  benchIntegrate(ImuPreintegrator::Mode::kConstantBias, "constant_bias");
  benchImuRate(false, false, "integrate");
  benchImuRate(true, false, "integrate+predict");
  benchImuRate(true, true, "integrate+predict+covariance");

  const ImuParams params = ImuParams::euroc();
  ImuPreintegrator pim(params), plain(params, ImuBias(), ImuPreintegrator::Mode::kConstantBias);
  for (int k = 0; k < 40; ++k) {  // 0.2 s: a 5 Hz keyframe interval
    const Eigen::Vector3d acc(0.3, -0.2 + 0.01 * k, 9.81), gyro(0.5, -0.4, 1.2);
    if (!pim.integrate(acc, gyro, 0.005).isOk() || !plain.integrate(acc, gyro, 0.005).isOk()) {
      return 1;
    }
  }
  auto combined = CombinedImuFactor::create(X(0), V(0), B(0), X(1), V(1), B(1), pim);
  auto imu = ImuFactor::create(X(0), V(0), X(1), V(1), B(0), plain);
  if (!combined.isOk() || !imu.isOk()) return 1;
  Values values;
  const NavState x0(Rot3::exp(Eigen::Vector3d(0.1, 0.2, 0.3)), Eigen::Vector3d(1, 2, 3),
                    Eigen::Vector3d(0.5, 0.1, 0));
  const NavState x1 = pim.predict(x0, ImuBias());
  if (!values.insert(X(0), x0.pose()).isOk() || !values.insert(V(0), x0.velocity()).isOk() ||
      !values.insert(B(0), ImuBias()).isOk() || !values.insert(X(1), x1.pose()).isOk() ||
      !values.insert(V(1), x1.velocity()).isOk() || !values.insert(B(1), ImuBias()).isOk()) {
    return 1;
  }
  const long n = 200000;
  JacobianFactor jf;
  double checksum = 0.0;
  auto t0 = Clock::now();
  for (long k = 0; k < n; ++k) {
    if (!(*combined)->linearize(values, &jf).isOk()) return 1;
    checksum += jf.b()[0];
  }
  auto t1 = Clock::now();
  std::printf(
      "{\"bench\": \"combined_imu_factor_linearize\", \"calls\": %ld, \"ns_per_call\": %.1f, "
      "\"checksum\": %.6g}\n",
      n, nsPer(t0, t1, n), checksum);

  CombinedImuFactor::Residual r;
  CombinedImuFactor::JPose J_T_i, J_T_j;
  CombinedImuFactor::JVel J_v_i, J_v_j;
  CombinedImuFactor::JBias J_b_i, J_b_j;
  t0 = Clock::now();
  for (long k = 0; k < n; ++k) {
    (*combined)->evaluate(x0.pose(), x0.velocity(), ImuBias(), x1.pose(), x1.velocity(), ImuBias(),
                          &r, &J_T_i, &J_v_i, &J_b_i, &J_T_j, &J_v_j, &J_b_j);
    checksum += J_T_i(0, 0);
  }
  t1 = Clock::now();
  std::printf(
      "{\"bench\": \"combined_imu_factor_evaluate_jacobians\", \"calls\": %ld, "
      "\"ns_per_call\": %.1f, \"checksum\": %.6g}\n",
      n, nsPer(t0, t1, n), checksum);

  JacobianFactor jf9;
  t0 = Clock::now();
  for (long k = 0; k < n; ++k) {
    if (!(*imu)->linearize(values, &jf9).isOk()) return 1;
    checksum += jf9.b()[0];
  }
  t1 = Clock::now();
  std::printf(
      "{\"bench\": \"imu_factor_linearize\", \"calls\": %ld, \"ns_per_call\": %.1f, "
      "\"checksum\": %.6g}\n",
      n, nsPer(t0, t1, n), checksum);
  return 0;
}
