// PriorFactor<T>: r = x ⊟ prior, on one variable of any manifold type T with a fixed
// dimension (Pose3, Rot3, NavState, ImuBias, Vector3). For a Lie group with the right
// retraction, r = Log(prior⁻¹ · x) and d r/d δ = Jr⁻¹(r) (rot3.h, pose3.h).
#pragma once

#include "core/graph/fixed_size_factor.h"

namespace canopy {

template <class T>
class PriorFactor : public FixedSizeFactor<PriorFactor<T>, ManifoldTraits<T>::kDim, T> {
  using Base = FixedSizeFactor<PriorFactor<T>, ManifoldTraits<T>::kDim, T>;

 public:
  using typename Base::Residual;
  using Jac = typename Base::template Jacobian<T>;

  PriorFactor(Key key, const T& prior, NoiseModel noise)
      : Base({key}, std::move(noise)), prior_(prior) {}

  bool evaluate(const T& x, Residual* r, Jac* d_r_d_x) const {
    *r = ManifoldTraits<T>::boxminus(x, prior_);
    if (d_r_d_x != nullptr) *d_r_d_x = ManifoldTraits<T>::boxminusJacobian(x, prior_);
    return true;
  }

  const T& prior() const { return prior_; }

 private:
  T prior_;
};

}  // namespace canopy
