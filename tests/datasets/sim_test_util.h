// Helpers shared by the simulator tests: an exact zero-order-hold IMU integrator, and a run
// of the simulator collected in memory.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "core/manifold/rot3.h"
#include "datasets/simulator/simulator.h"

namespace canopy::datasets::test {

struct NavSample {
  Rot3 R;
  Eigen::Vector3d p, v;
};

// Γ2(θ) = ∫₀¹ (1 - s) Exp(sθ) ds = ½I + (θ - sin θ)/θ³ [θ]× + (θ² + 2cos θ - 2)/(2θ⁴) [θ]×²
// (from Rodrigues' formula, term by term), with its Taylor series for small θ.
inline Eigen::Matrix3d gamma2(const Eigen::Vector3d& theta_vec) {
  const double t = theta_vec.norm();
  const Eigen::Matrix3d W = Rot3::hat(theta_vec);
  double c1, c2;
  if (t < 1e-4) {
    c1 = 1.0 / 6.0 - t * t / 120.0;
    c2 = 1.0 / 24.0 - t * t / 720.0;
  } else {
    c1 = (t - std::sin(t)) / (t * t * t);
    c2 = (t * t + 2.0 * std::cos(t) - 2.0) / (2.0 * t * t * t * t);
  }
  return 0.5 * Eigen::Matrix3d::Identity() + c1 * W + c2 * W * W;
}

// Integrates one sample held constant over dt exactly: with ω and a constant in the body
// frame, R(s) = R·Exp(ωs), so
//   v' = v + g dt + R·Γ1(ω dt)·a dt,  Γ1(θ) = ∫₀¹ Exp(sθ) ds = Jl(θ),
//   p' = p + v dt + ½ g dt² + R·Γ2(ω dt)·a dt².
inline void integrateZeroOrderHold(const Eigen::Vector3d& omega, const Eigen::Vector3d& acc,
                                   double dt, double gravity, NavSample* x) {
  const Eigen::Vector3d theta = omega * dt;
  const Eigen::Vector3d g(0, 0, -gravity);
  const Eigen::Matrix3d R = x->R.matrix();
  const Eigen::Vector3d dv = R * (Rot3::leftJacobian(theta) * acc) * dt;
  const Eigen::Vector3d dp = R * (gamma2(theta) * acc) * dt * dt;
  x->p += x->v * dt + 0.5 * g * dt * dt + dp;
  x->v += g * dt + dv;
  x->R = x->R * Rot3::exp(theta);
}

// The first-order update most preintegration code uses (Forster et al. 2017, eq. (24)-(26)
// in the discrete form): the specific force rotated with the attitude at the interval start.
inline void integrateEuler(const Eigen::Vector3d& omega, const Eigen::Vector3d& acc, double dt,
                           double gravity, NavSample* x) {
  const Eigen::Vector3d a_w = x->R.matrix() * acc + Eigen::Vector3d(0, 0, -gravity);
  x->p += x->v * dt + 0.5 * a_w * dt * dt;
  x->v += a_w * dt;
  x->R = x->R * Rot3::exp(omega * dt);
}

struct SimulationRun {
  std::vector<SimulationStep> steps;
  std::vector<Eigen::Vector3d> landmarks;
  SimulationStats stats;
};

inline SimulationRun runSimulation(Simulator sim) {
  SimulationRun run;
  SimulationStep step;
  while (sim.next(&step)) run.steps.push_back(step);
  run.landmarks = sim.landmarks();
  run.stats = sim.stats();
  return run;
}

struct DriftResult {
  double max_position_error = 0.0;
  double max_rotation_error = 0.0;
  double max_velocity_error = 0.0;
};

// Integrates the measured IMU of `steps` minus the ground-truth biases from the first true
// state, and compares with the ground truth at every sample time.
template <class Integrator>
DriftResult integrateAndCompare(const std::vector<SimulationStep>& steps, double dt, double gravity,
                                Integrator integrate) {
  DriftResult r;
  NavSample x{steps.front().state.T_w_b.rotation(), steps.front().state.T_w_b.translation(),
              steps.front().state.v_w};
  for (std::size_t k = 0; k + 1 < steps.size(); ++k) {
    const SimulationStep& s = steps[k];
    integrate(s.imu.gyro - s.state.bias_gyro, s.imu.acc - s.state.bias_acc, dt, gravity, &x);
    const GroundTruthState& truth = steps[k + 1].state;
    r.max_position_error = std::max(r.max_position_error, (x.p - truth.T_w_b.translation()).norm());
    r.max_velocity_error = std::max(r.max_velocity_error, (x.v - truth.v_w).norm());
    r.max_rotation_error =
        std::max(r.max_rotation_error, (truth.T_w_b.rotation().inverse() * x.R).log().norm());
  }
  return r;
}

// A higher-order check of the same samples: the samples are exact derivatives at the interval
// midpoints t_k + Δt/2, so a cubic (4-point Lagrange) interpolation through them recovers
// ω(t) and a(t) to O(Δt⁴) between samples; each interval is then integrated in `substeps`
// zero-order-hold pieces at the interpolated midpoint values (error O((Δt/substeps)²)).
// Starts at steps[2] (the interpolation needs two samples before) and ends three samples
// before the end.
inline DriftResult integrateInterpolatedAndCompare(const std::vector<SimulationStep>& steps,
                                                   double dt, double gravity, int substeps) {
  DriftResult r;
  const auto value = [&steps](double x, bool gyro) {
    const int i = static_cast<int>(std::floor(x));
    const double f = x - i;
    const double w[4] = {-f * (f - 1) * (f - 2) / 6.0, (f + 1) * (f - 1) * (f - 2) / 2.0,
                         -(f + 1) * f * (f - 2) / 2.0, (f + 1) * f * (f - 1) / 6.0};
    Eigen::Vector3d out = Eigen::Vector3d::Zero();
    for (int j = 0; j < 4; ++j) {
      const SimulationStep& s = steps[static_cast<std::size_t>(i - 1 + j)];
      out += w[j] * (gyro ? Eigen::Vector3d(s.imu.gyro - s.state.bias_gyro)
                          : Eigen::Vector3d(s.imu.acc - s.state.bias_acc));
    }
    return out;
  };
  NavSample x{steps[2].state.T_w_b.rotation(), steps[2].state.T_w_b.translation(),
              steps[2].state.v_w};
  const double h = dt / substeps;
  for (std::size_t k = 2; k + 3 < steps.size(); ++k) {
    for (int j = 0; j < substeps; ++j) {
      // Sample i sits at t_i + Δt/2, i.e. at index coordinate i; this substep's midpoint is at
      // t_k + (j + ½)h, index coordinate k + (j + ½)/substeps - ½.
      const double xi = static_cast<double>(k) + (j + 0.5) / substeps - 0.5;
      integrateZeroOrderHold(value(xi, true), value(xi, false), h, gravity, &x);
    }
    const GroundTruthState& truth = steps[k + 1].state;
    r.max_position_error = std::max(r.max_position_error, (x.p - truth.T_w_b.translation()).norm());
    r.max_velocity_error = std::max(r.max_velocity_error, (x.v - truth.v_w).norm());
    r.max_rotation_error =
        std::max(r.max_rotation_error, (truth.T_w_b.rotation().inverse() * x.R).log().norm());
  }
  return r;
}

inline SimulatorConfig noiseFreeConfig() {
  SimulatorConfig c;
  c.gyro_noise_density = 0;
  c.acc_noise_density = 0;
  c.gyro_random_walk = 0;
  c.acc_random_walk = 0;
  c.pixel_noise_sigma = 0;
  c.outlier_fraction = 0;
  return c;
}

}  // namespace canopy::datasets::test
