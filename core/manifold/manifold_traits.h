// ManifoldTraits<T>: the one place that says how each value type is a manifold, so generic
// code (Values, PriorFactor, the numerical-derivative test helper) treats them alike.
//   kDim                    tangent dimension
//   boxplus(x, δ)           x ⊞ δ (right retraction, see rot3.h)
//   boxminus(y, x)          y ⊟ x, with x ⊞ (y ⊟ x) = y
//   boxminusJacobian(y, x)  d((y ⊞ δ) ⊟ x)/dδ at δ = 0
//   name                    for error messages
#pragma once

#include <Eigen/Core>

#include "core/manifold/imu_bias.h"
#include "core/manifold/nav_state.h"
#include "core/manifold/pose3.h"
#include "core/manifold/rot3.h"

namespace canopy {

template <class T>
struct ManifoldTraits;

template <>
struct ManifoldTraits<Rot3> {
  static constexpr int kDim = 3;
  using Tangent = Rot3::Tangent;
  static constexpr const char* name = "Rot3";
  static Rot3 boxplus(const Rot3& x, const Tangent& d) { return x.boxplus(d); }
  static Tangent boxminus(const Rot3& y, const Rot3& x) { return y.boxminus(x); }
  static Eigen::Matrix3d boxminusJacobian(const Rot3& y, const Rot3& x) {
    return Rot3::rightJacobianInverse(y.boxminus(x));
  }
};

template <>
struct ManifoldTraits<Pose3> {
  static constexpr int kDim = 6;
  using Tangent = Pose3::Tangent;
  static constexpr const char* name = "Pose3";
  static Pose3 boxplus(const Pose3& x, const Tangent& d) { return x.boxplus(d); }
  static Tangent boxminus(const Pose3& y, const Pose3& x) { return y.boxminus(x); }
  static Pose3::Jacobian boxminusJacobian(const Pose3& y, const Pose3& x) {
    return Pose3::rightJacobianInverse(y.boxminus(x));
  }
};

template <>
struct ManifoldTraits<NavState> {
  static constexpr int kDim = 9;
  using Tangent = NavState::Tangent;
  static constexpr const char* name = "NavState";
  static NavState boxplus(const NavState& x, const Tangent& d) { return x.boxplus(d); }
  static Tangent boxminus(const NavState& y, const NavState& x) { return y.boxminus(x); }
  static Eigen::Matrix<double, 9, 9> boxminusJacobian(const NavState& y, const NavState& x) {
    // δp and δv enter as R_y·δ, seen from x: R_xᵀR_y = Exp(δθ_yx).
    const Eigen::Matrix3d R_x_y = x.attitude().matrix().transpose() * y.attitude().matrix();
    Eigen::Matrix<double, 9, 9> J = Eigen::Matrix<double, 9, 9>::Zero();
    J.topLeftCorner<3, 3>() = Rot3::rightJacobianInverse(y.attitude().boxminus(x.attitude()));
    J.block<3, 3>(3, 3) = R_x_y;
    J.block<3, 3>(6, 6) = R_x_y;
    return J;
  }
};

template <>
struct ManifoldTraits<ImuBias> {
  static constexpr int kDim = 6;
  using Tangent = ImuBias::Tangent;
  static constexpr const char* name = "ImuBias";
  static ImuBias boxplus(const ImuBias& x, const Tangent& d) { return x.boxplus(d); }
  static Tangent boxminus(const ImuBias& y, const ImuBias& x) { return y.boxminus(x); }
  static Eigen::Matrix<double, 6, 6> boxminusJacobian(const ImuBias&, const ImuBias&) {
    return Eigen::Matrix<double, 6, 6>::Identity();
  }
};

template <>
struct ManifoldTraits<Eigen::Vector3d> {
  static constexpr int kDim = 3;
  using Tangent = Eigen::Vector3d;
  static constexpr const char* name = "Vector3";
  static Eigen::Vector3d boxplus(const Eigen::Vector3d& x, const Tangent& d) { return x + d; }
  static Tangent boxminus(const Eigen::Vector3d& y, const Eigen::Vector3d& x) { return y - x; }
  static Eigen::Matrix3d boxminusJacobian(const Eigen::Vector3d&, const Eigen::Vector3d&) {
    return Eigen::Matrix3d::Identity();
  }
};

// A vector of any size: its dimension is a run-time property (kDim = Eigen::Dynamic).
template <>
struct ManifoldTraits<Eigen::VectorXd> {
  static constexpr int kDim = Eigen::Dynamic;
  using Tangent = Eigen::VectorXd;
  static constexpr const char* name = "Vector";
  static Eigen::VectorXd boxplus(const Eigen::VectorXd& x, const Tangent& d) { return x + d; }
  static Tangent boxminus(const Eigen::VectorXd& y, const Eigen::VectorXd& x) { return y - x; }
  static Eigen::MatrixXd boxminusJacobian(const Eigen::VectorXd& y, const Eigen::VectorXd&) {
    return Eigen::MatrixXd::Identity(y.size(), y.size());
  }
};

}  // namespace canopy
