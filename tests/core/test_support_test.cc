// The test helpers in tests/support/: numerical Jacobians on every supported input/output
// type against known derivatives, the failure report of jacobianNear, the deterministic
// generators and the data-path helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "tests/support/data_path.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::jacobianNear;
using test::kPi;
using test::numericalJacobian;
using test::numericalJacobianRidders;
using Vector4 = Eigen::Matrix<double, 4, 1>;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector9 = Eigen::Matrix<double, 9, 1>;

// ---- numerical Jacobians ----------------------------------------------------------------

TEST(NumericalJacobian, LinearMapIsExact) {
  std::mt19937 rng(7);
  const Eigen::MatrixXd A = test::randomMatrix(rng, 4, 6);
  const Vector6 x = test::randomVector<6>(rng);
  const auto f = [&](const Vector6& v) -> Vector4 { return A * v; };
  EXPECT_TRUE(jacobianNear(numericalJacobian<Vector4>(f, x), A, 1e-10));
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Vector4>(f, x), A, 1e-12));
  // Dynamic-size vectors in and out.
  const Eigen::VectorXd xd = x;
  const auto g = [&](const Eigen::VectorXd& v) -> Eigen::VectorXd { return A * v; };
  const Eigen::MatrixXd J = numericalJacobianRidders<Eigen::VectorXd>(g, xd);
  EXPECT_EQ(J.rows(), 4);
  EXPECT_EQ(J.cols(), 6);
  EXPECT_TRUE(jacobianNear(J, A, 1e-12));
}

TEST(NumericalJacobian, SmoothScalarFunctionsToHighAccuracy) {
  // y = (sin x₀·x₁, exp(x₁)/(1 + x₀²)): Ridders reaches ~1e-12, central ~1e-9.
  const auto f = [](const Eigen::Vector2d& x) -> Eigen::Vector2d {
    return {std::sin(x[0]) * x[1], std::exp(x[1]) / (1.0 + x[0] * x[0])};
  };
  const Eigen::Vector2d x(0.7, -0.3);
  Eigen::Matrix2d J;
  const double d = 1.0 + x[0] * x[0];
  J << std::cos(x[0]) * x[1], std::sin(x[0]),  //
      -2.0 * x[0] * std::exp(x[1]) / (d * d), std::exp(x[1]) / d;
  EXPECT_TRUE(jacobianNear(numericalJacobian<Eigen::Vector2d>(f, x), J, 1e-9));
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Eigen::Vector2d>(f, x), J, 1e-12));
}

TEST(NumericalJacobian, ManifoldIdentityIsIdentity) {
  std::mt19937 rng(7);
  const Rot3 R = test::randomRot3(rng);
  const Pose3 T = test::randomPose3(rng);
  const NavState s = test::randomNavState(rng);
  const ImuBias b = test::randomImuBias(rng);
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Rot3>([](const Rot3& x) { return x; }, R),
                           Eigen::Matrix3d::Identity(), 1e-12));
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Pose3>([](const Pose3& x) { return x; }, T),
                           Eigen::Matrix<double, 6, 6>::Identity(), 1e-12));
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<NavState>([](const NavState& x) { return x; }, s),
                           Eigen::Matrix<double, 9, 9>::Identity(), 1e-12));
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<ImuBias>([](const ImuBias& x) { return x; }, b),
                           Eigen::Matrix<double, 6, 6>::Identity(), 1e-12));
}

TEST(NumericalJacobian, KnownManifoldDerivatives) {
  std::mt19937 rng(7);
  // d(R⁻¹)/dR = -R (right perturbations on both sides), d(T⁻¹)/dT = -Ad(T).
  const Rot3 R = test::randomRot3(rng);
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Rot3>([](const Rot3& x) { return x.inverse(); }, R),
                           -R.matrix(), 1e-10));
  const Pose3 T = test::randomPose3(rng);
  EXPECT_TRUE(jacobianNear(
      numericalJacobianRidders<Pose3>([](const Pose3& x) { return x.inverse(); }, T),
      -T.adjoint(), 1e-9));
  // Mixed: a manifold input with a vector output (the rotation's first column), and a
  // vector input with a manifold output.
  const auto column = [](const Rot3& x) -> Eigen::Vector3d { return x.matrix().col(0); };
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Eigen::Vector3d>(column, R),
                           -R.matrix() * Rot3::hat(Eigen::Vector3d::UnitX()), 1e-10));
  const Eigen::Vector3d p = test::randomVector<3>(rng);
  const auto translate = [&](const Eigen::Vector3d& t) { return Pose3(R, t); };
  Eigen::Matrix<double, 6, 3> expected = Eigen::Matrix<double, 6, 3>::Zero();
  expected.bottomRows<3>() = R.matrix().transpose();
  EXPECT_TRUE(jacobianNear(numericalJacobianRidders<Pose3>(translate, p), expected, 1e-10));
  // NavState velocity in the world frame: d v_w / d δv = R.
  const NavState s = test::randomNavState(rng);
  Eigen::Matrix<double, 3, 9> dv = Eigen::Matrix<double, 3, 9>::Zero();
  dv.rightCols<3>() = s.attitude().matrix();
  EXPECT_TRUE(jacobianNear(
      numericalJacobianRidders<Eigen::Vector3d>([](const NavState& x) { return x.velocity(); }, s), dv,
      1e-10));
}

TEST(NumericalJacobian, CentralDifferenceStepIsRespected) {
  // For y = x³ the central difference is 3x² + h² exactly: the step is the one asked for.
  using Vector1 = Eigen::Matrix<double, 1, 1>;
  const auto cube = [](const Vector1& x) -> Vector1 { return x.array().cube().matrix(); };
  const Vector1 x = Vector1::Constant(2.0);
  const double central = numericalJacobian<Vector1>(cube, x, 1e-2)(0, 0);
  const double ridders = numericalJacobianRidders<Vector1>(cube, x)(0, 0);
  EXPECT_NEAR(central, 12.0 + 1e-4, 1e-10);
  EXPECT_NEAR(ridders, 12.0, 1e-11);
}

TEST(JacobianNear, ReportsDifferenceAndMatrices) {
  Eigen::Matrix2d a = Eigen::Matrix2d::Identity();
  Eigen::Matrix2d b = a;
  EXPECT_TRUE(jacobianNear(a, b, 0.0));
  b(1, 0) = 0.25;
  const ::testing::AssertionResult r = jacobianNear(a, b, 1e-3);
  EXPECT_FALSE(r);
  const std::string msg = r.message();
  EXPECT_NE(msg.find("max |analytic - numeric| = 0.25"), std::string::npos) << msg;
  EXPECT_NE(msg.find("analytic:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("numeric:"), std::string::npos) << msg;
  EXPECT_TRUE(jacobianNear(a, b, 0.25));
  // Shapes and non-finite entries are failures, not crashes.
  EXPECT_FALSE(jacobianNear(Eigen::Matrix2d::Zero(), Eigen::Matrix3d::Zero(), 1.0));
  Eigen::Matrix2d nan = a;
  nan(0, 0) = std::nan("");
  EXPECT_FALSE(jacobianNear(nan, a, 1e9));
  EXPECT_TRUE(test::jacobianMatchesNumerical<Eigen::Vector3d>(
      Eigen::Matrix3d::Identity(), [](const Eigen::Vector3d& v) { return v; }, Eigen::Vector3d(1, 2, 3).eval(),
      1e-12));
}

// ---- random generators ------------------------------------------------------------------

TEST(Random, DeterministicForASeed) {
  std::mt19937 a(7), b(7);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(test::randomRot3(a).matrix(), test::randomRot3(b).matrix());
    EXPECT_EQ(test::uniform01(a), test::uniform01(b));
  }
  std::mt19937 c(8);
  EXPECT_NE(test::uniform01(a), test::uniform01(c));
}

TEST(Random, DistributionsHaveTheirRanges) {
  std::mt19937 rng(7);
  double sum = 0.0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    const double u = test::uniform01(rng);
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    const double z = test::angleNearZero(rng);
    ASSERT_GE(z, 1e-9 * (1 - 1e-12));
    ASSERT_LE(z, 1e-6 * (1 + 1e-12));
    const double p = test::angleNearPi(rng);
    ASSERT_GE(kPi - p, 1e-9 * (1 - 1e-6));
    ASSERT_LE(kPi - p, 1e-6 * (1 + 1e-6));
    ASSERT_NEAR(test::randomUnitVector(rng).norm(), 1.0, 1e-15);
    ASSERT_LT(test::randomTangent<3>(rng, 0.5).norm(), 0.5);
  }
  EXPECT_NEAR(sum / n, 0.5, 0.03);
}

TEST(Random, RotationsAreRotations) {
  std::mt19937 rng(7);
  for (int i = 0; i < 50; ++i) {
    for (const Rot3& R : {test::randomRot3(rng), test::randomRot3NearIdentity(rng), test::randomRot3NearPi(rng),
                          test::randomRot3AtPi(rng)}) {
      const Eigen::Matrix3d& M = R.matrix();
      ASSERT_LE((M.transpose() * M - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-14);
      ASSERT_NEAR(M.determinant(), 1.0, 1e-14);
    }
    EXPECT_LE(test::randomRot3NearIdentity(rng).log().norm(), 1e-6 * (1 + 1e-9));
    EXPECT_GE(test::randomRot3NearPi(rng).log().norm(), kPi - 1e-6 * (1 + 1e-6));
    EXPECT_NEAR(test::randomRot3AtPi(rng).log().norm(), kPi, 1e-12);
    // The trace of an exact-π rotation is -1.
    EXPECT_NEAR(test::randomRot3AtPi(rng).matrix().trace(), -1.0, 1e-15);
  }
  // Uniform on SO(3): the mean of R is 0 (E[R] = 0 for the Haar measure).
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 4000; ++i) mean += test::randomRot3(rng).matrix() / 4000.0;
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 0.05);
}

TEST(Random, SpdMatricesAreSymmetricPositiveDefinite) {
  std::mt19937 rng(7);
  for (int n : {1, 3, 9, 15}) {
    const Eigen::MatrixXd S = test::randomSpd(rng, n, 0.5, 4.0);
    EXPECT_EQ(S, S.transpose());
    // Every Rayleigh quotient lies between the extreme eigenvalues.
    for (int trial = 0; trial < 50; ++trial) {
      const Eigen::VectorXd v = test::randomVectorX(rng, n);
      const double q = v.dot(S * v) / v.squaredNorm();
      EXPECT_GE(q, 0.5 * (1 - 1e-12));
      EXPECT_LE(q, 4.0 * (1 + 1e-12));
    }
    const Eigen::MatrixXd Q = test::randomOrthogonal(rng, n);
    EXPECT_LE((Q.transpose() * Q - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-14);
  }
}

// ---- data paths -------------------------------------------------------------------------

TEST(DataPath, JoinsRelativePathToDataDir) {
  const std::string dir = test::dataDir();
  EXPECT_FALSE(dir.empty());
  EXPECT_EQ(test::dataPath(""), dir);
  const std::string p = test::dataPath("euroc/MH_01/imu.csv");
  EXPECT_EQ(p.rfind(dir, 0), 0u);  // starts with the folder
  EXPECT_EQ(p, dir + (dir.back() == '/' ? "" : "/") + "euroc/MH_01/imu.csv");
  EXPECT_NE(p.find("/euroc/MH_01/imu.csv"), std::string::npos);
  EXPECT_EQ(p.find("//euroc"), std::string::npos);
  EXPECT_FALSE(test::dataExists("no/such/file/anywhere.csv"));
}

void skipUnlessPresent(const std::string& relative, bool* continued) {
  CANOPY_SKIP_IF_NO_DATA(relative);
  *continued = true;
}

TEST(DataPath, SkipMacroContinuesWhenDataIsPresent) {
  // Uses the data folder itself; on a machine without it this test skips, as it should.
  CANOPY_SKIP_IF_NO_DATA("");
  bool continued = false;
  skipUnlessPresent("", &continued);
  EXPECT_TRUE(continued);
  EXPECT_FALSE(::testing::Test::IsSkipped());
}

}  // namespace
}  // namespace canopy
