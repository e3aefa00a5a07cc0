#include "core/graph/factor.h"

namespace canopy {

Status NonlinearFactor::linearizeHessian(const Values& values, HessianFactor* out) const {
  JacobianFactor jacobian;
  CANOPY_RETURN_IF_ERROR(linearize(values, &jacobian));
  *out = HessianFactor(jacobian);
  return Status::ok();
}

}  // namespace canopy
