#include "core/manifold/rot3.h"

#include <Eigen/SVD>
#include <cmath>

namespace canopy {
namespace {

// Below this angle the closed forms lose digits to cancellation; the series are exact to
// double precision there (the next neglected term is O(θ⁴) ≈ 1e-20).
constexpr double kSmallAngle = 1e-5;

}  // namespace

Eigen::Matrix3d Rot3::hat(const Eigen::Vector3d& w) {
  Eigen::Matrix3d W;
  W << 0.0, -w.z(), w.y(),  //
      w.z(), 0.0, -w.x(),   //
      -w.y(), w.x(), 0.0;
  return W;
}

Eigen::Vector3d Rot3::vee(const Eigen::Matrix3d& W) { return {W(2, 1), W(0, 2), W(1, 0)}; }

Rot3 Rot3::fromApproximateMatrix(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return Rot3(svd.matrixU() * D * svd.matrixV().transpose());
}

Rot3 Rot3::fromYawPitchRoll(double yaw, double pitch, double roll) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  return Rot3(R);
}

// Rodrigues: Exp(ω) = I + sinθ/θ · W + (1 - cosθ)/θ² · W², θ = |ω|, W = hat(ω).
Rot3 Rot3::exp(const Tangent& omega) {
  const double theta2 = omega.squaredNorm();
  const Eigen::Matrix3d W = hat(omega);
  double a, b;
  if (theta2 < kSmallAngle * kSmallAngle) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
  } else {
    const double theta = std::sqrt(theta2);
    const double h = std::sin(0.5 * theta);
    a = std::sin(theta) / theta;
    b = 2.0 * h * h / theta2;  // (1 - cosθ)/θ² without the cancellation
  }
  return Rot3(Eigen::Matrix3d::Identity() + a * W + b * W * W);
}

// Through the unit quaternion q = (w, v) = (cos θ/2, sin θ/2 · axis), taking w ≥ 0 so that
// θ ∈ [0, π]: θ = 2·atan2(|v|, w), which stays accurate near 0 and near π.
Rot3::Tangent Rot3::log() const {
  Eigen::Quaterniond q(R_);
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double s = v.norm();
  if (s < kSmallAngle) {
    // 2·atan(s/w)/s ≈ (2/w)(1 - s²/(3w²)).
    const double w = q.w();
    return (2.0 / w) * (1.0 - s * s / (3.0 * w * w)) * v;
  }
  return (2.0 * std::atan2(s, q.w()) / s) * v;
}

Eigen::Vector3d Rot3::rotate(const Eigen::Vector3d& p, Eigen::Matrix3d* d_Rp_d_R,
                             Eigen::Matrix3d* d_Rp_d_p) const {
  // R Exp(δ) p ≈ R p + R (δ × p) = R p - R hat(p) δ.
  if (d_Rp_d_R != nullptr) *d_Rp_d_R = -R_ * hat(p);
  if (d_Rp_d_p != nullptr) *d_Rp_d_p = R_;
  return R_ * p;
}

Eigen::Vector3d Rot3::unrotate(const Eigen::Vector3d& p, Eigen::Matrix3d* d_Rtp_d_R,
                               Eigen::Matrix3d* d_Rtp_d_p) const {
  // (R Exp(δ))ᵀ p ≈ Rᵀp - δ × Rᵀp = Rᵀp + hat(Rᵀp) δ.
  const Eigen::Vector3d q = R_.transpose() * p;
  if (d_Rtp_d_R != nullptr) *d_Rtp_d_R = hat(q);
  if (d_Rtp_d_p != nullptr) *d_Rtp_d_p = R_.transpose();
  return q;
}

// Jr(ω) = I - (1 - cosθ)/θ² · W + (θ - sinθ)/θ³ · W².
Eigen::Matrix3d Rot3::rightJacobian(const Tangent& omega) {
  const double theta2 = omega.squaredNorm();
  const Eigen::Matrix3d W = hat(omega);
  double a, b;
  if (theta2 < kSmallAngle * kSmallAngle) {
    a = 0.5 - theta2 / 24.0;
    b = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    const double theta = std::sqrt(theta2);
    const double h = std::sin(0.5 * theta);
    a = 2.0 * h * h / theta2;
    b = (theta - std::sin(theta)) / (theta2 * theta);
  }
  return Eigen::Matrix3d::Identity() - a * W + b * W * W;
}

// Jr⁻¹(ω) = I + W/2 + (1/θ² - cot(θ/2)/(2θ)) · W². Written with cot(θ/2) instead of
// (1 + cosθ)/sinθ so that it has no 0/0 at θ = π.
Eigen::Matrix3d Rot3::rightJacobianInverse(const Tangent& omega) {
  const double theta2 = omega.squaredNorm();
  const Eigen::Matrix3d W = hat(omega);
  double c;
  if (theta2 < kSmallAngle * kSmallAngle) {
    c = 1.0 / 12.0 + theta2 / 720.0;
  } else {
    const double theta = std::sqrt(theta2);
    c = 1.0 / theta2 - 0.5 / (theta * std::tan(0.5 * theta));
  }
  return Eigen::Matrix3d::Identity() + 0.5 * W + c * W * W;
}

}  // namespace canopy
