#include "core/isam2/linearize_for.h"

namespace canopy::detail {

Status linearizeFor(const NonlinearFactor& factor, const Values& theta, Factorization factorization,
                    CachedLinearization* out) {
  using Form = CachedLinearization::Form;
  out->form = Form::kJacobian;
  if (factorization == Factorization::kCholesky) {
    if (factor.hasSchurForm()) {
      out->form = Form::kSchur;
    } else if (factor.linearForm() == NonlinearFactor::LinearForm::kHessian) {
      out->form = Form::kHessian;
    }
  }
  switch (out->form) {
    case Form::kSchur:
      return factor.linearizeSchur(theta, &out->schur);
    case Form::kHessian:
      return factor.linearizeHessian(theta, &out->hessian);
    case Form::kJacobian:
      break;
  }
  return factor.linearize(theta, &out->jacobian);
}

}  // namespace canopy::detail
