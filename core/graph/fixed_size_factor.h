// FixedSizeFactor<Derived, kResidualDim, Vs...>: the helper behind most factors. Derived
// writes one non-virtual function with fixed-size Eigen types,
//
//   bool evaluate(const V1& x1, ..., const Vn& xn, Residual* r,
//                 Jacobian<V1>* d_r_d_x1, ..., Jacobian<Vn>* d_r_d_xn) const;
//
// returning the *unwhitened* residual and, where the pointer is non-null, its Jacobians
// with respect to each argument's right perturbation (x ⊞ δ). It returns false where the
// residual is undefined. The helper looks the values up (reporting a missing key or wrong
// type), checks for non-finite results, whitens with the noise model, applies the robust
// reweighting and fills the JacobianFactor.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "core/graph/factor.h"
#include "core/manifold/manifold_traits.h"

namespace canopy {

template <class Derived, int kResidualDim, class... Vs>
class FixedSizeFactor : public NonlinearFactor {
 public:
  static constexpr int kNumKeys = sizeof...(Vs);
  using Residual = Eigen::Matrix<double, kResidualDim, 1>;
  template <class V>
  using Jacobian = Eigen::Matrix<double, kResidualDim, ManifoldTraits<V>::kDim>;

  FixedSizeFactor(const std::array<Key, kNumKeys>& keys, NoiseModel noise)
      : NonlinearFactor(std::vector<Key>(keys.begin(), keys.end()), std::move(noise)) {
    if (noiseModel().dim() != kResidualDim) {
      refuse(Status(StatusCode::kInvalidArgument,
                    "noise model of dimension " + std::to_string(noiseModel().dim()) +
                        " for a residual of dimension " + std::to_string(kResidualDim)));
    }
  }

  Status error(const Values& values, double* error) const override {
    CANOPY_RETURN_IF_ERROR(construction());
    return errorImpl(values, error, std::index_sequence_for<Vs...>());
  }
  Status linearize(const Values& values, JacobianFactor* out) const override {
    CANOPY_RETURN_IF_ERROR(construction());
    return linearizeImpl(values, nullptr, out, std::index_sequence_for<Vs...>());
  }
  // The residual (and its robust weight) at `values`, the Jacobians from one more
  // evaluate() at the first estimates (factor.h); one evaluate() when no key has one.
  Status linearizeFej(const Values& values, const Values& first_estimates,
                      JacobianFactor* out) const override {
    CANOPY_RETURN_IF_ERROR(construction());
    return linearizeImpl(values, &first_estimates, out, std::index_sequence_for<Vs...>());
  }

 private:
  const Derived& derived() const { return static_cast<const Derived&>(*this); }

  // Fills ptrs[i] with the i-th key's value, or returns why it cannot.
  template <std::size_t... I>
  Status lookup(const Values& values, std::tuple<const Vs*...>* ptrs,
                std::index_sequence<I...>) const {
    Status status;
    // Left-to-right; stops at the first failure.
    ((status.isOk() ? (status = lookupOne<I>(values, &std::get<I>(*ptrs)), 0) : 0), ...);
    return status;
  }
  template <std::size_t I, class V>
  Status lookupOne(const Values& values, const V** out) const {
    *out = values.find<V>(keys()[I]);
    if (*out == nullptr) return values.check<V>(keys()[I]);
    return Status::ok();
  }
  // ptrs[i] replaced by the i-th key's first estimate where `first_estimates` holds one
  // (*any set then); a first estimate of another type is an error.
  template <std::size_t... I>
  Status lookupFirstEstimates(const Values& first_estimates, std::tuple<const Vs*...>* ptrs,
                              bool* any, std::index_sequence<I...>) const {
    Status status;
    ((status.isOk() ? (status = firstEstimateOne<I>(first_estimates, &std::get<I>(*ptrs), any), 0)
                    : 0),
     ...);
    return status;
  }
  template <std::size_t I, class V>
  Status firstEstimateOne(const Values& first_estimates, const V** out, bool* any) const {
    if (!first_estimates.exists(keys()[I])) return Status::ok();
    const V* v = first_estimates.find<V>(keys()[I]);
    if (v == nullptr) {
      const Status st = first_estimates.check<V>(keys()[I]);
      return Status(st.code(), "first estimate: " + st.message());
    }
    *out = v;
    *any = true;
    return Status::ok();
  }

  Status nonFinite(const char* what) const {
    std::string msg = std::string("factor on");
    for (Key k : keys()) msg += " " + k.toString();
    return Status(StatusCode::kNonFinite, msg + ": " + what + " is not finite");
  }

  template <std::size_t... I>
  Status errorImpl(const Values& values, double* error, std::index_sequence<I...> seq) const {
    std::tuple<const Vs*...> x;
    CANOPY_RETURN_IF_ERROR(lookup(values, &x, seq));
    Residual r;
    if (!derived().evaluate(*std::get<I>(x)..., &r, static_cast<Jacobian<Vs>*>(nullptr)...)) {
      *error = 0.0;
      return Status::ok();
    }
    if (!r.allFinite()) return nonFinite("residual");
    *error = noiseModel().error(r);
    return Status::ok();
  }

  // At `values`, or with the Jacobians at the first estimates when given (factor.h).
  template <std::size_t... I>
  Status linearizeImpl(const Values& values, const Values* first_estimates, JacobianFactor* out,
                       std::index_sequence<I...> seq) const {
    std::tuple<const Vs*...> x;
    CANOPY_RETURN_IF_ERROR(lookup(values, &x, seq));
    std::tuple<const Vs*...> x_bar = x;
    bool fej = false;
    if (first_estimates != nullptr) {
      CANOPY_RETURN_IF_ERROR(lookupFirstEstimates(*first_estimates, &x_bar, &fej, seq));
    }
    static const std::vector<int> kDims = {ManifoldTraits<Vs>::kDim...};
    out->reset(keys(), kDims, kResidualDim);
    Residual r;
    std::tuple<Jacobian<Vs>...> J;
    // Undefined at x (or, with first estimates, at x̄): contributes nothing (a zero factor).
    const bool defined =
        fej ? derived().evaluate(*std::get<I>(x)..., &r, static_cast<Jacobian<Vs>*>(nullptr)...) &&
                  evaluateJacobians(x_bar, &J, seq)
            : derived().evaluate(*std::get<I>(x)..., &r, &std::get<I>(J)...);
    if (!defined) {
      out->matrix().setZero();
      return Status::ok();
    }
    if (!r.allFinite()) return nonFinite("residual");
    ((out->A(static_cast<int>(I)) = std::get<I>(J)), ...);
    out->b() = -r;
    if (!out->matrix().allFinite()) return nonFinite("Jacobian");
    noiseModel().whitenInPlace(Eigen::Ref<Eigen::MatrixXd>(out->matrix()));
    if (noiseModel().isRobust()) out->matrix() *= noiseModel().robustScale(out->b().squaredNorm());
    return Status::ok();
  }
  // The Jacobians at x̄ (its residual unused).
  template <std::size_t... I>
  bool evaluateJacobians(const std::tuple<const Vs*...>& x_bar, std::tuple<Jacobian<Vs>...>* J,
                         std::index_sequence<I...>) const {
    Residual unused;
    return derived().evaluate(*std::get<I>(x_bar)..., &unused, &std::get<I>(*J)...);
  }
};

}  // namespace canopy
