#include "core/graph/noise_model.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace canopy {
namespace {

bool positiveFinite(double x) { return std::isfinite(x) && x > 0.0; }

// Asymmetry of a square matrix relative to its largest entry (scale-free, so that a matrix
// of tiny entries is judged like any other).
double asymmetry(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const double scale = M.cwiseAbs().maxCoeff();
  return scale > 0.0 ? (M - M.transpose()).cwiseAbs().maxCoeff() / scale : 0.0;
}

// fromInformation's checks of a square information matrix.
Status checkInformation(const Eigen::MatrixXd& information) {
  if (!information.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "information matrix has NaN or infinite entries");
  }
  if (asymmetry(information) > 1e-9) {
    return Status(StatusCode::kInvalidArgument, "information matrix is not symmetric");
  }
  return Status::ok();
}

}  // namespace

// ---- RobustLoss ------------------------------------------------------------------------

double RobustLoss::loss(double e) const {
  const double a = std::abs(e);
  switch (kind) {
    case Kind::kNone:
      return 0.5 * e * e;
    case Kind::kHuber:
      return a <= k ? 0.5 * e * e : k * a - 0.5 * k * k;
    case Kind::kCauchy:
      return 0.5 * k * k * std::log1p(e * e / (k * k));
    case Kind::kTukey: {
      if (a > k) return k * k / 6.0;
      // k²/6·(1 - u³) with u = 1 - t, t = (e/k)², written as k²/6·t·(1 + u + u²) so that it
      // keeps full relative accuracy as e → 0.
      const double t = (e / k) * (e / k);
      const double u = 1.0 - t;
      return k * k / 6.0 * t * (1.0 + u + u * u);
    }
    case Kind::kDcs: {
      // ∫ e·w(e) de with w = 4Φ²/(Φ + e²)² beyond e² = Φ, continuous at e² = Φ.
      const double e2 = e * e;
      if (e2 <= k) return 0.5 * e2;
      return k * (3.0 * e2 - k) / (2.0 * (k + e2));
    }
  }
  return 0.5 * e * e;
}

double RobustLoss::weight(double e) const {
  const double a = std::abs(e);
  switch (kind) {
    case Kind::kNone:
      return 1.0;
    case Kind::kHuber:
      return a <= k ? 1.0 : k / a;
    case Kind::kCauchy:
      return 1.0 / (1.0 + e * e / (k * k));
    case Kind::kTukey: {
      if (a > k) return 0.0;
      const double u = 1.0 - (e / k) * (e / k);
      return u * u;
    }
    case Kind::kDcs: {
      // Agarwal et al. 2013, eq. (15): s = min(1, 2Φ/(Φ + e²)), weight s².
      const double e2 = e * e;
      if (e2 <= k) return 1.0;
      const double s = 2.0 * k / (k + e2);
      return s * s;
    }
  }
  return 1.0;
}

// ---- NoiseModel construction -----------------------------------------------------------

NoiseModel NoiseModel::unit(int dim) {
  CANOPY_CHECK(dim > 0) << "noise model dimension " << dim;
  return NoiseModel(Kind::kIsotropic, dim);
}

Expected<NoiseModel> NoiseModel::isotropic(int dim, double sigma) {
  if (dim <= 0) {
    return Status(StatusCode::kInvalidArgument,
                  "isotropic noise: dimension " + std::to_string(dim));
  }
  if (!positiveFinite(sigma)) {
    return Status(StatusCode::kInvalidArgument, "isotropic noise: sigma " + std::to_string(sigma) +
                                                    " is not positive and finite");
  }
  NoiseModel m(Kind::kIsotropic, dim);
  m.inv_sigma_ = 1.0 / sigma;
  return m;
}

Expected<NoiseModel> NoiseModel::diagonal(const Eigen::VectorXd& sigmas) {
  if (sigmas.size() == 0) return Status(StatusCode::kInvalidArgument, "diagonal noise: no sigmas");
  for (Eigen::Index i = 0; i < sigmas.size(); ++i) {
    if (!positiveFinite(sigmas[i])) {
      return Status(StatusCode::kInvalidArgument, "diagonal noise: sigma[" + std::to_string(i) +
                                                      "] = " + std::to_string(sigmas[i]) +
                                                      " is not positive and finite");
    }
  }
  NoiseModel m(Kind::kDiagonal, static_cast<int>(sigmas.size()));
  m.inv_sigmas_ = sigmas.cwiseInverse();
  return m;
}

Expected<NoiseModel> NoiseModel::fromInformation(const Eigen::MatrixXd& information) {
  const Eigen::Index n = information.rows();
  if (n == 0 || information.cols() != n) {
    return Status(StatusCode::kInvalidArgument, "information matrix must be square and non-empty");
  }
  CANOPY_RETURN_IF_ERROR(checkInformation(information));
  Eigen::LLT<Eigen::MatrixXd> llt(information);
  if (llt.info() != Eigen::Success) {
    return Status(StatusCode::kNotPositiveDefinite, "information matrix is not positive definite");
  }
  NoiseModel m(Kind::kGaussian, static_cast<int>(n));
  m.sqrt_info_ = llt.matrixU();  // Λ = L·Lᵀ = Uᵀ·U, so R = U
  return m;
}

Expected<NoiseModel> NoiseModel::fromCovariance(const Eigen::MatrixXd& covariance) {
  NoiseModel m(Kind::kGaussian, 0);
  CANOPY_RETURN_IF_ERROR(m.assignCovariance(covariance));
  return m;
}

Status NoiseModel::assignCovariance(const Eigen::Ref<const Eigen::MatrixXd>& covariance) {
  const Eigen::Index n = covariance.rows();
  if (n == 0 || covariance.cols() != n || !covariance.allFinite() || asymmetry(covariance) > 1e-9) {
    return Status(StatusCode::kInvalidArgument,
                  "covariance must be square, finite, symmetric and non-empty");
  }
  // Σ = LLᵀ, Λ = Σ⁻¹ and Λ = UᵀU (R = U) in the calling thread's buffers, which keep their
  // storage from one model of this size to the next.
  struct Scratch {
    Eigen::LLT<Eigen::MatrixXd> covariance, information;
    Eigen::MatrixXd inverse;
  };
  thread_local Scratch scratch;
  scratch.covariance.compute(covariance);
  if (scratch.covariance.info() != Eigen::Success) {
    return Status(StatusCode::kNotPositiveDefinite, "covariance matrix is not positive definite");
  }
  scratch.inverse = scratch.covariance.solve(Eigen::MatrixXd::Identity(n, n));
  CANOPY_RETURN_IF_ERROR(checkInformation(scratch.inverse));
  scratch.information.compute(scratch.inverse);
  if (scratch.information.info() != Eigen::Success) {
    return Status(StatusCode::kNotPositiveDefinite, "information matrix is not positive definite");
  }
  kind_ = Kind::kGaussian;
  dim_ = static_cast<int>(n);
  inv_sigma_ = 1.0;
  inv_sigmas_.resize(0);
  sqrt_info_ = scratch.information.matrixU();  // Λ = L·Lᵀ = Uᵀ·U, so R = U
  robust_ = RobustLoss();
  return Status::ok();
}

Expected<NoiseModel> NoiseModel::fromSqrtInformation(const Eigen::MatrixXd& R) {
  const Eigen::Index n = R.rows();
  if (n == 0 || R.cols() != n || !R.allFinite()) {
    return Status(StatusCode::kInvalidArgument,
                  "square-root information must be square and finite");
  }
  if (!R.triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0)) {
    return Status(StatusCode::kInvalidArgument, "square-root information must be upper triangular");
  }
  if ((R.diagonal().array() <= 0.0).any()) {
    return Status(StatusCode::kNotPositiveDefinite,
                  "square-root information needs a positive diagonal");
  }
  NoiseModel m(Kind::kGaussian, static_cast<int>(n));
  m.sqrt_info_ = R;
  return m;
}

Expected<NoiseModel> NoiseModel::withRobustLoss(const RobustLoss& loss) const {
  if (loss.kind != RobustLoss::Kind::kNone && !positiveFinite(loss.k)) {
    return Status(StatusCode::kInvalidArgument,
                  "robust loss threshold " + std::to_string(loss.k) + " is not positive");
  }
  NoiseModel m = *this;
  m.robust_ = loss;
  return m;
}

Eigen::MatrixXd NoiseModel::sqrtInformation() const {
  switch (kind_) {
    case Kind::kIsotropic:
      return inv_sigma_ * Eigen::MatrixXd::Identity(dim_, dim_);
    case Kind::kDiagonal:
      return inv_sigmas_.asDiagonal();
    case Kind::kGaussian:
      return sqrt_info_;
  }
  return {};
}

// ---- whitening -------------------------------------------------------------------------

void NoiseModel::whitenInPlace(Eigen::Ref<Eigen::VectorXd> r) const {
  CANOPY_DCHECK(r.size() == dim_);
  switch (kind_) {
    case Kind::kIsotropic:
      r *= inv_sigma_;
      return;
    case Kind::kDiagonal:
      r.array() *= inv_sigmas_.array();
      return;
    case Kind::kGaussian:
      // Row i of R·r uses only r_j with j ≥ i, which are not yet overwritten: in place,
      // no temporary.
      for (int i = 0; i < dim_; ++i) {
        r[i] = sqrt_info_.row(i).tail(dim_ - i).dot(r.tail(dim_ - i));
      }
      return;
  }
}

void NoiseModel::whitenInPlace(Eigen::Ref<Eigen::MatrixXd> J) const {
  CANOPY_DCHECK(J.rows() == dim_);
  switch (kind_) {
    case Kind::kIsotropic:
      J *= inv_sigma_;
      return;
    case Kind::kDiagonal:
      J.array().colwise() *= inv_sigmas_.array();
      return;
    case Kind::kGaussian:
      // Column by column, as for a vector: in place and without a temporary.
      for (Eigen::Index c = 0; c < J.cols(); ++c) {
        for (int i = 0; i < dim_; ++i) {
          J(i, c) = sqrt_info_.row(i).tail(dim_ - i).dot(J.col(c).tail(dim_ - i));
        }
      }
      return;
  }
}

double NoiseModel::errorFromWhitened(double squared_norm) const {
  if (!isRobust()) return 0.5 * squared_norm;
  return robust_.loss(std::sqrt(squared_norm));
}

double NoiseModel::error(const Eigen::Ref<const Eigen::VectorXd>& r) const {
  double sq = 0.0;
  switch (kind_) {
    case Kind::kIsotropic:
      sq = inv_sigma_ * inv_sigma_ * r.squaredNorm();
      break;
    case Kind::kDiagonal:
      sq = r.cwiseProduct(inv_sigmas_).squaredNorm();
      break;
    case Kind::kGaussian:
      for (int i = 0; i < dim_; ++i) {
        const double ri = sqrt_info_.row(i).tail(dim_ - i).dot(r.tail(dim_ - i));
        sq += ri * ri;
      }
      break;
  }
  return errorFromWhitened(sq);
}

double NoiseModel::robustScale(double whitened_squared_norm) const {
  if (!isRobust()) return 1.0;
  return std::sqrt(robust_.weight(std::sqrt(whitened_squared_norm)));
}

}  // namespace canopy
