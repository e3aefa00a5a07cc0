#include "core/manifold/pose3.h"

#include <cmath>

namespace canopy {
namespace {

// Below this angle the closed forms of Q's coefficients lose up to eps/θ⁴ to cancellation;
// the series below are exact to double precision there (first neglected term O(θ⁸)).
constexpr double kSmallAngle = 1e-2;

}  // namespace

Pose3 Pose3::fromMatrix(const Eigen::Matrix4d& T) {
  return Pose3(Rot3(Eigen::Matrix3d(T.topLeftCorner<3, 3>())), T.topRightCorner<3, 1>());
}

Eigen::Matrix4d Pose3::matrix() const {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R_.matrix();
  T.topRightCorner<3, 1>() = t_;
  return T;
}

Pose3 Pose3::inverse() const {
  const Rot3 Rt = R_.inverse();
  return Pose3(Rt, -(Rt * t_));
}

Pose3 Pose3::exp(const Tangent& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  return Pose3(Rot3::exp(omega), Rot3::leftJacobian(omega) * xi.tail<3>());
}

Pose3::Tangent Pose3::log() const {
  Tangent xi;
  xi.head<3>() = R_.log();
  xi.tail<3>() = Rot3::leftJacobianInverse(xi.head<3>()) * t_;
  return xi;
}

Eigen::Vector3d Pose3::transformFrom(const Eigen::Vector3d& p,
                                     Eigen::Matrix<double, 3, 6>* d_Tp_d_T,
                                     Eigen::Matrix3d* d_Tp_d_p) const {
  // T Exp(ξ) p ≈ R (p + ω × p + ρ) + t.
  if (d_Tp_d_T != nullptr) {
    d_Tp_d_T->leftCols<3>() = -R_.matrix() * Rot3::hat(p);
    d_Tp_d_T->rightCols<3>() = R_.matrix();
  }
  if (d_Tp_d_p != nullptr) *d_Tp_d_p = R_.matrix();
  return R_ * p + t_;
}

Pose3 Pose3::between(const Pose3& a, const Pose3& b, Jacobian* d_ab_d_a, Jacobian* d_ab_d_b) {
  const Pose3 ab = a.inverse() * b;
  // (a Exp(δ))⁻¹ b = Exp(-δ) ab = ab · Exp(-Ad_{ab⁻¹} δ);  a⁻¹ (b Exp(δ)) = ab · Exp(δ).
  if (d_ab_d_a != nullptr) *d_ab_d_a = -ab.inverse().adjoint();
  if (d_ab_d_b != nullptr) d_ab_d_b->setIdentity();
  return ab;
}

Pose3::Jacobian Pose3::adjoint() const {
  Jacobian Ad;
  const Eigen::Matrix3d& R = R_.matrix();
  Ad.topLeftCorner<3, 3>() = R;
  Ad.topRightCorner<3, 3>().setZero();
  Ad.bottomLeftCorner<3, 3>() = Rot3::hat(t_) * R;
  Ad.bottomRightCorner<3, 3>() = R;
  return Ad;
}

// Barfoot eq. (7.86), with φ = ω:
// Q = ½ρ^ + a(φ^ρ^ + ρ^φ^ + φ^ρ^φ^) + b(φ^φ^ρ^ + ρ^φ^φ^ - 3φ^ρ^φ^) + c(φ^ρ^φ^φ^ + φ^φ^ρ^φ^),
// a = (θ - sinθ)/θ³, b = (θ² + 2cosθ - 2)/(2θ⁴), c = (2θ - 3sinθ + θcosθ)/(2θ⁵).
Eigen::Matrix3d Pose3::leftJacobianQ(const Eigen::Vector3d& omega, const Eigen::Vector3d& rho) {
  const Eigen::Matrix3d P = Rot3::hat(omega);
  const Eigen::Matrix3d Rh = Rot3::hat(rho);
  const double theta2 = omega.squaredNorm();
  double a, b, c;
  if (theta2 < kSmallAngle * kSmallAngle) {
    const double theta4 = theta2 * theta2;
    a = 1.0 / 6.0 - theta2 / 120.0 + theta4 / 5040.0 - theta4 * theta2 / 362880.0;
    b = 1.0 / 24.0 - theta2 / 720.0 + theta4 / 40320.0 - theta4 * theta2 / 3628800.0;
    c = 1.0 / 120.0 - theta2 / 2520.0 + theta4 / 120960.0 - theta4 * theta2 / 9979200.0;
  } else {
    const double theta = std::sqrt(theta2);
    const double s = std::sin(theta), co = std::cos(theta);
    a = (theta - s) / (theta2 * theta);
    // θ² + 2cosθ - 2 = θ² - 4sin²(θ/2), which avoids subtracting from 2cosθ ≈ 2.
    const double h = std::sin(0.5 * theta);
    b = (theta2 - 4.0 * h * h) / (2.0 * theta2 * theta2);
    c = (2.0 * theta - 3.0 * s + theta * co) / (2.0 * theta2 * theta2 * theta);
  }
  const Eigen::Matrix3d PR = P * Rh;
  const Eigen::Matrix3d RP = Rh * P;
  const Eigen::Matrix3d PRP = PR * P;
  return 0.5 * Rh + a * (PR + RP + PRP) + b * (P * PR + RP * P - 3.0 * PRP) +
         c * (PRP * P + P * PRP);
}

Pose3::Jacobian Pose3::leftJacobian(const Tangent& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  const Eigen::Matrix3d J = Rot3::leftJacobian(omega);
  Jacobian Jl;
  Jl.topLeftCorner<3, 3>() = J;
  Jl.topRightCorner<3, 3>().setZero();
  Jl.bottomLeftCorner<3, 3>() = leftJacobianQ(omega, xi.tail<3>());
  Jl.bottomRightCorner<3, 3>() = J;
  return Jl;
}

Pose3::Jacobian Pose3::leftJacobianInverse(const Tangent& xi) {
  const Eigen::Vector3d omega = xi.head<3>();
  const Eigen::Matrix3d Ji = Rot3::leftJacobianInverse(omega);
  Jacobian Jli;
  Jli.topLeftCorner<3, 3>() = Ji;
  Jli.topRightCorner<3, 3>().setZero();
  Jli.bottomLeftCorner<3, 3>() = -Ji * leftJacobianQ(omega, xi.tail<3>()) * Ji;
  Jli.bottomRightCorner<3, 3>() = Ji;
  return Jli;
}

}  // namespace canopy
