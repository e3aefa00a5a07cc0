// LinearizedFactor: a linear Gaussian factor fixed at a linearization point x₀, used as a
// nonlinear factor. Isam2::marginalizeLeaves leaves one on the separator of every pruned
// clique (seed §C.11), and a smart factor is frozen into one before its poses leave the
// window. Its error at new values x is the first-order model about x₀ evaluated at
// δ = x ⊟ x₀ (the right-perturbation boxminus of each key's type):
//   Jacobian form:  ½‖A·δ - b‖²,          relinearized as A, b - A·δ;
//   Hessian form:   ½(δᵀGδ - 2gᵀδ + f),   relinearized as G, g - G·δ, f - 2gᵀδ + δᵀGδ.
// The Jacobian of boxminus is taken as the identity (first-estimate semantics): exact when
// the keys stay at x₀ (FixedLagSmoother's kFrozen), first order when they move (kFree, and
// kFej, where the other factors on these keys keep their Jacobians at x₀ as well).
#pragma once

#include <memory>
#include <variant>
#include <vector>

#include "core/common/expected.h"
#include "core/graph/factor.h"

namespace canopy {

class LinearizedFactor final : public NonlinearFactor {
 public:
  // `linearization_point` must hold a value for each of the factor's keys, of the tangent
  // dimension the factor gives it; anything else in it is ignored. kInvalidArgument (naming
  // the key) otherwise, or when the factor is not finite.
  static Expected<std::unique_ptr<LinearizedFactor>> fromJacobian(
      JacobianFactor factor, const Values& linearization_point);
  static Expected<std::unique_ptr<LinearizedFactor>> fromHessian(HessianFactor factor,
                                                                 const Values& linearization_point);
  // Re-fills this factor in place as fromJacobian / fromHessian would make it from a copy of
  // `factor` (the same checks and statuses), reusing its storage: the key lists, the linear
  // factor's matrix (when of the same form and no larger than the largest so far) and x₀'s
  // nodes. Isam2 re-fills the marginal factors that leave the window this way, so that a
  // steady-state marginalization allocates nothing. On failure the factor is unchanged.
  Status assign(const JacobianFactor& factor, const Values& linearization_point);
  Status assign(const HessianFactor& factor, const Values& linearization_point);

  Status error(const Values& values, double* error) const override;
  Status linearize(const Values& values, JacobianFactor* out) const override;
  LinearForm linearForm() const override;
  Status linearizeHessian(const Values& values, HessianFactor* out) const override;
  // Its Jacobian is fixed at x₀ whatever the point: the FEJ linearization (factor.h) is the
  // plain one, b - A·(x ⊟ x₀) at the current x.
  Status linearizeFej(const Values& values, const Values& /*first_estimates*/,
                      JacobianFactor* out) const override {
    return linearize(values, out);
  }
  Status linearizeHessianFej(const Values& values, const Values& /*first_estimates*/,
                             HessianFactor* out) const override {
    return linearizeHessian(values, out);
  }

  // x₀ of the factor's keys.
  const Values& linearizationPoint() const { return x0_; }
  bool isHessian() const { return std::holds_alternative<HessianFactor>(linear_); }
  // The stored linear factor (about x₀).
  const std::variant<JacobianFactor, HessianFactor>& linearFactor() const { return linear_; }

 private:
  LinearizedFactor(std::vector<Key> keys, int residual_dim,
                   std::variant<JacobianFactor, HessianFactor> linear, Values x0);
  template <class F>
  Status assignLinear(const F& factor, const Values& linearization_point);
  // δ = x ⊟ x₀ stacked over the keys, into the head of *delta (grown when too short).
  Status stackedDelta(const Values& values, Eigen::VectorXd* delta) const;

  std::variant<JacobianFactor, HessianFactor> linear_;
  std::vector<int> dims_;  // the tangent dimension of each key
  Values x0_;
};

}  // namespace canopy
