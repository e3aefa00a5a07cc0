// NavState: the navigation state of a body, (R_w_b, p_w, v_w): attitude, position and
// velocity of the body (IMU) frame in the world frame.
//
// Tangent δ = (δθ, δp, δv) ∈ R⁹, all three expressed in the body frame (see rot3.h):
//   X ⊞ δ = (R·Exp(δθ), p + R·δp, v + R·δv),
//   Y ⊟ X = (Log(R_Xᵀ R_Y), R_Xᵀ(p_Y - p_X), R_Xᵀ(v_Y - v_X)).
// This is the chart of Forster et al., TRO 2017, §VI-A, used by the IMU factors.
#pragma once

#include <Eigen/Core>

#include "core/manifold/pose3.h"
#include "core/manifold/rot3.h"

namespace canopy {

class NavState {
 public:
  using Tangent = Eigen::Matrix<double, 9, 1>;
  static constexpr int kDim = 9;

  NavState() : p_(Eigen::Vector3d::Zero()), v_(Eigen::Vector3d::Zero()) {}
  NavState(const Rot3& R_w_b, const Eigen::Vector3d& p_w, const Eigen::Vector3d& v_w)
      : R_(R_w_b), p_(p_w), v_(v_w) {}
  NavState(const Pose3& T_w_b, const Eigen::Vector3d& v_w)
      : R_(T_w_b.rotation()), p_(T_w_b.translation()), v_(v_w) {}

  const Rot3& attitude() const { return R_; }
  const Eigen::Vector3d& position() const { return p_; }
  const Eigen::Vector3d& velocity() const { return v_; }
  Pose3 pose() const { return Pose3(R_, p_); }

  NavState boxplus(const Tangent& delta) const;
  Tangent boxminus(const NavState& a) const;

  bool isApprox(const NavState& other, double tol = 1e-9) const {
    return R_.isApprox(other.R_, tol) && (p_ - other.p_).cwiseAbs().maxCoeff() <= tol &&
           (v_ - other.v_).cwiseAbs().maxCoeff() <= tol;
  }

 private:
  Rot3 R_;
  Eigen::Vector3d p_;
  Eigen::Vector3d v_;
};

}  // namespace canopy
