// ConstantVelocityFactor: where no IMU measurement covers an interval (an IMU gap, see
// vio/backend/backend.h), a weak motion model holds the attitude and links the positions to
// the velocities:
//
//   r_R = Log(R_iᵀ·R_j)                          (attitude held, 3)
//   r_p = p_j - p_i - ½·(v_i + v_j)·Δt           (world frame, 3)
//
// r_p is the trapezoidal rule of ṗ = v, exact for constant acceleration. With the
// velocities' random walk (BetweenFactor<Vector3>) this is the constant-velocity prior of a
// visual-only interval: vision keeps the velocities observable through the positions, so the
// IMU factors after the gap start from a velocity that agrees with the motion.
//
// Jacobians (right perturbation T ⊞ (ω, ρ): R ← R·Exp(ω), p ← p + R·ρ to first order), with
// E = R_iᵀR_j and J = Jr⁻¹(r_R):
//   ∂r_R/∂ω_i = -J·Eᵀ, ∂r_R/∂ω_j = J, ∂r_R/∂ρ = 0;
//   ∂r_p/∂ρ_i = -R_i, ∂r_p/∂ρ_j = R_j, ∂r_p/∂ω = 0, ∂r_p/∂v_i = ∂r_p/∂v_j = -½·Δt·I.
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "core/common/expected.h"
#include "core/graph/fixed_size_factor.h"
#include "core/manifold/pose3.h"

namespace canopy::vio {

class ConstantVelocityFactor
    : public FixedSizeFactor<ConstantVelocityFactor, 6, Pose3, Eigen::Vector3d, Pose3,
                             Eigen::Vector3d> {
  using Base =
      FixedSizeFactor<ConstantVelocityFactor, 6, Pose3, Eigen::Vector3d, Pose3, Eigen::Vector3d>;

 public:
  using JPose = Base::Jacobian<Pose3>;
  using JVel = Base::Jacobian<Eigen::Vector3d>;

  // Standard deviations over the interval: `sigma_rad` of the attitude change, `sigma_m` of
  // the position. kInvalidArgument for a non-positive or non-finite Δt or sigma.
  static Expected<std::unique_ptr<ConstantVelocityFactor>> create(Key x_i, Key v_i, Key x_j,
                                                                  Key v_j, double dt_s,
                                                                  double sigma_rad,
                                                                  double sigma_m) {
    auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
    if (!positive(dt_s) || !positive(sigma_rad) || !positive(sigma_m)) {
      return Status(StatusCode::kInvalidArgument,
                    "ConstantVelocityFactor " + x_i.toString() + " -> " + x_j.toString() +
                        ": dt = " + std::to_string(dt_s) + " s, sigmas " +
                        std::to_string(sigma_rad) + " rad, " + std::to_string(sigma_m) + " m");
    }
    Eigen::Matrix<double, 6, 1> sigmas;
    sigmas << Eigen::Vector3d::Constant(sigma_rad), Eigen::Vector3d::Constant(sigma_m);
    Expected<NoiseModel> noise = NoiseModel::diagonal(sigmas);
    if (!noise.isOk()) return noise.status();
    return std::unique_ptr<ConstantVelocityFactor>(
        new ConstantVelocityFactor(x_i, v_i, x_j, v_j, dt_s, std::move(noise).value()));
  }

  bool evaluate(const Pose3& T_i, const Eigen::Vector3d& v_i, const Pose3& T_j,
                const Eigen::Vector3d& v_j, Residual* r, JPose* d_T_i, JVel* d_v_i, JPose* d_T_j,
                JVel* d_v_j) const {
    const Rot3 E = T_i.rotation().inverse() * T_j.rotation();
    const Eigen::Vector3d r_R = E.log();
    r->head<3>() = r_R;
    r->tail<3>() = T_j.translation() - T_i.translation() - 0.5 * dt_ * (v_i + v_j);
    const Eigen::Matrix3d J = Rot3::rightJacobianInverse(r_R);
    if (d_T_i != nullptr) {
      d_T_i->setZero();
      d_T_i->topLeftCorner<3, 3>() = -J * E.matrix().transpose();
      d_T_i->bottomRightCorner<3, 3>() = -T_i.rotation().matrix();
    }
    if (d_T_j != nullptr) {
      d_T_j->setZero();
      d_T_j->topLeftCorner<3, 3>() = J;
      d_T_j->bottomRightCorner<3, 3>() = T_j.rotation().matrix();
    }
    if (d_v_i != nullptr) {
      d_v_i->setZero();
      d_v_i->bottomRows<3>() = -0.5 * dt_ * Eigen::Matrix3d::Identity();
    }
    if (d_v_j != nullptr) {
      d_v_j->setZero();
      d_v_j->bottomRows<3>() = -0.5 * dt_ * Eigen::Matrix3d::Identity();
    }
    return true;
  }

  double dt() const { return dt_; }

 private:
  ConstantVelocityFactor(Key x_i, Key v_i, Key x_j, Key v_j, double dt_s, NoiseModel noise)
      : Base({x_i, v_i, x_j, v_j}, std::move(noise)), dt_(dt_s) {}

  double dt_;
};

}  // namespace canopy::vio
