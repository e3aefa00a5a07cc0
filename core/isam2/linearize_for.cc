#include "core/isam2/linearize_for.h"

namespace canopy::detail {

CachedLinearization::Form linearFormFor(const NonlinearFactor& factor,
                                        Factorization factorization) {
  using Form = CachedLinearization::Form;
  if (factorization != Factorization::kCholesky) return Form::kJacobian;
  if (factor.hasSchurForm()) return Form::kSchur;
  if (factor.linearForm() == NonlinearFactor::LinearForm::kHessian) return Form::kHessian;
  return Form::kJacobian;
}

Status linearizeFor(const NonlinearFactor& factor, const Values& theta,
                    const Values* first_estimates, Factorization factorization,
                    CachedLinearization* out) {
  using Form = CachedLinearization::Form;
  out->form = linearFormFor(factor, factorization);
  if (first_estimates != nullptr && factor.hasFirstEstimate(*first_estimates)) {
    switch (out->form) {
      case Form::kSchur:
        return factor.linearizeSchurFej(theta, *first_estimates, &out->schur);
      case Form::kHessian:
        return factor.linearizeHessianFej(theta, *first_estimates, &out->hessian);
      case Form::kJacobian:
        break;
    }
    return factor.linearizeFej(theta, *first_estimates, &out->jacobian);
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
