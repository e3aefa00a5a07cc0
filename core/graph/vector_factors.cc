#include "core/graph/vector_factors.h"

#include <string>

namespace canopy {
namespace {

// The vector at `key`, checked for the expected size.
Status lookupVector(const Values& values, Key key, Eigen::Index size, const Eigen::VectorXd** out) {
  *out = values.find<Eigen::VectorXd>(key);
  if (*out == nullptr) return values.check<Eigen::VectorXd>(key);
  if ((*out)->size() != size) {
    return Status(StatusCode::kInvalidArgument, "key " + key.toString() +
                                                    " holds a vector of size " +
                                                    std::to_string((*out)->size()) +
                                                    ", the factor expects " + std::to_string(size));
  }
  return Status::ok();
}

Status finishLinearization(const NoiseModel& noise, const std::vector<Key>& keys,
                           JacobianFactor* out) {
  if (!out->matrix().allFinite()) {
    return Status(StatusCode::kNonFinite,
                  "vector factor on " + keys.front().toString() + ": residual is not finite");
  }
  noise.whitenInPlace(Eigen::Ref<Eigen::MatrixXd>(out->matrix()));
  if (noise.isRobust()) out->matrix() *= noise.robustScale(out->b().squaredNorm());
  return Status::ok();
}

}  // namespace

VectorPriorFactor::VectorPriorFactor(Key key, const Eigen::VectorXd& prior, NoiseModel noise)
    : NonlinearFactor({key}, std::move(noise)), prior_(prior) {
  if (noiseModel().dim() != prior_.size()) {
    refuse(Status(StatusCode::kInvalidArgument,
                  "VectorPriorFactor on " + key.toString() + ": noise of dimension " +
                      std::to_string(noiseModel().dim()) + " for a prior of size " +
                      std::to_string(prior_.size())));
  }
}

Status VectorPriorFactor::residual(const Values& values, Eigen::VectorXd* r) const {
  CANOPY_RETURN_IF_ERROR(construction());
  const Eigen::VectorXd* x = nullptr;
  CANOPY_RETURN_IF_ERROR(lookupVector(values, keys()[0], prior_.size(), &x));
  *r = *x - prior_;
  return Status::ok();
}

Status VectorPriorFactor::error(const Values& values, double* error) const {
  Eigen::VectorXd r;
  CANOPY_RETURN_IF_ERROR(residual(values, &r));
  if (!r.allFinite()) {
    return Status(StatusCode::kNonFinite,
                  "prior on " + keys()[0].toString() + ": residual is not finite");
  }
  *error = noiseModel().error(r);
  return Status::ok();
}

Status VectorPriorFactor::linearize(const Values& values, JacobianFactor* out) const {
  Eigen::VectorXd r;
  CANOPY_RETURN_IF_ERROR(residual(values, &r));
  const int n = static_cast<int>(prior_.size());
  out->reset(keys(), {n}, n);
  out->A(0).setIdentity();
  out->b() = -r;
  return finishLinearization(noiseModel(), keys(), out);
}

VectorBetweenFactor::VectorBetweenFactor(Key a, Key b, const Eigen::VectorXd& measured,
                                         NoiseModel noise)
    : NonlinearFactor({a, b}, std::move(noise)), measured_(measured) {
  if (noiseModel().dim() != measured_.size()) {
    refuse(Status(StatusCode::kInvalidArgument,
                  "VectorBetweenFactor on " + a.toString() + ", " + b.toString() +
                      ": noise of dimension " + std::to_string(noiseModel().dim()) +
                      " for a measurement of size " + std::to_string(measured_.size())));
  }
}

Status VectorBetweenFactor::residual(const Values& values, Eigen::VectorXd* r) const {
  CANOPY_RETURN_IF_ERROR(construction());
  const Eigen::VectorXd* a = nullptr;
  const Eigen::VectorXd* b = nullptr;
  CANOPY_RETURN_IF_ERROR(lookupVector(values, keys()[0], measured_.size(), &a));
  CANOPY_RETURN_IF_ERROR(lookupVector(values, keys()[1], measured_.size(), &b));
  *r = (*b - *a) - measured_;
  return Status::ok();
}

Status VectorBetweenFactor::error(const Values& values, double* error) const {
  Eigen::VectorXd r;
  CANOPY_RETURN_IF_ERROR(residual(values, &r));
  if (!r.allFinite()) {
    return Status(StatusCode::kNonFinite, "between " + keys()[0].toString() + " and " +
                                              keys()[1].toString() + ": residual is not finite");
  }
  *error = noiseModel().error(r);
  return Status::ok();
}

Status VectorBetweenFactor::linearize(const Values& values, JacobianFactor* out) const {
  Eigen::VectorXd r;
  CANOPY_RETURN_IF_ERROR(residual(values, &r));
  const int n = static_cast<int>(measured_.size());
  out->reset(keys(), {n, n}, n);
  out->A(0) = -Eigen::MatrixXd::Identity(n, n);
  out->A(1).setIdentity();
  out->b() = -r;
  return finishLinearization(noiseModel(), keys(), out);
}

}  // namespace canopy
