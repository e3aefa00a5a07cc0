// NoiseModel (isotropic, diagonal, full Gaussian square-root information) and RobustLoss
// (Huber, Cauchy, Tukey, DCS): whitening, validation of every constructor, and the robust
// loss/weight pair (weight = ρ'(e)/e checked against a numerical derivative of ρ).
#include "core/graph/noise_model.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/common/check.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

::testing::AssertionResult matNear(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tol) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    return ::testing::AssertionFailure() << "shapes differ: " << a.rows() << "x" << a.cols()
                                         << " vs " << b.rows() << "x" << b.cols();
  }
  const double d = a.size() == 0 ? 0.0 : (a - b).cwiseAbs().maxCoeff();
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "differ by " << d << " > " << tol << "\n"
                                       << a << "\nvs\n"
                                       << b;
}

// Whitening through the in-place API, on copies.
Eigen::VectorXd whiten(const NoiseModel& m, const Eigen::VectorXd& r) {
  Eigen::VectorXd out = r;
  m.whitenInPlace(Eigen::Ref<Eigen::VectorXd>(out));
  return out;
}
Eigen::MatrixXd whiten(const NoiseModel& m, const Eigen::MatrixXd& J) {
  Eigen::MatrixXd out = J;
  m.whitenInPlace(Eigen::Ref<Eigen::MatrixXd>(out));
  return out;
}

// The checks every valid Gaussian model must pass, whatever its kind: R·r and R·J whiten,
// error = ½‖R·r‖², RᵀR = expected_information, R upper triangular.
void expectConsistentModel(const NoiseModel& m, const Eigen::MatrixXd& expected_information,
                           std::mt19937& rng) {
  const int n = m.dim();
  ASSERT_EQ(expected_information.rows(), n);
  const Eigen::MatrixXd R = m.sqrtInformation();
  ASSERT_EQ(R.rows(), n);
  ASSERT_EQ(R.cols(), n);
  const double scale = std::max(1.0, expected_information.cwiseAbs().maxCoeff());
  EXPECT_TRUE(matNear(R.transpose() * R, expected_information, 1e-12 * scale));
  EXPECT_TRUE(R.triangularView<Eigen::StrictlyLower>().toDenseMatrix().isZero(0.0));
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd r = test::randomVectorX(rng, n, 2.0);
    const Eigen::VectorXd rw = R * r;
    EXPECT_TRUE(matNear(whiten(m, r), rw, 1e-13 * std::max(1.0, rw.cwiseAbs().maxCoeff())));
    const Eigen::MatrixXd J = test::randomMatrix(rng, n, 7, 2.0);
    const Eigen::MatrixXd Jw = R * J;
    EXPECT_TRUE(matNear(whiten(m, J), Jw, 1e-13 * std::max(1.0, Jw.cwiseAbs().maxCoeff())));
    const double expected_error = 0.5 * r.dot(expected_information * r);
    EXPECT_NEAR(m.error(r), expected_error, 1e-12 * std::max(1.0, expected_error));
    EXPECT_NEAR(m.errorFromWhitened(rw.squaredNorm()), 0.5 * rw.squaredNorm(),
                1e-15 * std::max(1.0, rw.squaredNorm()));
    EXPECT_EQ(m.robustScale(rw.squaredNorm()), 1.0);
  }
  EXPECT_FALSE(m.isRobust());
}

// ---- Gaussian models --------------------------------------------------------------------

TEST(NoiseModel, Unit) {
  std::mt19937 rng(7);
  const NoiseModel m = NoiseModel::unit(4);
  EXPECT_EQ(m.dim(), 4);
  EXPECT_EQ(m.kind(), NoiseModel::Kind::kIsotropic);
  EXPECT_EQ(m.sqrtInformation(), Eigen::MatrixXd::Identity(4, 4));
  expectConsistentModel(m, Eigen::MatrixXd::Identity(4, 4), rng);
}

TEST(NoiseModel, Isotropic) {
  std::mt19937 rng(7);
  const Expected<NoiseModel> m = NoiseModel::isotropic(3, 0.25);
  ASSERT_TRUE(m.isOk()) << m.status().toString();
  EXPECT_EQ(m->dim(), 3);
  EXPECT_EQ(m->kind(), NoiseModel::Kind::kIsotropic);
  EXPECT_TRUE(matNear(m->sqrtInformation(), 4.0 * Eigen::MatrixXd::Identity(3, 3), 0.0));
  expectConsistentModel(*m, 16.0 * Eigen::MatrixXd::Identity(3, 3), rng);
  const Eigen::VectorXd r = Eigen::Vector3d(1.0, -2.0, 0.5);
  EXPECT_NEAR(m->error(r), 0.5 * 16.0 * r.squaredNorm(), 1e-13);
}

TEST(NoiseModel, Diagonal) {
  std::mt19937 rng(7);
  Eigen::VectorXd sigmas(5);
  sigmas << 0.1, 2.0, 1e-3, 5.0, 1.0;
  const Expected<NoiseModel> m = NoiseModel::diagonal(sigmas);
  ASSERT_TRUE(m.isOk()) << m.status().toString();
  EXPECT_EQ(m->dim(), 5);
  EXPECT_EQ(m->kind(), NoiseModel::Kind::kDiagonal);
  const Eigen::MatrixXd expected_R = sigmas.cwiseInverse().asDiagonal();
  EXPECT_TRUE(matNear(m->sqrtInformation(), expected_R, 1e-15 * 1e3));
  expectConsistentModel(*m, Eigen::MatrixXd(sigmas.array().square().inverse().matrix().asDiagonal()),
                        rng);
}

TEST(NoiseModel, FromInformation) {
  std::mt19937 rng(7);
  for (int n : {1, 2, 3, 6, 9, 15}) {
    const Eigen::MatrixXd info = test::randomSpd(rng, n, 0.1, 100.0);
    const Expected<NoiseModel> m = NoiseModel::fromInformation(info);
    ASSERT_TRUE(m.isOk()) << m.status().toString();
    EXPECT_EQ(m->dim(), n);
    EXPECT_EQ(m->kind(), NoiseModel::Kind::kGaussian);
    // R has a positive diagonal (the Cholesky factor), and is therefore unique.
    EXPECT_TRUE((m->sqrtInformation().diagonal().array() > 0.0).all());
    expectConsistentModel(*m, info, rng);
  }
}

TEST(NoiseModel, FromCovariance) {
  std::mt19937 rng(7);
  for (int n : {1, 3, 6, 15}) {
    const Eigen::MatrixXd cov = test::randomSpd(rng, n, 1e-3, 10.0);
    const Expected<NoiseModel> m = NoiseModel::fromCovariance(cov);
    ASSERT_TRUE(m.isOk()) << m.status().toString();
    EXPECT_EQ(m->kind(), NoiseModel::Kind::kGaussian);
    const Eigen::MatrixXd R = m->sqrtInformation();
    // RᵀR·Σ = I.
    EXPECT_TRUE(matNear(R.transpose() * R * cov, Eigen::MatrixXd::Identity(n, n), 1e-11));
    expectConsistentModel(*m, cov.inverse(), rng);
  }
}

// assignCovariance re-forms a model in place (the storage of a pooled IMU factor's noise):
// bit for bit the model of the original formula (R = chol(Σ⁻¹), Σ⁻¹ from the Cholesky factor
// of Σ), whatever the model held before, and a bad covariance leaves it unchanged.
TEST(NoiseModel, AssignCovarianceInPlaceIsTheFreshModel) {
  std::mt19937 rng(11);
  NoiseModel m = NoiseModel::isotropic(3, 0.5).value();
  for (int n : {15, 6, 15}) {
    const Eigen::MatrixXd cov = test::randomSpd(rng, n, 1e-3, 10.0);
    ASSERT_TRUE(m.assignCovariance(cov).isOk());
    const Eigen::MatrixXd info = cov.llt().solve(Eigen::MatrixXd::Identity(n, n));
    const Eigen::MatrixXd R = info.llt().matrixU();
    EXPECT_EQ(m.kind(), NoiseModel::Kind::kGaussian);
    EXPECT_EQ(m.dim(), n);
    EXPECT_FALSE(m.isRobust());
    EXPECT_EQ(m.sqrtInformation(), R);  // exactly
    EXPECT_EQ(NoiseModel::fromCovariance(cov).value().sqrtInformation(), R);
  }
  const Eigen::MatrixXd before = m.sqrtInformation();
  Eigen::MatrixXd indefinite = Eigen::MatrixXd::Identity(15, 15);
  indefinite(3, 3) = -1.0;
  EXPECT_EQ(m.assignCovariance(indefinite).code(), StatusCode::kNotPositiveDefinite);
  Eigen::MatrixXd asymmetric = Eigen::MatrixXd::Identity(15, 15);
  asymmetric(0, 1) = 0.5;
  EXPECT_EQ(m.assignCovariance(asymmetric).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(m.dim(), 15);
  EXPECT_EQ(m.sqrtInformation(), before);
}

TEST(NoiseModel, FromCovarianceOfRealisticMagnitudes) {
  // A pose covariance with 1 mrad attitude and 5 cm position σ, and an IMU-bias covariance
  // of σ = 1e-5: tiny and widely spread entries must not trip the validation.
  Eigen::VectorXd s(6);
  s << 1e-3, 1e-3, 1e-3, 0.05, 0.05, 0.05;
  EXPECT_TRUE(NoiseModel::fromCovariance(Eigen::MatrixXd(s.array().square().matrix().asDiagonal())).isOk());
  std::mt19937 rng(7);
  const Eigen::MatrixXd bias_cov = test::randomSpd(rng, 6, 1e-12, 1e-10);
  const Expected<NoiseModel> m = NoiseModel::fromCovariance(bias_cov);
  ASSERT_TRUE(m.isOk()) << m.status().toString();
  const Eigen::MatrixXd R = m->sqrtInformation();
  EXPECT_TRUE(matNear(R.transpose() * R * bias_cov, Eigen::MatrixXd::Identity(6, 6), 1e-9));
}

TEST(NoiseModel, FromSqrtInformation) {
  std::mt19937 rng(7);
  for (int n : {1, 4, 9}) {
    Eigen::MatrixXd R = test::randomMatrix(rng, n, n, 2.0).triangularView<Eigen::Upper>();
    R.diagonal() = R.diagonal().cwiseAbs().array() + 0.5;
    const Expected<NoiseModel> m = NoiseModel::fromSqrtInformation(R);
    ASSERT_TRUE(m.isOk()) << m.status().toString();
    EXPECT_EQ(m->kind(), NoiseModel::Kind::kGaussian);
    EXPECT_EQ(m->sqrtInformation(), R);
    expectConsistentModel(*m, R.transpose() * R, rng);
  }
}

TEST(NoiseModel, WhitenLargeGaussianInPlaceWithoutAliasing) {
  // The in-place triangular product must read every r_j before overwriting it.
  std::mt19937 rng(7);
  const Eigen::MatrixXd info = test::randomSpd(rng, 15, 0.5, 50.0);
  const NoiseModel m = NoiseModel::fromInformation(info).value();
  const Eigen::MatrixXd J = test::randomMatrix(rng, 15, 16);
  EXPECT_TRUE(matNear(whiten(m, J), m.sqrtInformation() * J, 1e-12));
  // A block of a larger matrix (as a factor whitens its [A | b]).
  Eigen::MatrixXd big = test::randomMatrix(rng, 15, 30);
  const Eigen::MatrixXd expected = m.sqrtInformation() * big.middleCols(4, 10);
  Eigen::Ref<Eigen::MatrixXd> block = big.middleCols(4, 10);
  m.whitenInPlace(block);
  EXPECT_TRUE(matNear(big.middleCols(4, 10), expected, 1e-12));
}

// ---- validation -------------------------------------------------------------------------

TEST(NoiseModel, IsotropicRejectsBadSigma) {
  for (double sigma : {0.0, -1.0, kNaN, kInf, -kInf}) {
    const Expected<NoiseModel> m = NoiseModel::isotropic(3, sigma);
    EXPECT_FALSE(m.isOk()) << "sigma " << sigma;
    EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument) << "sigma " << sigma;
  }
  EXPECT_EQ(NoiseModel::isotropic(0, 1.0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(NoiseModel::isotropic(-2, 1.0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(NoiseModel::isotropic(1, 1e-300).isOk());
}

TEST(NoiseModel, DiagonalRejectsBadSigmas) {
  for (double bad : {0.0, -0.5, kNaN, kInf}) {
    Eigen::VectorXd sigmas(3);
    sigmas << 1.0, bad, 2.0;
    const Expected<NoiseModel> m = NoiseModel::diagonal(sigmas);
    EXPECT_EQ(m.status().code(), StatusCode::kInvalidArgument) << "sigma " << bad;
    // The message says which sigma.
    EXPECT_NE(m.status().message().find("1"), std::string::npos) << m.status().message();
  }
  EXPECT_EQ(NoiseModel::diagonal(Eigen::VectorXd()).status().code(), StatusCode::kInvalidArgument);
}

TEST(NoiseModel, FromInformationRejectsBadMatrices) {
  std::mt19937 rng(7);
  const Eigen::MatrixXd good = test::randomSpd(rng, 3);
  ASSERT_TRUE(NoiseModel::fromInformation(good).isOk());

  Eigen::MatrixXd asym = good;
  asym(0, 2) += 0.1;
  EXPECT_EQ(NoiseModel::fromInformation(asym).status().code(), StatusCode::kInvalidArgument);

  Eigen::MatrixXd nan = good;
  nan(1, 1) = kNaN;
  EXPECT_EQ(NoiseModel::fromInformation(nan).status().code(), StatusCode::kInvalidArgument);
  Eigen::MatrixXd inf = good;
  inf(0, 0) = kInf;
  EXPECT_EQ(NoiseModel::fromInformation(inf).status().code(), StatusCode::kInvalidArgument);

  Eigen::Matrix3d indefinite = Eigen::Vector3d(1.0, -1.0, 2.0).asDiagonal();
  EXPECT_EQ(NoiseModel::fromInformation(indefinite).status().code(),
            StatusCode::kNotPositiveDefinite);
  EXPECT_EQ(NoiseModel::fromInformation(Eigen::MatrixXd::Zero(3, 3)).status().code(),
            StatusCode::kNotPositiveDefinite);
  EXPECT_EQ(NoiseModel::fromInformation(Eigen::MatrixXd::Ones(3, 3)).status().code(),
            StatusCode::kNotPositiveDefinite);  // PSD, rank 1
  EXPECT_EQ(NoiseModel::fromInformation(-good).status().code(), StatusCode::kNotPositiveDefinite);

  EXPECT_EQ(NoiseModel::fromInformation(Eigen::MatrixXd::Identity(3, 2)).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(NoiseModel::fromInformation(Eigen::MatrixXd()).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(NoiseModel, FromCovarianceRejectsBadMatrices) {
  std::mt19937 rng(7);
  const Eigen::MatrixXd good = test::randomSpd(rng, 4);
  Eigen::MatrixXd asym = good;
  asym(3, 0) -= 0.2;
  EXPECT_EQ(NoiseModel::fromCovariance(asym).status().code(), StatusCode::kInvalidArgument);
  Eigen::MatrixXd nan = good;
  nan(2, 1) = nan(1, 2) = kNaN;
  EXPECT_EQ(NoiseModel::fromCovariance(nan).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(NoiseModel::fromCovariance(-good).status().code(), StatusCode::kNotPositiveDefinite);
  EXPECT_EQ(NoiseModel::fromCovariance(Eigen::MatrixXd::Zero(4, 4)).status().code(),
            StatusCode::kNotPositiveDefinite);
  Eigen::Matrix2d indefinite;
  indefinite << 1.0, 2.0, 2.0, 1.0;
  EXPECT_EQ(NoiseModel::fromCovariance(indefinite).status().code(),
            StatusCode::kNotPositiveDefinite);
  EXPECT_EQ(NoiseModel::fromCovariance(Eigen::MatrixXd::Identity(2, 3)).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(NoiseModel::fromCovariance(Eigen::MatrixXd()).status().code(),
            StatusCode::kInvalidArgument);
}

// Regression (library bug found by this test, since fixed): the symmetry check scaled the
// asymmetry by max(1, max|M|), an *absolute* 1e-9 test for matrices whose entries are below
// 1, so covariances of realistic size (IMU noise, σ ~ 1e-5, Σ ~ 1e-10) that were grossly
// non-symmetric were accepted and the model was built from the lower triangle only.
TEST(NoiseModel, FromCovarianceRejectsAsymmetricSmallMatrix) {
  Eigen::Matrix2d cov;
  cov << 1.0, 0.5,  //
      0.1, 1.0;     // 80% asymmetric
  cov *= 1e-10;
  EXPECT_EQ(NoiseModel::fromCovariance(cov).status().code(), StatusCode::kInvalidArgument);
  // The same matrix as an information matrix: same check, same defect.
  EXPECT_EQ(NoiseModel::fromInformation(cov).status().code(), StatusCode::kInvalidArgument);
  // Scaled up, the same relative asymmetry is caught: only the scale differs.
  EXPECT_EQ(NoiseModel::fromCovariance(cov * 1e10).status().code(), StatusCode::kInvalidArgument);
}

TEST(NoiseModel, FromSqrtInformationRejectsBadMatrices) {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  R(0, 2) = 0.3;
  ASSERT_TRUE(NoiseModel::fromSqrtInformation(R).isOk());
  Eigen::Matrix3d lower = R;
  lower(2, 0) = 0.1;
  EXPECT_EQ(NoiseModel::fromSqrtInformation(lower).status().code(), StatusCode::kInvalidArgument);
  Eigen::Matrix3d zero_diag = R;
  zero_diag(1, 1) = 0.0;
  EXPECT_EQ(NoiseModel::fromSqrtInformation(zero_diag).status().code(),
            StatusCode::kNotPositiveDefinite);
  Eigen::Matrix3d negative_diag = R;
  negative_diag(2, 2) = -1.0;
  EXPECT_EQ(NoiseModel::fromSqrtInformation(negative_diag).status().code(),
            StatusCode::kNotPositiveDefinite);
  Eigen::Matrix3d nan = R;
  nan(0, 1) = kNaN;
  EXPECT_EQ(NoiseModel::fromSqrtInformation(nan).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(NoiseModel::fromSqrtInformation(Eigen::MatrixXd::Identity(3, 2)).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(NoiseModel, UnitWithNonPositiveDimensionFiresCheck) {
  CheckFailureHandler previous =
      setCheckFailureHandler([](const std::string& m) { throw std::runtime_error(m); });
  EXPECT_THROW((void)NoiseModel::unit(0), std::runtime_error);
  setCheckFailureHandler(previous);
}

// ---- robust losses ----------------------------------------------------------------------

struct LossCase {
  RobustLoss loss;
  double threshold_e;  // where the loss changes regime, on e
  const char* name;
};

std::vector<LossCase> lossCases() {
  std::vector<LossCase> out;
  for (double k : {0.5, 1.0, 2.5}) {
    out.push_back({RobustLoss::huber(k), k, "huber"});
    out.push_back({RobustLoss::cauchy(k), k, "cauchy"});
    out.push_back({RobustLoss::tukey(k), k, "tukey"});
    out.push_back({RobustLoss::dcs(k), std::sqrt(k), "dcs"});  // Φ on e²
  }
  return out;
}

TEST(RobustLoss, NoneIsLeastSquares) {
  const RobustLoss none = RobustLoss::none();
  EXPECT_EQ(none.kind, RobustLoss::Kind::kNone);
  for (double e : {0.0, 0.3, -2.0, 100.0}) {
    EXPECT_DOUBLE_EQ(none.loss(e), 0.5 * e * e);
    EXPECT_EQ(none.weight(e), 1.0);
  }
}

TEST(RobustLoss, QuadraticNearZero) {
  for (const LossCase& c : lossCases()) {
    EXPECT_EQ(c.loss.loss(0.0), 0.0) << c.name;
    EXPECT_NEAR(c.loss.weight(0.0), 1.0, 1e-15) << c.name;
    for (double f : {1e-6, 1e-4, 1e-2}) {
      const double e = f * c.threshold_e;
      // ρ(e) = ½e² + O(e⁴): the relative deviation is O(e²).
      EXPECT_NEAR(c.loss.loss(e) / (0.5 * e * e), 1.0, 10.0 * f * f + 1e-14) << c.name << " e " << e;
      EXPECT_NEAR(c.loss.weight(e), 1.0, 10.0 * f * f) << c.name << " e " << e;
    }
  }
}

// Regression (library bug found by this test, since fixed): Tukey's loss computed as
// k²/6·(1 - u³) with u = 1 - (e/k)² cancels catastrophically for e ≪ k: a relative error of
// about ε·(k/e)², 2e-5 at e = 1e-6·k, and exactly 0 instead of ½e² for e < 1e-8·k. The
// header promises ρ(e) = ½e² + O(e⁴) near 0 for every kind.
TEST(RobustLoss, TukeyLossRelativeAccuracyNearZero) {
  for (double k : {0.5, 1.0, 4.685}) {
    const RobustLoss tukey = RobustLoss::tukey(k);
    for (double f : {1e-9, 1e-6, 1e-4}) {
      const double e = f * k;
      EXPECT_NEAR(tukey.loss(e) / (0.5 * e * e), 1.0, 10.0 * f * f + 1e-14) << "k " << k << " e " << e;
    }
  }
}

TEST(RobustLoss, WeightIsDerivativeOverE) {
  for (const LossCase& c : lossCases()) {
    for (double f : {0.05, 0.3, 0.7, 0.95, 0.999, 1.001, 1.05, 1.5, 2.0, 4.0, 20.0}) {
      for (double sign : {1.0, -1.0}) {
        const double e = sign * f * c.threshold_e;
        const double h = 1e-6 * c.threshold_e;
        // Central difference of ρ, away from the kink of ρ'' at the threshold.
        ASSERT_GT(std::abs(std::abs(e) - c.threshold_e), 2.0 * h);
        const double d_loss = (c.loss.loss(e + h) - c.loss.loss(e - h)) / (2.0 * h);
        EXPECT_NEAR(c.loss.weight(e), d_loss / e, 1e-7) << c.name << " k " << c.loss.k << " e " << e;
      }
    }
  }
}

TEST(RobustLoss, ContinuousAtThreshold) {
  for (const LossCase& c : lossCases()) {
    const double t = c.threshold_e;
    const double below = t * (1.0 - 1e-12), above = t * (1.0 + 1e-12);
    EXPECT_NEAR(c.loss.loss(below), c.loss.loss(above), 1e-10 * std::max(1.0, t * t)) << c.name;
    EXPECT_NEAR(c.loss.weight(below), c.loss.weight(above), 1e-10) << c.name;
    // ρ' = e·w is continuous too (the losses are C¹).
    EXPECT_NEAR(below * c.loss.weight(below), above * c.loss.weight(above), 1e-10 * std::max(1.0, t))
        << c.name;
  }
}

TEST(RobustLoss, WeightInUnitIntervalAndLossMonotone) {
  for (const LossCase& c : lossCases()) {
    double previous_loss = 0.0;
    for (int i = 0; i <= 400; ++i) {
      const double e = 0.025 * i * c.threshold_e;  // up to 10 thresholds
      const double w = c.loss.weight(e);
      EXPECT_GE(w, 0.0) << c.name << " e " << e;
      EXPECT_LE(w, 1.0) << c.name << " e " << e;
      const double l = c.loss.loss(e);
      EXPECT_GE(l, previous_loss - 1e-15) << c.name << " e " << e;
      EXPECT_LE(l, 0.5 * e * e + 1e-15) << c.name << " e " << e;  // robust: never above LS
      EXPECT_EQ(c.loss.loss(-e), l) << c.name;
      EXPECT_EQ(c.loss.weight(-e), w) << c.name;
      previous_loss = l;
    }
    EXPECT_GE(c.loss.weight(1e12), 0.0);
    EXPECT_TRUE(std::isfinite(c.loss.loss(1e12))) << c.name;
  }
}

TEST(RobustLoss, KnownValues) {
  // Huber, k = 1: linear beyond k.
  EXPECT_DOUBLE_EQ(RobustLoss::huber(1.0).loss(3.0), 3.0 - 0.5);
  EXPECT_DOUBLE_EQ(RobustLoss::huber(1.0).weight(4.0), 0.25);
  // Cauchy: ½k²·log(1 + e²/k²), w = 1/(1 + e²/k²).
  EXPECT_DOUBLE_EQ(RobustLoss::cauchy(2.0).loss(2.0), 2.0 * std::log(2.0));
  EXPECT_DOUBLE_EQ(RobustLoss::cauchy(2.0).weight(2.0), 0.5);
  // Tukey: constant k²/6 and weight 0 beyond k.
  EXPECT_DOUBLE_EQ(RobustLoss::tukey(3.0).loss(5.0), 1.5);
  EXPECT_EQ(RobustLoss::tukey(3.0).weight(5.0), 0.0);
  // DCS: weight (2Φ/(Φ + e²))² beyond e² = Φ; the loss tends to 3Φ/2.
  EXPECT_DOUBLE_EQ(RobustLoss::dcs(1.0).weight(std::sqrt(3.0)), 0.25);
  EXPECT_NEAR(RobustLoss::dcs(2.0).loss(1e8), 3.0, 1e-9);
}

TEST(NoiseModel, RobustErrorAndScale) {
  std::mt19937 rng(7);
  const Eigen::MatrixXd info = test::randomSpd(rng, 3, 0.5, 4.0);
  const NoiseModel base = NoiseModel::fromInformation(info).value();
  for (const LossCase& c : lossCases()) {
    const Expected<NoiseModel> robust = base.withRobustLoss(c.loss);
    ASSERT_TRUE(robust.isOk()) << robust.status().toString();
    EXPECT_TRUE(robust->isRobust());
    EXPECT_EQ(robust->robustLoss().kind, c.loss.kind);
    EXPECT_EQ(robust->robustLoss().k, c.loss.k);
    EXPECT_EQ(robust->dim(), 3);
    EXPECT_EQ(robust->sqrtInformation(), base.sqrtInformation());
    EXPECT_FALSE(base.isRobust());  // the original is unchanged
    for (double scale : {0.01, 0.5, 1.0, 3.0, 10.0}) {
      const Eigen::VectorXd r = scale * test::randomVectorX(rng, 3);
      const Eigen::VectorXd rw = base.sqrtInformation() * r;
      const double e = rw.norm();
      EXPECT_NEAR(robust->error(r), c.loss.loss(e), 1e-12 * std::max(1.0, e * e)) << c.name;
      EXPECT_NEAR(robust->errorFromWhitened(e * e), c.loss.loss(e), 1e-12 * std::max(1.0, e * e));
      EXPECT_NEAR(robust->robustScale(e * e), std::sqrt(c.loss.weight(e)), 1e-14) << c.name;
      // Whitening is unaffected by the loss (the scale is applied by the factor).
      EXPECT_TRUE(matNear(whiten(*robust, r), rw, 1e-13));
    }
  }
}

TEST(NoiseModel, WithRobustLossValidatesThreshold) {
  const NoiseModel base = NoiseModel::unit(2);
  for (double k : {0.0, -1.0, kNaN, kInf}) {
    EXPECT_EQ(base.withRobustLoss(RobustLoss::huber(k)).status().code(),
              StatusCode::kInvalidArgument) << "k " << k;
    EXPECT_EQ(base.withRobustLoss(RobustLoss::dcs(k)).status().code(),
              StatusCode::kInvalidArgument) << "k " << k;
  }
  const Expected<NoiseModel> none = base.withRobustLoss(RobustLoss::none());
  ASSERT_TRUE(none.isOk());
  EXPECT_FALSE(none->isRobust());
  // A robust model can be made plain again.
  const NoiseModel huber = base.withRobustLoss(RobustLoss::huber(1.0)).value();
  EXPECT_FALSE(huber.withRobustLoss(RobustLoss::none()).value().isRobust());
}

}  // namespace
}  // namespace canopy
