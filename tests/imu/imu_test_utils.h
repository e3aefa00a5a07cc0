// Shared inputs of the IMU tests: an analytic trajectory with closed-form body rates and
// specific forces, sample generation from it, and noise parameters.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/manifold/imu_bias.h"
#include "core/manifold/nav_state.h"
#include "core/manifold/rot3.h"
#include "vio/imu/imu_params.h"
#include "vio/imu/preintegration.h"

namespace canopy::vio::test {

// R(t) = Exp(α(t)·u)·Exp(β(t)·w), so ω_b = α̇·Exp(β·w)ᵀ·u + β̇·w exactly; p(t) is a sum of
// sinusoids and a quadratic with closed-form derivatives. Rotation rates up to ~1.5 rad/s,
// accelerations up to ~2 m/s².
struct AnalyticTrajectory {
  Eigen::Vector3d u = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  Eigen::Vector3d w = Eigen::Vector3d(-0.6, 0.2, 0.4).normalized();
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);

  double alpha(double t) const { return 0.9 * t + 0.4 * std::sin(1.3 * t); }
  double alphaDot(double t) const { return 0.9 + 0.52 * std::cos(1.3 * t); }
  double beta(double t) const { return 0.7 * std::sin(1.1 * t) + 0.5; }
  double betaDot(double t) const { return 0.77 * std::cos(1.1 * t); }

  Rot3 attitude(double t) const { return Rot3::exp(alpha(t) * u) * Rot3::exp(beta(t) * w); }
  Eigen::Vector3d position(double t) const {
    return {2.0 * std::sin(0.8 * t), 1.5 * std::cos(0.6 * t) + 0.2 * t * t,
            0.3 * std::sin(1.7 * t)};
  }
  Eigen::Vector3d velocity(double t) const {
    return {1.6 * std::cos(0.8 * t), -0.9 * std::sin(0.6 * t) + 0.4 * t, 0.51 * std::cos(1.7 * t)};
  }
  Eigen::Vector3d acceleration(double t) const {
    return {-1.28 * std::sin(0.8 * t), -0.54 * std::cos(0.6 * t) + 0.4, -0.867 * std::sin(1.7 * t)};
  }
  NavState state(double t) const { return NavState(attitude(t), position(t), velocity(t)); }
  Eigen::Vector3d omegaBody(double t) const {
    return alphaDot(t) * (Rot3::exp(beta(t) * w).matrix().transpose() * u) + betaDot(t) * w;
  }
  Eigen::Vector3d specificForceBody(double t) const {
    return attitude(t).matrix().transpose() * (acceleration(t) - gravity);
  }
};

// Noise-free samples at `rate_hz` from t0 (inclusive) to past t1, biased by `bias`, as an IMU
// whose frame is rotated from the body by R_b_s measures them.
inline std::vector<ImuSample> sampleTrajectory(const AnalyticTrajectory& traj, double t0, double t1,
                                               double rate_hz, const ImuBias& bias,
                                               const Rot3& R_b_s = Rot3()) {
  std::vector<ImuSample> out;
  const std::int64_t t0_ns = static_cast<std::int64_t>(std::llround(t0 * 1e9));
  const double step_ns = 1e9 / rate_hz;
  for (int k = 0;; ++k) {
    const std::int64_t t_ns = t0_ns + static_cast<std::int64_t>(std::llround(k * step_ns));
    const double t = static_cast<double>(t_ns) * 1e-9;
    ImuSample s;
    s.t_ns = t_ns;
    s.acc = R_b_s.matrix().transpose() * traj.specificForceBody(t) + bias.acc;
    s.gyro = R_b_s.matrix().transpose() * traj.omegaBody(t) + bias.gyro;
    out.push_back(s);
    if (t > t1) break;
  }
  return out;
}

inline std::int64_t toNs(double t) { return static_cast<std::int64_t>(std::llround(t * 1e9)); }

// Larger than EuRoC's, so that covariance and Monte Carlo tests see the noise clearly.
inline ImuParams testParams() {
  ImuParams p;
  p.gyro_noise_density = 2e-3;
  p.accel_noise_density = 2e-2;
  p.gyro_random_walk = 5e-3;
  p.accel_random_walk = 5e-2;
  return p;
}

}  // namespace canopy::vio::test
