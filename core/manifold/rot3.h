// Rot3: a rotation in SO(3), stored as an orthonormal 3x3 matrix.
//
// Conventions used by every manifold type in Canopy (written once, here):
//   - Tangent vectors are perturbations on the right:  R ⊞ δ = R · Exp(δ),
//     and  b ⊟ a = Log(a⁻¹ · b), so that  a ⊞ (b ⊟ a) = b.
//   - Jacobians of f(R) with respect to R are d f(R ⊞ δ) / dδ at δ = 0.
//   - hat(ω) is the cross-product matrix: hat(ω) · x = ω × x.
// Exp, Log and the Jacobians have explicit small-angle series, and Log goes through the
// quaternion, which is well conditioned up to and including θ = π.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace canopy {

class Rot3 {
 public:
  using Tangent = Eigen::Vector3d;
  static constexpr int kDim = 3;

  Rot3() : R_(Eigen::Matrix3d::Identity()) {}
  // `R` must be a rotation matrix (orthonormal, det +1); it is not re-orthonormalized.
  explicit Rot3(const Eigen::Matrix3d& R) : R_(R) {}
  // Any non-zero quaternion; it is normalized. Hamilton convention (Eigen's).
  explicit Rot3(const Eigen::Quaterniond& q) : R_(q.normalized().toRotationMatrix()) {}

  static Rot3 identity() { return Rot3(); }
  // Rotation matrix closest to `M` in Frobenius norm (via SVD), for noisy input.
  static Rot3 fromApproximateMatrix(const Eigen::Matrix3d& M);
  // R = Rz(yaw) · Ry(pitch) · Rx(roll).
  static Rot3 fromYawPitchRoll(double yaw, double pitch, double roll);

  static Rot3 exp(const Tangent& omega);
  Tangent log() const;

  const Eigen::Matrix3d& matrix() const { return R_; }
  Eigen::Quaterniond quaternion() const { return Eigen::Quaterniond(R_); }

  Rot3 inverse() const { return Rot3(R_.transpose()); }
  Rot3 operator*(const Rot3& other) const { return Rot3(R_ * other.R_); }
  Eigen::Vector3d operator*(const Eigen::Vector3d& p) const { return R_ * p; }

  // R · p, with d/dR (right perturbation) and d/dp.
  Eigen::Vector3d rotate(const Eigen::Vector3d& p, Eigen::Matrix3d* d_Rp_d_R,
                         Eigen::Matrix3d* d_Rp_d_p) const;
  // Rᵀ · p, with d/dR and d/dp.
  Eigen::Vector3d unrotate(const Eigen::Vector3d& p, Eigen::Matrix3d* d_Rtp_d_R,
                           Eigen::Matrix3d* d_Rtp_d_p) const;

  Rot3 boxplus(const Tangent& delta) const { return *this * exp(delta); }
  Tangent boxminus(const Rot3& a) const { return (a.inverse() * *this).log(); }

  // Adjoint: R · Exp(ω) · Rᵀ = Exp(Ad · ω), Ad = R.
  const Eigen::Matrix3d& adjoint() const { return R_; }

  static Eigen::Matrix3d hat(const Eigen::Vector3d& w);
  static Eigen::Vector3d vee(const Eigen::Matrix3d& W);

  // Right Jacobian Jr(ω): Exp(ω + δ) ≈ Exp(ω) · Exp(Jr(ω) δ)
  // (Forster et al., TRO 2017, eq. (8); Chirikjian 2011, eq. (10.86)).
  static Eigen::Matrix3d rightJacobian(const Tangent& omega);
  // Jr⁻¹(ω): Log(Exp(ω) · Exp(δ)) ≈ ω + Jr⁻¹(ω) δ (Forster eq. (9)).
  static Eigen::Matrix3d rightJacobianInverse(const Tangent& omega);
  // Left Jacobians: Jl(ω) = Jr(-ω), Exp(ω + δ) ≈ Exp(Jl(ω) δ) · Exp(ω).
  static Eigen::Matrix3d leftJacobian(const Tangent& omega) { return rightJacobian(-omega); }
  static Eigen::Matrix3d leftJacobianInverse(const Tangent& omega) {
    return rightJacobianInverse(-omega);
  }

  bool isApprox(const Rot3& other, double tol = 1e-9) const {
    return (R_ - other.R_).cwiseAbs().maxCoeff() <= tol;
  }

 private:
  Eigen::Matrix3d R_;
};

}  // namespace canopy
