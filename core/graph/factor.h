// NonlinearFactor: one term ½‖r(x)‖²_Σ (or ρ(·) when robust) of the objective, on the
// variables named by keys(). Most factors derive from FixedSizeFactor (fixed_size_factor.h)
// and write only a fixed-size evaluate(); this interface is for the rest.
//
// Linearization is around the current Values with the right retraction of each key's type
// (see core/manifold/rot3.h): r(x ⊞ δ) ≈ r(x) + J·δ, written whitened (and robustly
// reweighted) into a JacobianFactor with A = J, b = -r.
//
// Some factors are naturally quadratic rather than least-squares: a smart factor after the
// Schur complement of its landmark, a marginal or frozen factor in information form. They
// report LinearForm::kHessian, and solvers that can (Cholesky in Isam2, the batch solver)
// ask them for linearizeHessian(); linearize() must still work (QR, generic callers).
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "core/common/status.h"
#include "core/graph/key.h"
#include "core/graph/noise_model.h"
#include "core/graph/values.h"
#include "core/linear/hessian_factor.h"
#include "core/linear/jacobian_factor.h"
#include "core/linear/schur_factor.h"

namespace canopy {

class NonlinearFactor {
 public:
  NonlinearFactor(std::vector<Key> keys, NoiseModel noise)
      : keys_(std::move(keys)), noise_(std::move(noise)) {}
  virtual ~NonlinearFactor() = default;
  NonlinearFactor(const NonlinearFactor&) = delete;
  NonlinearFactor& operator=(const NonlinearFactor&) = delete;

  const std::vector<Key>& keys() const { return keys_; }
  const NoiseModel& noiseModel() const { return noise_; }
  // Ok unless the constructor was given arguments that do not fit together (a noise model
  // whose dimension is not the residual's): such a factor evaluates and linearizes to this
  // status, and solvers refuse it when it is added, naming its slot.
  const Status& construction() const { return construction_; }
  int residualDim() const { return noise_.dim(); }

  // The factor's error at `values` (≥ 0). Errors (a missing key, a wrong type, a residual
  // that is not finite) are reported as a Status; *error is then unspecified.
  virtual Status error(const Values& values, double* error) const = 0;
  // Whitened linearization at `values`, into *out (its storage is reused when the shape is
  // unchanged). Same errors as error().
  virtual Status linearize(const Values& values, JacobianFactor* out) const = 0;

  enum class LinearForm { kJacobian, kHessian };
  // Which linearization a solver should prefer for this factor.
  virtual LinearForm linearForm() const { return LinearForm::kJacobian; }
  // The same quadratic model in information form ½(δᵀGδ - 2gᵀδ + f), into *out (storage
  // reused when the shape is unchanged). The default forms it from linearize().
  virtual Status linearizeHessian(const Values& values, HessianFactor* out) const;
  // Hessian-form factors whose information is the Schur complement of an eliminated point
  // (block diagonal minus rank 3, core/linear/schur_factor.h) can give it in that factored
  // form, which Isam2's Cholesky cliques consume without forming the dense matrix. Only
  // called when hasSchurForm(); the default refuses (kFailedPrecondition).
  virtual bool hasSchurForm() const { return false; }
  virtual Status linearizeSchur(const Values& values, SchurFactor* out) const;

  // First-estimate Jacobians (FEJ: Huang, Mourikis & Roumeliotis, "A first-estimates
  // Jacobian EKF for improving SLAM consistency", ISER 2008; in a sliding-window smoother as
  // Basalt does it, Usenko et al., "Visual-inertial mapping with non-linear factor
  // recovery", RA-L 2020, on marginalization): the same three linearizations with the
  // Jacobian point apart from the residual point,
  //   r(x ⊞ δ) ≈ r(x) + J(x̄)·δ,
  // x = `values`, x̄ the mixed point that takes each key `first_estimates` holds from there
  // and every other key from `values` (so that all Jacobians on a key with a first estimate
  // are taken at that one point, whatever the current estimate). When x̄ = x (first_estimates
  // holds none of the keys, or the same values) they equal linearize(), linearizeHessian(),
  // linearizeSchur(). Linear factors are their own FEJ linearization. The default
  // linearizeFej() linearizes twice, at x̄ (for J) and at x (for r), through a Values of the
  // factor's keys (it allocates); FixedSizeFactor, LinearizedFactor and SmartStereoFactor do
  // it in place. The default linearizeHessianFej() forms the Hessian from linearizeFej(),
  // and linearizeSchurFej() refuses like linearizeSchur().
  virtual Status linearizeFej(const Values& values, const Values& first_estimates,
                              JacobianFactor* out) const;
  virtual Status linearizeHessianFej(const Values& values, const Values& first_estimates,
                                     HessianFactor* out) const;
  virtual Status linearizeSchurFej(const Values& values, const Values& first_estimates,
                                   SchurFactor* out) const;
  // Whether `first_estimates` holds one of keys() (when not, the FEJ linearization is the
  // plain one).
  bool hasFirstEstimate(const Values& first_estimates) const;

 protected:
  // For constructors: records why the arguments are unusable (see construction()).
  void refuse(Status status) { construction_ = std::move(status); }
  // For factors extended in place (SmartStereoFactor::addObservation): one more key at the
  // end, and taking it back. A solver holding the factor must be told of the new key
  // (Isam2UpdateParams::extended_factor_keys).
  void appendKey(Key key) { keys_.push_back(key); }
  void popKey() { keys_.pop_back(); }
  void reserveKeys(std::size_t n) { keys_.reserve(n); }
  // For a factor re-initialized in place (a pooled factor given new contents): no keys (their
  // storage kept), `noise`, no construction error.
  void reinitialize(NoiseModel noise) {
    keys_.clear();
    noise_ = std::move(noise);
    construction_ = Status::ok();
  }
  // The same with the noise model re-formed in place by the caller (e.g.
  // NoiseModel::assignCovariance, keeping its storage): no keys, no construction error, and
  // the model to re-form.
  NoiseModel* reinitializeInPlace() {
    keys_.clear();
    construction_ = Status::ok();
    return &noise_;
  }

 private:
  std::vector<Key> keys_;
  NoiseModel noise_;
  Status construction_;
};

}  // namespace canopy
