// Pose3: a rigid transform in SE(3), T = (R, t), acting as  p' = R·p + t.
// Named by the frames it maps: T_w_b maps body points into the world, p_w = T_w_b · p_b.
//
// Tangent vector ξ = (ω, ρ): rotation first, then translation (GTSAM's order), and the
// retraction is the exponential map on the right (see rot3.h for the conventions):
//   T ⊞ ξ = T · Exp(ξ),  Exp(ξ) = (Exp(ω), Jl(ω)·ρ),  b ⊟ a = Log(a⁻¹ · b).
// References: Barfoot, "State Estimation for Robotics" (2017), §7.1.5 and §7.1.6 (with the
// translation and rotation blocks swapped for the (ω, ρ) order).
#pragma once

#include <Eigen/Core>

#include "core/manifold/rot3.h"

namespace canopy {

class Pose3 {
 public:
  using Tangent = Eigen::Matrix<double, 6, 1>;
  using Jacobian = Eigen::Matrix<double, 6, 6>;
  static constexpr int kDim = 6;

  Pose3() : t_(Eigen::Vector3d::Zero()) {}
  Pose3(const Rot3& R, const Eigen::Vector3d& t) : R_(R), t_(t) {}

  static Pose3 identity() { return Pose3(); }
  // From a 4x4 homogeneous matrix whose rotation block is orthonormal.
  static Pose3 fromMatrix(const Eigen::Matrix4d& T);

  static Pose3 exp(const Tangent& xi);
  Tangent log() const;

  const Rot3& rotation() const { return R_; }
  const Eigen::Vector3d& translation() const { return t_; }
  Eigen::Matrix4d matrix() const;

  Pose3 inverse() const;
  Pose3 operator*(const Pose3& other) const { return Pose3(R_ * other.R_, R_ * other.t_ + t_); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R_ * p + t_; }

  // T · p with d/dT (right perturbation, 3x6) and d/dp.
  Eigen::Vector3d transformFrom(const Eigen::Vector3d& p, Eigen::Matrix<double, 3, 6>* d_Tp_d_T,
                                Eigen::Matrix3d* d_Tp_d_p) const;
  // T⁻¹ · p with d/dT and d/dp (inline: the innermost call of triangulation and projection).
  Eigen::Vector3d transformTo(const Eigen::Vector3d& p, Eigen::Matrix<double, 3, 6>* d_Tip_d_T,
                              Eigen::Matrix3d* d_Tip_d_p) const;

  // a⁻¹ · b with optional Jacobians with respect to a and b.
  static Pose3 between(const Pose3& a, const Pose3& b, Jacobian* d_ab_d_a = nullptr,
                       Jacobian* d_ab_d_b = nullptr);

  Pose3 boxplus(const Tangent& delta) const { return *this * exp(delta); }
  Tangent boxminus(const Pose3& a) const { return (a.inverse() * *this).log(); }

  // Ad_T with T · Exp(ξ) · T⁻¹ = Exp(Ad_T · ξ); in (ω, ρ) order Ad_T = [R 0; hat(t)R R].
  Jacobian adjoint() const;

  // Right Jacobian of SE(3): Exp(ξ + δ) ≈ Exp(ξ) · Exp(Jr(ξ) δ), and its inverse:
  // Log(Exp(ξ) · Exp(δ)) ≈ ξ + Jr⁻¹(ξ) δ. Jr(ξ) = Jl(-ξ).
  static Jacobian rightJacobian(const Tangent& xi) { return leftJacobian(-xi); }
  static Jacobian rightJacobianInverse(const Tangent& xi) { return leftJacobianInverse(-xi); }
  // Left Jacobian: Jl(ξ) = [Jl(ω) 0; Q(ω, ρ) Jl(ω)] (Barfoot eq. 7.85, 7.86).
  static Jacobian leftJacobian(const Tangent& xi);
  static Jacobian leftJacobianInverse(const Tangent& xi);

  bool isApprox(const Pose3& other, double tol = 1e-9) const {
    return R_.isApprox(other.R_, tol) && (t_ - other.t_).cwiseAbs().maxCoeff() <= tol;
  }

 private:
  // The Q(ω, ρ) block of the SE(3) left Jacobian.
  static Eigen::Matrix3d leftJacobianQ(const Eigen::Vector3d& omega, const Eigen::Vector3d& rho);

  Rot3 R_;
  Eigen::Vector3d t_;
};

inline Eigen::Vector3d Pose3::transformTo(const Eigen::Vector3d& p,
                                          Eigen::Matrix<double, 3, 6>* d_Tip_d_T,
                                          Eigen::Matrix3d* d_Tip_d_p) const {
  // (T Exp(ξ))⁻¹ p = Exp(-ξ) q with q = T⁻¹ p, ≈ q - ω × q - ρ.
  const Eigen::Vector3d q = R_.matrix().transpose() * (p - t_);
  if (d_Tip_d_T != nullptr) {
    d_Tip_d_T->leftCols<3>() = Rot3::hat(q);
    d_Tip_d_T->rightCols<3>() = -Eigen::Matrix3d::Identity();
  }
  if (d_Tip_d_p != nullptr) *d_Tip_d_p = R_.matrix().transpose();
  return q;
}

}  // namespace canopy
