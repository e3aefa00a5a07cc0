#include "core/graph/linearized_factor.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>

namespace canopy {
namespace {

// kInvalidArgument (naming the key) unless `x0` holds a value of the factor's tangent
// dimension for each of its keys.
template <class F>
Status checkPoint(const F& factor, const Values& x0) {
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
  }
  return Status::ok();
}

// checkPoint, then whether the linear factor is finite.
Status checkLinear(const JacobianFactor& factor, const Values& x0) {
  CANOPY_RETURN_IF_ERROR(checkPoint(factor, x0));
  if (!factor.matrix().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "LinearizedFactor: the Jacobian factor is not finite");
  }
  return Status::ok();
}
Status checkLinear(const HessianFactor& factor, const Values& x0) {
  CANOPY_RETURN_IF_ERROR(checkPoint(factor, x0));
  if (!factor.augmentedInformation().allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "LinearizedFactor: the Hessian factor is not finite");
  }
  return Status::ok();
}

// The factor's keys' values from `x0` (checked) into *kept.
template <class F>
void keepPoint(const F& factor, const Values& x0, Values* kept) {
  for (int i = 0; i < factor.numKeys(); ++i) {
    kept->insertOrAssign(factor.key(i), *x0.findValue(factor.key(i)));
  }
}

// The tangent dimension of each key of a Jacobian or Hessian factor, into *d.
template <class F>
void dimsOf(const F& f, std::vector<int>* d) {
  d->resize(f.numKeys());
  for (int i = 0; i < f.numKeys(); ++i) (*d)[i] = f.dim(i);
}

// The residual dimension of the unit noise model a linearized factor carries.
int unitNoiseDim(const JacobianFactor& f) { return std::max(f.rows(), 1); }
int unitNoiseDim(const HessianFactor& f) { return std::max(f.cols(), 1); }

// The calling thread's scratch vectors of the linearizations (δ, G·δ, the shifted g), grown
// to the largest factor so far and used through their heads: a marginal factor relinearized
// every update allocates nothing for them.
struct Scratch {
  Eigen::VectorXd delta, Gd, g;
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

// The head of *v of size n, *v grown when shorter.
Eigen::VectorBlock<Eigen::VectorXd> grownHead(Eigen::VectorXd* v, int n) {
  if (v->size() < n) v->resize(n);
  return v->head(n);
}

}  // namespace

LinearizedFactor::LinearizedFactor(std::vector<Key> keys, int residual_dim,
                                   std::variant<JacobianFactor, HessianFactor> linear, Values x0)
    : NonlinearFactor(std::move(keys), NoiseModel::unit(std::max(residual_dim, 1))),
      linear_(std::move(linear)),
      x0_(std::move(x0)) {
  std::visit([this](const auto& f) { dimsOf(f, &dims_); }, linear_);
}

Expected<std::unique_ptr<LinearizedFactor>> LinearizedFactor::fromJacobian(
    JacobianFactor factor, const Values& linearization_point) {
  CANOPY_RETURN_IF_ERROR(checkLinear(factor, linearization_point));
  Values x0;
  x0.reserve(factor.numKeys());  // one bucket array, not a rehash per few keys
  keepPoint(factor, linearization_point, &x0);
  std::vector<Key> keys = factor.keys();
  const int rows = factor.rows();
  return std::unique_ptr<LinearizedFactor>(
      new LinearizedFactor(std::move(keys), rows, std::move(factor), std::move(x0)));
}

Expected<std::unique_ptr<LinearizedFactor>> LinearizedFactor::fromHessian(
    HessianFactor factor, const Values& linearization_point) {
  CANOPY_RETURN_IF_ERROR(checkLinear(factor, linearization_point));
  Values x0;
  x0.reserve(factor.numKeys());  // one bucket array, not a rehash per few keys
  keepPoint(factor, linearization_point, &x0);
  std::vector<Key> keys = factor.keys();
  const int dim = factor.cols();
  return std::unique_ptr<LinearizedFactor>(
      new LinearizedFactor(std::move(keys), dim, std::move(factor), std::move(x0)));
}

Status LinearizedFactor::assign(const JacobianFactor& factor, const Values& linearization_point) {
  return assignLinear(factor, linearization_point);
}

Status LinearizedFactor::assign(const HessianFactor& factor, const Values& linearization_point) {
  return assignLinear(factor, linearization_point);
}

template <class F>
Status LinearizedFactor::assignLinear(const F& factor, const Values& linearization_point) {
  CANOPY_RETURN_IF_ERROR(checkLinear(factor, linearization_point));
  // The old keys' nodes go to the new keys; the bucket array stays (a reserve() for fewer
  // keys would shrink it, i.e. reallocate).
  for (Key k : keys()) x0_.erase(k);
  keepPoint(factor, linearization_point, &x0_);
  reinitialize(NoiseModel::unit(unitNoiseDim(factor)));
  reserveKeys(factor.keys().size());
  for (Key k : factor.keys()) appendKey(k);
  dimsOf(factor, &dims_);
  F* stored = std::get_if<F>(&linear_);
  if (stored == nullptr) stored = &linear_.template emplace<F>();
  if constexpr (std::is_same_v<F, HessianFactor>) {
    stored->reset(factor.keys(), dims_);
    stored->augmentedInformation() = factor.augmentedInformation();
  } else {
    stored->reset(factor.keys(), dims_, factor.rows());
    stored->matrix() = factor.matrix();
  }
  return Status::ok();
}

NonlinearFactor::LinearForm LinearizedFactor::linearForm() const {
  return isHessian() ? LinearForm::kHessian : LinearForm::kJacobian;
}

Status LinearizedFactor::stackedDelta(const Values& values, Eigen::VectorXd* delta) const {
  const int n = isHessian() ? std::get<HessianFactor>(linear_).cols()
                            : std::get<JacobianFactor>(linear_).cols();
  if (delta->size() < n) delta->resize(n);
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
  Scratch& s = scratch();
  CANOPY_RETURN_IF_ERROR(stackedDelta(values, &s.delta));
  if (const auto* jf = std::get_if<JacobianFactor>(&linear_)) {
    const int n = jf->cols();
    const auto delta = s.delta.head(n);
    *error = 0.5 * (jf->matrix().leftCols(n) * delta - jf->b()).squaredNorm();
  } else {
    const HessianFactor& hf = std::get<HessianFactor>(linear_);
    const Eigen::Map<const Eigen::MatrixXd> info = hf.augmentedInformation();
    const int n = hf.cols();
    const auto delta = s.delta.head(n);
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
  if (const auto* jf = std::get_if<JacobianFactor>(&linear_)) {
    Scratch& s = scratch();
    CANOPY_RETURN_IF_ERROR(stackedDelta(values, &s.delta));
    // A(δ + ε) - b = A·ε - (b - A·δ).
    const int n = jf->cols();
    out->reset(jf->keys(), dims_, jf->rows());
    out->matrix() = jf->matrix();
    out->b() -= jf->matrix().leftCols(n) * s.delta.head(n);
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
  Scratch& s = scratch();
  CANOPY_RETURN_IF_ERROR(stackedDelta(values, &s.delta));
  const HessianFactor& hf = std::get<HessianFactor>(linear_);
  const int n = hf.cols();
  const auto delta = s.delta.head(n);
  const Eigen::Map<const Eigen::MatrixXd> info = hf.augmentedInformation();
  out->reset(hf.keys(), dims_);
  Eigen::Map<Eigen::MatrixXd> o = out->augmentedInformation();
  o = info;
  // E(δ + ε) = ½(εᵀGε - 2(g - Gδ)ᵀε + f - 2gᵀδ + δᵀGδ).
  auto Gd = grownHead(&s.Gd, n);
  Gd.noalias() = info.topLeftCorner(n, n) * delta;
  auto g = grownHead(&s.g, n);
  g = info.col(n).head(n) - Gd;
  o.col(n).head(n) = g;
  o.row(n).head(n) = g.transpose();
  o(n, n) = info(n, n) - 2.0 * info.col(n).head(n).dot(delta) + delta.dot(Gd);
  return Status::ok();
}

}  // namespace canopy
