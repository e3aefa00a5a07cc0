// Nonlinear factors: PriorFactor<T>, BetweenFactor<T>, VectorPriorFactor, VectorBetweenFactor
// and the FixedSizeFactor helper behind them.
//
// Every linearization is checked against an independent residual written here from the
// headers' formulas: A_i equals the numerical Jacobian (right perturbation of key i through
// Values::boxplusInPlace) of the whitened residual R·r, b = -R·r, error = ½‖R·r‖², with a
// full (dense) Gaussian noise model; robust models scale A and b by √w(‖R·r‖) and give
// error ρ(‖R·r‖). Failures: missing key, wrong type, non-finite input.
#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include "core/common/check.h"
#include "core/graph/between_factor.h"
#include "core/graph/fixed_size_factor.h"
#include "core/graph/prior_factor.h"
#include "core/graph/vector_factors.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::jacobianNear;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector9 = Eigen::Matrix<double, 9, 1>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The *unwhitened* residual of a factor as a function of all values.
using ResidualFn = std::function<Eigen::VectorXd(const Values&)>;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

NoiseModel denseNoise(std::mt19937& rng, int dim) {
  return NoiseModel::fromInformation(test::randomSpd(rng, dim, 0.2, 5.0)).value();
}

Values perturbed(const Values& values, Key key, const Eigen::VectorXd& delta) {
  Values out = values;
  EXPECT_TRUE(out.boxplusInPlace(key, delta.data()).isOk());
  return out;
}

// The core check of this file (see the top comment).
void expectLinearizationMatches(const NonlinearFactor& factor, const Values& values,
                                const ResidualFn& residual, double jac_tol = 1e-8) {
  JacobianFactor jf;
  const Status st = factor.linearize(values, &jf);
  ASSERT_TRUE(st.isOk()) << st.toString();
  const NoiseModel& noise = factor.noiseModel();
  const Eigen::MatrixXd R = noise.sqrtInformation();
  const Eigen::VectorXd rw = R * residual(values);
  ASSERT_EQ(rw.size(), factor.residualDim());
  const double e = rw.norm();
  const double scale = noise.isRobust() ? std::sqrt(noise.robustLoss().weight(e)) : 1.0;

  ASSERT_EQ(jf.keys(), factor.keys());
  ASSERT_EQ(jf.rows(), factor.residualDim());
  const double b_tol = 1e-11 * std::max(1.0, rw.cwiseAbs().maxCoeff());
  EXPECT_TRUE(jacobianNear(jf.b(), -scale * rw, b_tol)) << "b = -√w·R·r";

  for (int i = 0; i < jf.numKeys(); ++i) {
    const Key key = factor.keys()[i];
    ASSERT_EQ(jf.dim(i), values.dim(key)) << key;
    const auto whitened = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      return R * residual(perturbed(values, key, d));
    };
    const Eigen::MatrixXd num = test::numericalJacobianRidders<Eigen::VectorXd>(
        whitened, Eigen::VectorXd::Zero(values.dim(key)).eval(), 1e-3);
    EXPECT_TRUE(jacobianNear(jf.A(i), scale * num, jac_tol * std::max(1.0, num.cwiseAbs().maxCoeff())))
        << "A(" << i << ") for key " << key;
  }

  double error = -1.0;
  const Status est = factor.error(values, &error);
  ASSERT_TRUE(est.isOk()) << est.toString();
  const double expected = noise.isRobust() ? noise.robustLoss().loss(e) : 0.5 * e * e;
  EXPECT_NEAR(error, expected, 1e-12 * std::max(1.0, expected));
  EXPECT_GE(error, 0.0);
  // The linear factor at δ = 0 has the same error when not robust (½‖b‖²).
  if (!noise.isRobust()) {
    EXPECT_NEAR(jf.error(VectorValues()), error, 1e-12 * std::max(1.0, error));
  }
}

void expectStatus(const NonlinearFactor& factor, const Values& values, StatusCode code,
                  const std::string& mention) {
  JacobianFactor jf;
  const Status lin = factor.linearize(values, &jf);
  EXPECT_EQ(lin.code(), code) << lin.toString();
  EXPECT_TRUE(contains(lin.message(), mention)) << lin.message();
  double error = 0.0;
  const Status err = factor.error(values, &error);
  EXPECT_EQ(err.code(), code) << err.toString();
  EXPECT_TRUE(contains(err.message(), mention)) << err.message();
}

void expectZeroResidual(const NonlinearFactor& factor, const Values& values) {
  JacobianFactor jf;
  ASSERT_TRUE(factor.linearize(values, &jf).isOk());
  EXPECT_LE(jf.b().cwiseAbs().maxCoeff(), 1e-12);
  double error = 1.0;
  ASSERT_TRUE(factor.error(values, &error).isOk());
  EXPECT_LE(error, 1e-24);
}

// ---- independent residuals, from the headers' formulas ----------------------------------

Eigen::VectorXd poseLog(const Pose3& T) { return T.log(); }

ResidualFn posePrior(Key k, const Pose3& prior) {
  return [=](const Values& v) -> Eigen::VectorXd { return poseLog(prior.inverse() * v.at<Pose3>(k)); };
}
ResidualFn rotPrior(Key k, const Rot3& prior) {
  return [=](const Values& v) -> Eigen::VectorXd { return (prior.inverse() * v.at<Rot3>(k)).log(); };
}
ResidualFn navPrior(Key k, const NavState& prior) {
  return [=](const Values& v) -> Eigen::VectorXd {
    const NavState& x = v.at<NavState>(k);
    const Eigen::Matrix3d Rt = prior.attitude().matrix().transpose();
    Vector9 r;
    r << (prior.attitude().inverse() * x.attitude()).log(), Rt * (x.position() - prior.position()),
        Rt * (x.velocity() - prior.velocity());
    return r;
  };
}
ResidualFn biasPrior(Key k, const ImuBias& prior) {
  return [=](const Values& v) -> Eigen::VectorXd {
    const ImuBias& x = v.at<ImuBias>(k);
    Vector6 r;
    r << x.acc - prior.acc, x.gyro - prior.gyro;
    return r;
  };
}
ResidualFn vec3Prior(Key k, const Eigen::Vector3d& prior) {
  return [=](const Values& v) -> Eigen::VectorXd { return v.at<Eigen::Vector3d>(k) - prior; };
}
ResidualFn poseBetween(Key a, Key b, const Pose3& z) {
  return [=](const Values& v) -> Eigen::VectorXd {
    return poseLog(z.inverse() * v.at<Pose3>(a).inverse() * v.at<Pose3>(b));
  };
}
ResidualFn rotBetween(Key a, Key b, const Rot3& z) {
  return [=](const Values& v) -> Eigen::VectorXd {
    return (z.inverse() * v.at<Rot3>(a).inverse() * v.at<Rot3>(b)).log();
  };
}
ResidualFn vec3Between(Key a, Key b, const Eigen::Vector3d& z) {
  return [=](const Values& v) -> Eigen::VectorXd {
    return (v.at<Eigen::Vector3d>(b) - v.at<Eigen::Vector3d>(a)) - z;
  };
}

// Offsets of moderate size, well inside every chart.
Vector6 poseOffset(std::mt19937& rng) {
  Vector6 d;
  d << test::randomTangent<3>(rng, 1.5), test::randomVector<3>(rng, 2.0);
  return d;
}

// ---- PriorFactor ------------------------------------------------------------------------

TEST(PriorFactor, Pose3LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const Pose3 prior = test::randomPose3(rng);
    const PriorFactor<Pose3> f(X(1), prior, denseNoise(rng, 6));
    EXPECT_EQ(f.keys(), std::vector<Key>{X(1)});
    EXPECT_EQ(f.residualDim(), 6);
    EXPECT_TRUE(f.prior().isApprox(prior, 0.0));
    Values values;
    ASSERT_TRUE(values.insert(X(1), prior.boxplus(poseOffset(rng))).isOk());
    expectLinearizationMatches(f, values, posePrior(X(1), prior));
  }
}

TEST(PriorFactor, Rot3LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const Rot3 prior = test::randomRot3(rng);
    const PriorFactor<Rot3> f(Key('r', 2), prior, denseNoise(rng, 3));
    Values values;
    ASSERT_TRUE(values.insert(Key('r', 2), prior.boxplus(test::randomTangent<3>(rng, 2.0))).isOk());
    expectLinearizationMatches(f, values, rotPrior(Key('r', 2), prior));
  }
}

TEST(PriorFactor, NavStateLinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const NavState prior = test::randomNavState(rng);
    const PriorFactor<NavState> f(Key('n', 0), prior, denseNoise(rng, 9));
    Vector9 d;
    d << test::randomTangent<3>(rng, 1.5), test::randomVector<3>(rng, 2.0), test::randomVector<3>(rng, 1.0);
    Values values;
    ASSERT_TRUE(values.insert(Key('n', 0), prior.boxplus(d)).isOk());
    expectLinearizationMatches(f, values, navPrior(Key('n', 0), prior));
  }
}

TEST(PriorFactor, ImuBiasLinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const ImuBias prior = test::randomImuBias(rng);
    const PriorFactor<ImuBias> f(B(0), prior, denseNoise(rng, 6));
    Values values;
    ASSERT_TRUE(values.insert(B(0), test::randomImuBias(rng)).isOk());
    expectLinearizationMatches(f, values, biasPrior(B(0), prior));
  }
}

TEST(PriorFactor, Vector3LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector3d prior = test::randomVector<3>(rng, 3.0);
    const PriorFactor<Eigen::Vector3d> f(V(0), prior, denseNoise(rng, 3));
    Values values;
    ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d(test::randomVector<3>(rng, 3.0))).isOk());
    expectLinearizationMatches(f, values, vec3Prior(V(0), prior));
  }
}

TEST(PriorFactor, ZeroResidualAtPrior) {
  std::mt19937 rng(7);
  const Pose3 T = test::randomPose3(rng);
  const Rot3 R = test::randomRot3(rng);
  const NavState s = test::randomNavState(rng);
  const ImuBias b = test::randomImuBias(rng);
  const Eigen::Vector3d v = test::randomVector<3>(rng);
  Values values;
  ASSERT_TRUE(values.insert(X(0), T).isOk());
  ASSERT_TRUE(values.insert(Key('r', 0), R).isOk());
  ASSERT_TRUE(values.insert(Key('n', 0), s).isOk());
  ASSERT_TRUE(values.insert(B(0), b).isOk());
  ASSERT_TRUE(values.insert(V(0), v).isOk());
  expectZeroResidual(PriorFactor<Pose3>(X(0), T, denseNoise(rng, 6)), values);
  expectZeroResidual(PriorFactor<Rot3>(Key('r', 0), R, denseNoise(rng, 3)), values);
  expectZeroResidual(PriorFactor<NavState>(Key('n', 0), s, denseNoise(rng, 9)), values);
  expectZeroResidual(PriorFactor<ImuBias>(B(0), b, denseNoise(rng, 6)), values);
  expectZeroResidual(PriorFactor<Eigen::Vector3d>(V(0), v, denseNoise(rng, 3)), values);
  // At the prior the Jacobian of a prior is the square-root information itself.
  const NoiseModel noise = denseNoise(rng, 6);
  const PriorFactor<Pose3> f(X(0), T, noise);
  JacobianFactor jf;
  ASSERT_TRUE(f.linearize(values, &jf).isOk());
  EXPECT_TRUE(jacobianNear(jf.A(0), noise.sqrtInformation(), 1e-12));
}

TEST(PriorFactor, EvaluateIsUnwhitened) {
  std::mt19937 rng(7);
  const Pose3 prior = test::randomPose3(rng);
  const PriorFactor<Pose3> f(X(0), prior, NoiseModel::isotropic(6, 0.01).value());
  const Pose3 x = prior.boxplus(poseOffset(rng));
  PriorFactor<Pose3>::Residual r;
  PriorFactor<Pose3>::Jac J;
  ASSERT_TRUE(f.evaluate(x, &r, &J));
  EXPECT_TRUE(jacobianNear(r, x.boxminus(prior), 1e-14));
  EXPECT_TRUE(jacobianNear(J, Pose3::rightJacobianInverse(r), 1e-14));
  ASSERT_TRUE(f.evaluate(x, &r, nullptr));  // the Jacobian is optional
}

// ---- BetweenFactor ----------------------------------------------------------------------

TEST(BetweenFactor, Pose3LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const Pose3 a = test::randomPose3(rng);
    const Pose3 b = a * Pose3::exp(poseOffset(rng));
    // The measurement is off the true relative pose by a moderate error.
    const Pose3 z = (a.inverse() * b).boxplus(0.3 * poseOffset(rng));
    const BetweenFactor<Pose3> f(X(1), X(2), z, denseNoise(rng, 6));
    EXPECT_EQ(f.keys(), (std::vector<Key>{X(1), X(2)}));
    EXPECT_TRUE(f.measured().isApprox(z, 0.0));
    Values values;
    ASSERT_TRUE(values.insert(X(1), a).isOk());
    ASSERT_TRUE(values.insert(X(2), b).isOk());
    expectLinearizationMatches(f, values, poseBetween(X(1), X(2), z));
  }
}

TEST(BetweenFactor, Rot3LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const Rot3 a = test::randomRot3(rng);
    const Rot3 b = test::randomRot3(rng);
    const Rot3 z = (a.inverse() * b).boxplus(test::randomTangent<3>(rng, 1.0));
    const BetweenFactor<Rot3> f(Key('r', 1), Key('r', 2), z, denseNoise(rng, 3));
    Values values;
    ASSERT_TRUE(values.insert(Key('r', 1), a).isOk());
    ASSERT_TRUE(values.insert(Key('r', 2), b).isOk());
    expectLinearizationMatches(f, values, rotBetween(Key('r', 1), Key('r', 2), z));
  }
}

TEST(BetweenFactor, Vector3LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector3d z = test::randomVector<3>(rng, 2.0);
    const BetweenFactor<Eigen::Vector3d> f(V(1), V(2), z, denseNoise(rng, 3));
    Values values;
    ASSERT_TRUE(values.insert(V(1), Eigen::Vector3d(test::randomVector<3>(rng, 3.0))).isOk());
    ASSERT_TRUE(values.insert(V(2), Eigen::Vector3d(test::randomVector<3>(rng, 3.0))).isOk());
    expectLinearizationMatches(f, values, vec3Between(V(1), V(2), z));
  }
}

TEST(BetweenFactor, ZeroResidualAtTrueRelativeValue) {
  std::mt19937 rng(7);
  const Pose3 a = test::randomPose3(rng), b = test::randomPose3(rng);
  const Rot3 ra = test::randomRot3(rng), rb = test::randomRot3(rng);
  const Eigen::Vector3d va = test::randomVector<3>(rng), vb = test::randomVector<3>(rng);
  Values values;
  ASSERT_TRUE(values.insert(X(1), a).isOk());
  ASSERT_TRUE(values.insert(X(2), b).isOk());
  ASSERT_TRUE(values.insert(Key('r', 1), ra).isOk());
  ASSERT_TRUE(values.insert(Key('r', 2), rb).isOk());
  ASSERT_TRUE(values.insert(V(1), va).isOk());
  ASSERT_TRUE(values.insert(V(2), vb).isOk());
  expectZeroResidual(BetweenFactor<Pose3>(X(1), X(2), a.inverse() * b, denseNoise(rng, 6)), values);
  expectZeroResidual(BetweenFactor<Rot3>(Key('r', 1), Key('r', 2), ra.inverse() * rb, denseNoise(rng, 3)),
                     values);
  expectZeroResidual(BetweenFactor<Eigen::Vector3d>(V(1), V(2), Eigen::Vector3d(vb - va), denseNoise(rng, 3)),
                     values);
  // And the Jacobians there too (Jr⁻¹(0) = I).
  expectLinearizationMatches(BetweenFactor<Pose3>(X(1), X(2), a.inverse() * b, denseNoise(rng, 6)), values,
                             poseBetween(X(1), X(2), a.inverse() * b));
}

TEST(BetweenFactor, SameKeyOrderMatters) {
  // Swapping a and b measures the inverse: r(b, a; z⁻¹) ~ -Ad·r(a, b; z), and in particular
  // both vanish together.
  std::mt19937 rng(7);
  const Pose3 a = test::randomPose3(rng), b = test::randomPose3(rng);
  Values values;
  ASSERT_TRUE(values.insert(X(1), a).isOk());
  ASSERT_TRUE(values.insert(X(2), b).isOk());
  expectZeroResidual(BetweenFactor<Pose3>(X(2), X(1), b.inverse() * a, NoiseModel::unit(6)), values);
  double error = 0.0;
  ASSERT_TRUE(BetweenFactor<Pose3>(X(2), X(1), a.inverse() * b, NoiseModel::unit(6)).error(values, &error).isOk());
  EXPECT_GT(error, 1e-3);
}

// ---- vector factors ---------------------------------------------------------------------

TEST(VectorPriorFactor, LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int n : {1, 4, 10}) {
    const Eigen::VectorXd prior = test::randomVectorX(rng, n, 3.0);
    const VectorPriorFactor f(Key('w', 0), prior, denseNoise(rng, n));
    EXPECT_EQ(f.residualDim(), n);
    Values values;
    ASSERT_TRUE(values.insert(Key('w', 0), Eigen::VectorXd(test::randomVectorX(rng, n, 3.0))).isOk());
    expectLinearizationMatches(f, values, [&](const Values& v) -> Eigen::VectorXd {
      return v.at<Eigen::VectorXd>(Key('w', 0)) - prior;
    });
    Values at_prior;
    ASSERT_TRUE(at_prior.insert(Key('w', 0), prior).isOk());
    expectZeroResidual(f, at_prior);
  }
}

TEST(VectorBetweenFactor, LinearizationMatchesNumerical) {
  std::mt19937 rng(7);
  for (int n : {1, 3, 8}) {
    const Eigen::VectorXd z = test::randomVectorX(rng, n, 2.0);
    const VectorBetweenFactor f(Key('w', 1), Key('w', 2), z, denseNoise(rng, n));
    EXPECT_EQ(f.keys(), (std::vector<Key>{Key('w', 1), Key('w', 2)}));
    Values values;
    const Eigen::VectorXd a = test::randomVectorX(rng, n, 3.0);
    ASSERT_TRUE(values.insert(Key('w', 1), a).isOk());
    ASSERT_TRUE(values.insert(Key('w', 2), Eigen::VectorXd(test::randomVectorX(rng, n, 3.0))).isOk());
    expectLinearizationMatches(f, values, [&](const Values& v) -> Eigen::VectorXd {
      return (v.at<Eigen::VectorXd>(Key('w', 2)) - v.at<Eigen::VectorXd>(Key('w', 1))) - z;
    });
    Values exact;
    ASSERT_TRUE(exact.insert(Key('w', 1), a).isOk());
    ASSERT_TRUE(exact.insert(Key('w', 2), Eigen::VectorXd(a + z)).isOk());
    expectZeroResidual(f, exact);
  }
}

TEST(VectorFactors, WrongSizeVectorIsAnError) {
  const VectorPriorFactor prior(Key('w', 0), Eigen::VectorXd::Zero(3), NoiseModel::unit(3));
  const VectorBetweenFactor between(Key('w', 0), Key('w', 1), Eigen::VectorXd::Zero(3),
                                    NoiseModel::unit(3));
  Values values;
  ASSERT_TRUE(values.insert(Key('w', 0), Eigen::VectorXd(Eigen::VectorXd::Zero(4))).isOk());
  ASSERT_TRUE(values.insert(Key('w', 1), Eigen::VectorXd(Eigen::VectorXd::Zero(3))).isOk());
  expectStatus(prior, values, StatusCode::kInvalidArgument, "w0");
  expectStatus(between, values, StatusCode::kInvalidArgument, "w0");
}

// A noise model that does not fit the residual is an input error, not an abort: the factor
// reports it from every evaluation (and Isam2 refuses it when it is added).
TEST(VectorFactors, NoiseDimensionMismatchIsAStatus) {
  Values values;
  ASSERT_TRUE(values.insert(Key('w', 0), Eigen::VectorXd(Eigen::VectorXd::Zero(3))).isOk());
  ASSERT_TRUE(values.insert(Key('w', 1), Eigen::VectorXd(Eigen::VectorXd::Zero(3))).isOk());
  const VectorPriorFactor prior(Key('w', 0), Eigen::VectorXd::Zero(3), NoiseModel::unit(2));
  const VectorBetweenFactor between(Key('w', 0), Key('w', 1), Eigen::VectorXd::Zero(3),
                                    NoiseModel::unit(4));
  EXPECT_EQ(prior.construction().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(between.construction().code(), StatusCode::kInvalidArgument);
  expectStatus(prior, values, StatusCode::kInvalidArgument, "w0");
  expectStatus(between, values, StatusCode::kInvalidArgument, "w1");
}

// ---- robust factors ---------------------------------------------------------------------

TEST(RobustFactor, ErrorIsLossAndLinearizationIsReweighted) {
  std::mt19937 rng(7);
  const Pose3 prior = test::randomPose3(rng);
  const NoiseModel base = denseNoise(rng, 6);
  Values values;
  ASSERT_TRUE(values.insert(X(0), prior.boxplus(poseOffset(rng))).isOk());
  const double e = (base.sqrtInformation() * posePrior(X(0), prior)(values)).norm();
  ASSERT_GT(e, 0.1);
  // Thresholds below e (outlier regime) and above it (quadratic regime).
  for (double k_over_e : {0.2, 0.7, 1.5}) {
    const double k = k_over_e * e;
    for (const RobustLoss& loss : {RobustLoss::huber(k), RobustLoss::cauchy(k), RobustLoss::tukey(k),
                                   RobustLoss::dcs(k * k)}) {
      const PriorFactor<Pose3> f(X(0), prior, base.withRobustLoss(loss).value());
      expectLinearizationMatches(f, values, posePrior(X(0), prior));
    }
  }
}

TEST(RobustFactor, BetweenAndVectorFactorsAreReweighted) {
  std::mt19937 rng(7);
  const Pose3 a = test::randomPose3(rng), b = test::randomPose3(rng);
  const Pose3 z = (a.inverse() * b).boxplus(poseOffset(rng));
  Values values;
  ASSERT_TRUE(values.insert(X(1), a).isOk());
  ASSERT_TRUE(values.insert(X(2), b).isOk());
  const NoiseModel huber = denseNoise(rng, 6).withRobustLoss(RobustLoss::huber(0.5)).value();
  expectLinearizationMatches(BetweenFactor<Pose3>(X(1), X(2), z, huber), values, poseBetween(X(1), X(2), z));

  const Eigen::VectorXd prior = test::randomVectorX(rng, 4, 5.0);
  ASSERT_TRUE(values.insert(Key('w', 0), Eigen::VectorXd(Eigen::VectorXd::Zero(4))).isOk());
  ASSERT_TRUE(values.insert(Key('w', 1), Eigen::VectorXd(Eigen::VectorXd::Ones(4))).isOk());
  const NoiseModel cauchy = denseNoise(rng, 4).withRobustLoss(RobustLoss::cauchy(0.3)).value();
  expectLinearizationMatches(VectorPriorFactor(Key('w', 0), prior, cauchy), values,
                             [&](const Values& v) -> Eigen::VectorXd {
                               return v.at<Eigen::VectorXd>(Key('w', 0)) - prior;
                             });
  expectLinearizationMatches(VectorBetweenFactor(Key('w', 0), Key('w', 1), prior, cauchy), values,
                             [&](const Values& v) -> Eigen::VectorXd {
                               return (v.at<Eigen::VectorXd>(Key('w', 1)) - v.at<Eigen::VectorXd>(Key('w', 0))) -
                                      prior;
                             });
}

// ---- failures ---------------------------------------------------------------------------

TEST(FactorErrors, MissingKeyIsNotFound) {
  Values values;
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  expectStatus(PriorFactor<Pose3>(X(7), Pose3(), NoiseModel::unit(6)), values, StatusCode::kNotFound, "x7");
  expectStatus(BetweenFactor<Pose3>(X(1), X(8), Pose3(), NoiseModel::unit(6)), values,
               StatusCode::kNotFound, "x8");
  expectStatus(BetweenFactor<Pose3>(X(9), X(1), Pose3(), NoiseModel::unit(6)), values,
               StatusCode::kNotFound, "x9");
  expectStatus(PriorFactor<NavState>(Key('n', 3), NavState(), NoiseModel::unit(9)), values,
               StatusCode::kNotFound, "n3");
  expectStatus(VectorPriorFactor(Key('w', 4), Eigen::VectorXd::Zero(2), NoiseModel::unit(2)), values,
               StatusCode::kNotFound, "w4");
  expectStatus(VectorBetweenFactor(X(1), Key('w', 5), Eigen::VectorXd::Zero(2), NoiseModel::unit(2)),
               values, StatusCode::kWrongType, "x1");  // the first key is looked up first
}

TEST(FactorErrors, WrongTypeIsWrongType) {
  Values values;
  ASSERT_TRUE(values.insert(X(1), Rot3()).isOk());
  ASSERT_TRUE(values.insert(X(2), Pose3()).isOk());
  ASSERT_TRUE(values.insert(V(1), Eigen::Vector3d(Eigen::Vector3d::Zero())).isOk());
  expectStatus(PriorFactor<Pose3>(X(1), Pose3(), NoiseModel::unit(6)), values, StatusCode::kWrongType,
               "x1");
  expectStatus(BetweenFactor<Pose3>(X(2), X(1), Pose3(), NoiseModel::unit(6)), values,
               StatusCode::kWrongType, "Rot3");
  expectStatus(PriorFactor<ImuBias>(V(1), ImuBias(), NoiseModel::unit(6)), values,
               StatusCode::kWrongType, "v1");
  expectStatus(VectorPriorFactor(V(1), Eigen::VectorXd::Zero(3), NoiseModel::unit(3)), values,
               StatusCode::kWrongType, "v1");
}

TEST(FactorErrors, NonFiniteMeasurementIsNonFinite) {
  Values values;
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  ASSERT_TRUE(values.insert(X(2), Pose3()).isOk());
  ASSERT_TRUE(values.insert(Key('r', 1), Rot3()).isOk());
  ASSERT_TRUE(values.insert(Key('r', 2), Rot3()).isOk());
  ASSERT_TRUE(values.insert(Key('n', 1), NavState()).isOk());
  ASSERT_TRUE(values.insert(B(1), ImuBias()).isOk());
  ASSERT_TRUE(values.insert(V(1), Eigen::Vector3d(Eigen::Vector3d::Zero())).isOk());
  ASSERT_TRUE(values.insert(V(2), Eigen::Vector3d(Eigen::Vector3d::Zero())).isOk());
  ASSERT_TRUE(values.insert(Key('w', 1), Eigen::VectorXd(Eigen::VectorXd::Zero(2))).isOk());
  ASSERT_TRUE(values.insert(Key('w', 2), Eigen::VectorXd(Eigen::VectorXd::Zero(2))).isOk());
  const Eigen::Vector3d nan3(0.0, kNaN, 0.0);
  const Pose3 nan_pose(Rot3(), nan3);
  Eigen::Matrix3d nan_rot = Eigen::Matrix3d::Identity();
  nan_rot(0, 1) = kNaN;
  const Eigen::Vector2d nan2(kNaN, 1.0);

  expectStatus(PriorFactor<Pose3>(X(1), nan_pose, NoiseModel::unit(6)), values, StatusCode::kNonFinite, "x1");
  expectStatus(PriorFactor<Rot3>(Key('r', 1), Rot3(nan_rot), NoiseModel::unit(3)), values,
               StatusCode::kNonFinite, "r1");
  expectStatus(PriorFactor<NavState>(Key('n', 1), NavState(Rot3(), Eigen::Vector3d::Zero(), nan3),
                                     NoiseModel::unit(9)),
               values, StatusCode::kNonFinite, "n1");
  expectStatus(PriorFactor<ImuBias>(B(1), ImuBias(nan3, Eigen::Vector3d::Zero()), NoiseModel::unit(6)), values,
               StatusCode::kNonFinite, "b1");
  expectStatus(PriorFactor<Eigen::Vector3d>(V(1), nan3, NoiseModel::unit(3)), values, StatusCode::kNonFinite,
               "v1");
  expectStatus(BetweenFactor<Pose3>(X(1), X(2), nan_pose, NoiseModel::unit(6)), values,
               StatusCode::kNonFinite, "x1");
  expectStatus(BetweenFactor<Rot3>(Key('r', 1), Key('r', 2), Rot3(nan_rot), NoiseModel::unit(3)), values,
               StatusCode::kNonFinite, "r1");
  expectStatus(BetweenFactor<Eigen::Vector3d>(V(1), V(2), nan3, NoiseModel::unit(3)), values,
               StatusCode::kNonFinite, "v1");
  expectStatus(VectorPriorFactor(Key('w', 1), nan2, NoiseModel::unit(2)), values, StatusCode::kNonFinite,
               "w1");
  expectStatus(VectorBetweenFactor(Key('w', 1), Key('w', 2), nan2, NoiseModel::unit(2)), values,
               StatusCode::kNonFinite, "w1");
}

TEST(FactorErrors, NonFiniteValueIsNonFinite) {
  Values values;
  ASSERT_TRUE(values.insert(X(1), Pose3(Rot3(), Eigen::Vector3d(kNaN, 0, 0))).isOk());
  ASSERT_TRUE(values.insert(Key('w', 1), Eigen::VectorXd(Eigen::VectorXd::Constant(2, kNaN))).isOk());
  expectStatus(PriorFactor<Pose3>(X(1), Pose3(), NoiseModel::unit(6)), values, StatusCode::kNonFinite, "x1");
  expectStatus(VectorPriorFactor(Key('w', 1), Eigen::VectorXd::Zero(2), NoiseModel::unit(2)), values,
               StatusCode::kNonFinite, "w1");
}

// ---- FixedSizeFactor with mixed types -------------------------------------------------

// A landmark p_w seen in the body frame of pose T_w_b: r = T_w_b⁻¹·p_w - z (dim 3), on a
// Pose3 and a Vector3, to check the helper's column layout with keys of different types.
class PointInBodyFactor : public FixedSizeFactor<PointInBodyFactor, 3, Pose3, Eigen::Vector3d> {
 public:
  PointInBodyFactor(Key pose, Key point, const Eigen::Vector3d& z, NoiseModel noise)
      : FixedSizeFactor({pose, point}, std::move(noise)), z_(z) {}
  bool evaluate(const Pose3& T_w_b, const Eigen::Vector3d& p_w, Residual* r,
                Jacobian<Pose3>* d_r_d_T, Jacobian<Eigen::Vector3d>* d_r_d_p) const {
    *r = T_w_b.transformTo(p_w, d_r_d_T, d_r_d_p) - z_;
    return true;
  }

 private:
  Eigen::Vector3d z_;
};

// Undefined everywhere: contributes nothing.
class UndefinedFactor : public FixedSizeFactor<UndefinedFactor, 2, Eigen::Vector3d> {
 public:
  UndefinedFactor(Key k, NoiseModel noise) : FixedSizeFactor({k}, std::move(noise)) {}
  bool evaluate(const Eigen::Vector3d&, Residual* r, Jacobian<Eigen::Vector3d>*) const {
    r->setConstant(kNaN);  // must be ignored
    return false;
  }
};

TEST(FixedSizeFactor, MixedTypesLinearizeIntoTheRightColumns) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 10; ++trial) {
    const Pose3 T = test::randomPose3(rng);
    const Eigen::Vector3d p = test::randomVector<3>(rng, 5.0);
    const Eigen::Vector3d z = test::randomVector<3>(rng, 5.0);
    const PointInBodyFactor f(X(0), L(3), z, denseNoise(rng, 3));
    Values values;
    ASSERT_TRUE(values.insert(X(0), T).isOk());
    ASSERT_TRUE(values.insert(L(3), p).isOk());
    expectLinearizationMatches(f, values, [&](const Values& v) -> Eigen::VectorXd {
      return v.at<Pose3>(X(0)).inverse() * v.at<Eigen::Vector3d>(L(3)) - z;
    });
    JacobianFactor jf;
    ASSERT_TRUE(f.linearize(values, &jf).isOk());
    EXPECT_EQ(jf.dim(0), 6);
    EXPECT_EQ(jf.dim(1), 3);
    EXPECT_EQ(jf.offset(1), 6);
    EXPECT_EQ(jf.cols(), 9);
    // Re-linearizing into the same factor (storage reused) gives the same result.
    const Eigen::MatrixXd first = jf.matrix();
    ASSERT_TRUE(f.linearize(values, &jf).isOk());
    EXPECT_EQ(jf.matrix(), first);
  }
}

TEST(FixedSizeFactor, UndefinedResidualContributesNothing) {
  Values values;
  ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d(1, 2, 3)).isOk());
  const UndefinedFactor f(V(0), NoiseModel::unit(2));
  double error = -1.0;
  ASSERT_TRUE(f.error(values, &error).isOk());
  EXPECT_EQ(error, 0.0);
  JacobianFactor jf;
  ASSERT_TRUE(f.linearize(values, &jf).isOk());
  EXPECT_EQ(jf.rows(), 2);
  EXPECT_EQ(jf.cols(), 3);
  EXPECT_TRUE(jf.matrix().isZero(0.0));
}

TEST(FixedSizeFactor, NoiseDimensionMismatchIsAStatus) {
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  const PriorFactor<Pose3> prior(X(0), Pose3(), NoiseModel::unit(3));
  EXPECT_EQ(prior.construction().code(), StatusCode::kInvalidArgument);
  double e = 0.0;
  EXPECT_EQ(prior.error(values, &e).code(), StatusCode::kInvalidArgument);
  JacobianFactor jf;
  EXPECT_EQ(prior.linearize(values, &jf).code(), StatusCode::kInvalidArgument);
  const BetweenFactor<Rot3> between(X(0), X(1), Rot3(), NoiseModel::unit(6));
  EXPECT_FALSE(between.construction().isOk());
  EXPECT_NE(between.construction().message().find("dimension 6"), std::string::npos);
}

}  // namespace
}  // namespace canopy
