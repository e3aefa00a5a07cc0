// NoiseModel: how a factor's residual is weighted. A Gaussian model whitens the residual,
// r_w = R·r with RᵀR = Σ⁻¹ (R upper triangular, the square-root information), so that the
// factor's error is ½‖r_w‖². Isotropic and diagonal models store only σ⁻¹.
//
// A robust loss (Huber, Cauchy, Tukey, DCS) may wrap the Gaussian model. It acts on the
// Mahalanobis distance e = ‖r_w‖: the error becomes ρ(e), and at linearization the whitened
// residual and Jacobian are scaled by √w(e), w(e) = ρ'(e)/e (iteratively reweighted least
// squares, Zhang 1997 "Parameter estimation techniques", §3.3).
//
// Construction validates its input and returns Expected<NoiseModel>: a σ that is not
// positive and finite, or an information matrix that is not symmetric positive definite,
// is an error status, never UB.
#pragma once

#include <Eigen/Core>
#include <string>

#include "core/common/expected.h"

namespace canopy {

struct RobustLoss {
  enum class Kind { kNone, kHuber, kCauchy, kTukey, kDcs };
  Kind kind = Kind::kNone;
  // Threshold k on e for Huber, Cauchy and Tukey; Φ on e² for DCS (Agarwal et al.,
  // ICRA 2013, "Robust map optimization using dynamic covariance scaling").
  double k = 1.0;

  static RobustLoss none() { return {}; }
  static RobustLoss huber(double k) { return {Kind::kHuber, k}; }
  static RobustLoss cauchy(double k) { return {Kind::kCauchy, k}; }
  static RobustLoss tukey(double k) { return {Kind::kTukey, k}; }
  static RobustLoss dcs(double phi) { return {Kind::kDcs, phi}; }

  // ρ(e), with ρ(e) = ½e² + O(e⁴) near 0 for every kind.
  double loss(double e) const;
  // w(e) = ρ'(e)/e, in [0, 1].
  double weight(double e) const;
};

class NoiseModel {
 public:
  enum class Kind { kIsotropic, kDiagonal, kGaussian };

  // Unit isotropic noise of dimension `dim` (the factor's residual is already whitened).
  // dim > 0: a precondition of the caller (a check failure otherwise); isotropic() and
  // diagonal() validate their input and return a status.
  static NoiseModel unit(int dim);
  static Expected<NoiseModel> isotropic(int dim, double sigma);
  static Expected<NoiseModel> diagonal(const Eigen::VectorXd& sigmas);
  // From an information matrix Σ⁻¹ (symmetric positive definite).
  static Expected<NoiseModel> fromInformation(const Eigen::MatrixXd& information);
  static Expected<NoiseModel> fromCovariance(const Eigen::MatrixXd& covariance);
  // Makes this model fromCovariance(covariance) in place (the same arithmetic, so the same
  // bits), reusing its storage: a pooled factor whose noise is re-formed every keyframe (the
  // IMU factor's 15x15 preintegrated covariance) allocates nothing once warm. The statuses
  // of fromCovariance; on failure the model is unchanged.
  Status assignCovariance(const Eigen::Ref<const Eigen::MatrixXd>& covariance);
  // From an upper-triangular square-root information R (RᵀR = Σ⁻¹) with a positive diagonal.
  static Expected<NoiseModel> fromSqrtInformation(const Eigen::MatrixXd& R);

  // The same Gaussian model with a robust loss; kInvalidArgument when k is not positive.
  Expected<NoiseModel> withRobustLoss(const RobustLoss& loss) const;

  int dim() const { return dim_; }
  Kind kind() const { return kind_; }
  const RobustLoss& robustLoss() const { return robust_; }
  bool isRobust() const { return robust_.kind != RobustLoss::Kind::kNone; }
  // The dense square-root information R (for tests and for callers that need it).
  Eigen::MatrixXd sqrtInformation() const;

  // r ← R·r, in place (r has dim() rows).
  void whitenInPlace(Eigen::Ref<Eigen::VectorXd> r) const;
  // J ← R·J, in place (J has dim() rows).
  void whitenInPlace(Eigen::Ref<Eigen::MatrixXd> J) const;

  // The error for an *unwhitened* residual: ½‖R·r‖², or ρ(‖R·r‖) when robust.
  double error(const Eigen::Ref<const Eigen::VectorXd>& r) const;
  // Error for an already whitened residual.
  double errorFromWhitened(double squared_norm) const;
  // √w(e) by which a robust model scales the whitened residual and Jacobian; 1 otherwise.
  double robustScale(double whitened_squared_norm) const;

 private:
  NoiseModel(Kind kind, int dim) : kind_(kind), dim_(dim) {}

  Kind kind_ = Kind::kIsotropic;
  int dim_ = 0;
  double inv_sigma_ = 1.0;      // kIsotropic
  Eigen::VectorXd inv_sigmas_;  // kDiagonal
  Eigen::MatrixXd sqrt_info_;   // kGaussian, upper triangular
  RobustLoss robust_;
};

}  // namespace canopy
