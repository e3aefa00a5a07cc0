#include "core/graph/linearized_factor.h"

#include <cmath>
#include <string>

namespace canopy {
namespace {

template <class F>
Status checkPoint(const F& factor, const Values& x0, Values* kept) {
  kept->reserve(factor.numKeys());  // one bucket array, not a rehash per few keys
  for (int i = 0; i < factor.numKeys(); ++i) {
    const Key k = factor.key(i);
    const Value* v = x0.findValue(k);
    if (v == nullptr) {
      return Status(StatusCode::kInvalidArgument,
                    "LinearizedFactor: no linearization point for key " + k.toString());
    }
    if (tangentDim(*v) != factor.dim(i)) {
      return Status(StatusCode::kInvalidArgument,
                    "LinearizedFactor: key " + k.toString() + " has tangent dimension " +
                        std::to_string(tangentDim(*v)) + " at the linearization point, the " +
                        "factor gives it " + std::to_string(factor.dim(i)));
    }
    kept->insertOrAssign(k, *v);
  }
  return Status::ok();
}

// The tangent dimension of each key of a Jacobian or Hessian factor.
template <class F>
std::vector<int> dimsOf(const F& f) {
  std::vector<int> d(f.numKeys());
  for (int i = 0; i < f.numKeys(); ++i) d[i] = f.dim(i);
  return d;
}

}  // namespace

LinearizedFactor::LinearizedFactor(std::vector<Key> keys, int residual_dim,
                                   std::variant<JacobianFactor, HessianFactor> linear, Values x0)
    : NonlinearFactor(std::move(keys), NoiseModel::unit(std::max(residual_dim, 1))),
      linear_(std::move(linear)),
      x0_(std::move(x0)) {}

Expected<std::unique_ptr<LinearizedFactor>> LinearizedFactor::fromJacobian(
    JacobianFactor factor, const Values& linearization_point) {
  Values x0;
  CANOPY_RETURN_IF_ERROR(checkPoint(factor, linearization_point, &x0));
  if (!factor.matrix().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "LinearizedFactor: the Jacobian factor is not finite");
  }
  std::vector<Key> keys = factor.keys();
  const int rows = factor.rows();
  return std::unique_ptr<LinearizedFactor>(
      new LinearizedFactor(std::move(keys), rows, std::move(factor), std::move(x0)));
}

Expected<std::unique_ptr<LinearizedFactor>> LinearizedFactor::fromHessian(
    HessianFactor factor, const Values& linearization_point) {
  Values x0;
  CANOPY_RETURN_IF_ERROR(checkPoint(factor, linearization_point, &x0));
  if (!factor.augmentedInformation().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "LinearizedFactor: the Hessian factor is not finite");
  }
  std::vector<Key> keys = factor.keys();
  const int dim = factor.cols();
  return std::unique_ptr<LinearizedFactor>(
      new LinearizedFactor(std::move(keys), dim, std::move(factor), std::move(x0)));
}

NonlinearFactor::LinearForm LinearizedFactor::linearForm() const {
  return isHessian() ? LinearForm::kHessian : LinearForm::kJacobian;
}

Status LinearizedFactor::stackedDelta(const Values& values, Eigen::VectorXd* delta) const {
  const int n = isHessian() ? std::get<HessianFactor>(linear_).cols()
                            : std::get<JacobianFactor>(linear_).cols();
  delta->resize(n);
  int offset = 0;
  for (Key k : keys()) {
    const Value* x = values.findValue(k);
    if (x == nullptr) {
      return Status(StatusCode::kNotFound,
                    "LinearizedFactor: key " + k.toString() + " has no value");
    }
    const Value& x0 = *x0_.findValue(k);
    const int d = tangentDim(x0);
    if (!boxminus(*x, x0, delta->data() + offset)) {
      return Status(StatusCode::kWrongType, "LinearizedFactor: key " + k.toString() + " holds a " +
                                                typeName(*x) + ", linearized as a " + typeName(x0));
    }
    offset += d;
  }
  return Status::ok();
}

Status LinearizedFactor::error(const Values& values, double* error) const {
  Eigen::VectorXd delta;
  CANOPY_RETURN_IF_ERROR(stackedDelta(values, &delta));
  if (const auto* jf = std::get_if<JacobianFactor>(&linear_)) {
    const int n = jf->cols();
    *error = 0.5 * (jf->matrix().leftCols(n) * delta - jf->b()).squaredNorm();
  } else {
    const HessianFactor& hf = std::get<HessianFactor>(linear_);
    const Eigen::Map<const Eigen::MatrixXd> info = hf.augmentedInformation();
    const int n = hf.cols();
    // Clamped at 0: a rank-deficient marginal's f can sit a rounding error below the
    // minimum of its quadratic.
    *error = std::max(0.0, 0.5 * (delta.dot(info.topLeftCorner(n, n) * delta) -
                                  2.0 * delta.dot(info.col(n).head(n)) + hf.f()));
  }
  if (!std::isfinite(*error)) {
    return Status(StatusCode::kNonFinite, "LinearizedFactor: error is not finite");
  }
  return Status::ok();
}

Status LinearizedFactor::linearize(const Values& values, JacobianFactor* out) const {
  Eigen::VectorXd delta;
  CANOPY_RETURN_IF_ERROR(stackedDelta(values, &delta));
  if (const auto* jf = std::get_if<JacobianFactor>(&linear_)) {
    // A(δ + ε) - b = A·ε - (b - A·δ).
    const int n = jf->cols();
    out->reset(jf->keys(), dimsOf(*jf), jf->rows());
    out->matrix() = jf->matrix();
    out->b() -= jf->matrix().leftCols(n) * delta;
    return Status::ok();
  }
  // Information form: the shifted quadratic, then as rows.
  HessianFactor shifted;
  CANOPY_RETURN_IF_ERROR(linearizeHessian(values, &shifted));
  shifted.toJacobian(out);
  return Status::ok();
}

Status LinearizedFactor::linearizeHessian(const Values& values, HessianFactor* out) const {
  if (!isHessian()) return NonlinearFactor::linearizeHessian(values, out);
  Eigen::VectorXd delta;
  CANOPY_RETURN_IF_ERROR(stackedDelta(values, &delta));
  const HessianFactor& hf = std::get<HessianFactor>(linear_);
  const int n = hf.cols();
  const Eigen::Map<const Eigen::MatrixXd> info = hf.augmentedInformation();
  out->reset(hf.keys(), dimsOf(hf));
  Eigen::Map<Eigen::MatrixXd> o = out->augmentedInformation();
  o = info;
  // E(δ + ε) = ½(εᵀGε - 2(g - Gδ)ᵀε + f - 2gᵀδ + δᵀGδ).
  const Eigen::VectorXd Gd = info.topLeftCorner(n, n) * delta;
  const Eigen::VectorXd g = info.col(n).head(n) - Gd;
  o.col(n).head(n) = g;
  o.row(n).head(n) = g.transpose();
  o(n, n) = info(n, n) - 2.0 * info.col(n).head(n).dot(delta) + delta.dot(Gd);
  return Status::ok();
}

}  // namespace canopy
