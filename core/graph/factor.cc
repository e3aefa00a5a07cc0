#include "core/graph/factor.h"

#include <algorithm>
#include <string>

namespace canopy {

Status NonlinearFactor::linearizeHessian(const Values& values, HessianFactor* out) const {
  JacobianFactor jacobian;
  CANOPY_RETURN_IF_ERROR(linearize(values, &jacobian));
  *out = HessianFactor(jacobian);
  return Status::ok();
}

Status NonlinearFactor::linearizeSchur(const Values& /*values*/, SchurFactor* /*out*/) const {
  return Status(StatusCode::kFailedPrecondition,
                "this factor has no Schur form (hasSchurForm() is false)");
}

bool NonlinearFactor::hasFirstEstimate(const Values& first_estimates) const {
  return std::any_of(keys_.begin(), keys_.end(),
                     [&](Key k) { return first_estimates.exists(k); });
}

Status NonlinearFactor::linearizeFej(const Values& values, const Values& first_estimates,
                                     JacobianFactor* out) const {
  if (!hasFirstEstimate(first_estimates)) return linearize(values, out);
  // x̄ over the factor's keys; J from the linearization there, b = -r from the one at x.
  Values x_bar;
  x_bar.reserve(keys_.size());
  for (Key k : keys_) {
    const Value* v = first_estimates.findValue(k);
    if (v == nullptr) v = values.findValue(k);
    if (v == nullptr) {
      return Status(StatusCode::kNotFound, "factor key " + k.toString() + " has no value");
    }
    x_bar.insertOrAssign(k, *v);
  }
  JacobianFactor at_x;
  CANOPY_RETURN_IF_ERROR(linearize(values, &at_x));
  CANOPY_RETURN_IF_ERROR(linearize(x_bar, out));
  if (at_x.rows() != out->rows() || at_x.cols() != out->cols()) {
    std::string keys;
    for (Key k : keys_) keys += " " + k.toString();
    return Status(StatusCode::kFailedPrecondition,
                  "factor on" + keys +
                      ": its linearizations at the first estimates and at the current values "
                      "have different shapes");
  }
  out->b() = at_x.b();
  return Status::ok();
}

Status NonlinearFactor::linearizeHessianFej(const Values& values, const Values& first_estimates,
                                            HessianFactor* out) const {
  if (!hasFirstEstimate(first_estimates)) return linearizeHessian(values, out);
  JacobianFactor jacobian;
  CANOPY_RETURN_IF_ERROR(linearizeFej(values, first_estimates, &jacobian));
  *out = HessianFactor(jacobian);
  return Status::ok();
}

Status NonlinearFactor::linearizeSchurFej(const Values& values, const Values& first_estimates,
                                          SchurFactor* out) const {
  if (!hasFirstEstimate(first_estimates)) return linearizeSchur(values, out);
  return Status(StatusCode::kFailedPrecondition,
                "this factor has no Schur form (hasSchurForm() is false)");
}

}  // namespace canopy
