// BetweenFactor<T>: a measured relative value z of two variables a, b of a group T
// (Pose3, Rot3 or Vector3):
//   r = (a⁻¹·b) ⊟ z = Log(z⁻¹·a⁻¹·b)  for Pose3 and Rot3,
//   r = (b - a) - z                    for Vector3.
// Jacobians (right perturbations): with e = a⁻¹·b, d r/d e = Jr⁻¹(r), d e/d b = I and
// d e/d a = -Ad(e⁻¹) (Barfoot 2017, §7.1.6).
#pragma once

#include <type_traits>

#include "core/graph/fixed_size_factor.h"

namespace canopy {

template <class T>
class BetweenFactor : public FixedSizeFactor<BetweenFactor<T>, ManifoldTraits<T>::kDim, T, T> {
  static_assert(std::is_same_v<T, Pose3> || std::is_same_v<T, Rot3> ||
                    std::is_same_v<T, Eigen::Vector3d>,
                "BetweenFactor is defined for Pose3, Rot3 and Vector3");
  using Base = FixedSizeFactor<BetweenFactor<T>, ManifoldTraits<T>::kDim, T, T>;

 public:
  using typename Base::Residual;
  using Jac = typename Base::template Jacobian<T>;

  BetweenFactor(Key a, Key b, const T& measured, NoiseModel noise)
      : Base({a, b}, std::move(noise)), measured_(measured) {}

  bool evaluate(const T& a, const T& b, Residual* r, Jac* d_r_d_a, Jac* d_r_d_b) const {
    if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
      *r = (b - a) - measured_;
      if (d_r_d_a != nullptr) *d_r_d_a = -Jac::Identity();
      if (d_r_d_b != nullptr) *d_r_d_b = Jac::Identity();
    } else {
      const T e = a.inverse() * b;
      *r = e.boxminus(measured_);
      if (d_r_d_a == nullptr && d_r_d_b == nullptr) return true;
      const Jac d_r_d_e = ManifoldTraits<T>::boxminusJacobian(e, measured_);
      if (d_r_d_a != nullptr) *d_r_d_a = -d_r_d_e * e.inverse().adjoint();
      if (d_r_d_b != nullptr) *d_r_d_b = d_r_d_e;
    }
    return true;
  }

  const T& measured() const { return measured_; }

 private:
  T measured_;
};

}  // namespace canopy
