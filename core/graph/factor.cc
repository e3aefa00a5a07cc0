#include "core/graph/factor.h"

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

}  // namespace canopy
