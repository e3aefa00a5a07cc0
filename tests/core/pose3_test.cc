// Pose3: exp/log, the ⊞/⊟ chart, 4x4 matrices, group operations, the adjoint and every
// analytic Jacobian (point transforms, between, the SE(3) left/right Jacobians and their
// inverses, including the small-angle series of Q and its threshold at 1e-2).
#include "core/manifold/pose3.h"

#include <gtest/gtest.h>

#include <random>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "core/manifold/manifold_traits.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::jacobianNear;
using test::kPi;
using test::numericalJacobian;
using test::numericalJacobianRidders;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Matrix6 = Eigen::Matrix<double, 6, 6>;

constexpr int kSamples = 50;

::testing::AssertionResult poseNear(const Pose3& a, const Pose3& b, double tol) {
  const double dR = (a.rotation().matrix() - b.rotation().matrix()).cwiseAbs().maxCoeff();
  const double dt = (a.translation() - b.translation()).cwiseAbs().maxCoeff();
  if (dR <= tol && dt <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "poses differ (rotation " << dR << ", translation " << dt
                                       << ") > " << tol << "\n"
                                       << a.matrix() << "\nvs\n"
                                       << b.matrix();
}

::testing::AssertionResult vecNear(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                   double tol) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "sizes differ";
  const double d = (a - b).cwiseAbs().maxCoeff();
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "vectors differ by " << d << " > " << tol << ": ["
                                       << a.transpose() << "] vs [" << b.transpose() << "]";
}

Vector6 twist(const Eigen::Vector3d& omega, const Eigen::Vector3d& rho) {
  Vector6 xi;
  xi << omega, rho;
  return xi;
}

// The 4x4 twist matrix [hat(ω) ρ; 0 0] whose matrix exponential is Exp(ξ).
Eigen::Matrix4d twistMatrix(const Vector6& xi) {
  Eigen::Matrix4d X = Eigen::Matrix4d::Zero();
  X.topLeftCorner<3, 3>() = Rot3::hat(xi.head<3>());
  X.topRightCorner<3, 1>() = xi.tail<3>();
  return X;
}

// Twists with |ω| spread over [0, π) and near 0 / near π, translations up to 5.
std::vector<Vector6> sampleTwists(std::mt19937& rng) {
  std::vector<Vector6> out;
  for (int i = 0; i < kSamples; ++i) {
    out.push_back(twist(test::randomTangent<3>(rng, kPi - 1e-3), test::randomVector<3>(rng, 5.0)));
  }
  for (int i = 0; i < 10; ++i) {
    out.push_back(twist(test::randomRotationVector(rng, test::angleNearZero(rng)),
                        test::randomVector<3>(rng, 5.0)));
    out.push_back(twist(test::randomRotationVector(rng, test::angleNearPi(rng)),
                        test::randomVector<3>(rng, 5.0)));
  }
  out.push_back(Vector6::Zero());
  out.push_back(twist(Eigen::Vector3d::Zero(), Eigen::Vector3d(1.0, -2.0, 3.0)));
  return out;
}

std::vector<Pose3> samplePoses(std::mt19937& rng) {
  std::vector<Pose3> out;
  for (int i = 0; i < kSamples; ++i) out.push_back(test::randomPose3(rng));
  for (int i = 0; i < 10; ++i) {
    out.emplace_back(test::randomRot3NearIdentity(rng), test::randomVector<3>(rng, 5.0));
    out.emplace_back(test::randomRot3NearPi(rng), test::randomVector<3>(rng, 5.0));
    out.emplace_back(test::randomRot3AtPi(rng), test::randomVector<3>(rng, 5.0));
  }
  out.push_back(Pose3::identity());
  return out;
}

// ---- exp / log ---------------------------------------------------------------------------

TEST(Pose3, ExpLogRoundTrip) {
  std::mt19937 rng(7);
  for (const Vector6& xi : sampleTwists(rng)) {
    const double angle = xi.head<3>().norm();
    // Near π, Jl⁻¹(ω)·t amplifies the rounding of t by about 1/(π - θ) in ρ.
    const double tol = angle > kPi - 1e-3 ? 1e-12 / (kPi - angle) : 1e-12;
    EXPECT_TRUE(vecNear(Pose3::exp(xi).log(), xi, tol)) << "angle " << angle;
  }
}

TEST(Pose3, ExpOfLogIsIdentityMap) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    const Vector6 xi = T.log();
    ASSERT_TRUE(xi.allFinite());
    EXPECT_LE(xi.head<3>().norm(), kPi + 1e-12);
    EXPECT_TRUE(poseNear(Pose3::exp(xi), T, 1e-12)) << "angle " << xi.head<3>().norm();
  }
}

TEST(Pose3, ExpMatchesMatrixExponential) {
  std::mt19937 rng(7);
  for (const Vector6& xi : sampleTwists(rng)) {
    const Eigen::Matrix4d expected = twistMatrix(xi).exp();
    EXPECT_TRUE(poseNear(Pose3::exp(xi), Pose3::fromMatrix(expected), 1e-12))
        << "angle " << xi.head<3>().norm();
  }
}

TEST(Pose3, ExpOfPureTranslationAndPureRotation) {
  const Eigen::Vector3d rho(1.0, -2.0, 0.5);
  const Pose3 T = Pose3::exp(twist(Eigen::Vector3d::Zero(), rho));
  EXPECT_TRUE(poseNear(T, Pose3(Rot3::identity(), rho), 0.0));
  const Eigen::Vector3d omega(0.3, 0.2, -0.1);
  EXPECT_TRUE(poseNear(Pose3::exp(twist(omega, Eigen::Vector3d::Zero())),
                       Pose3(Rot3::exp(omega), Eigen::Vector3d::Zero()), 1e-15));
}

// ---- the ⊞ / ⊟ chart --------------------------------------------------------------------

TEST(Pose3, BoxplusZeroIsIdentity) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    EXPECT_TRUE(poseNear(T.boxplus(Vector6::Zero()), T, 1e-15));
  }
}

TEST(Pose3, BoxminusSelfIsZero) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    EXPECT_TRUE(vecNear(T.boxminus(T), Vector6::Zero(), 1e-13));
  }
}

TEST(Pose3, BoxplusOfBoxminusRecoversTarget) {
  std::mt19937 rng(7);
  const std::vector<Pose3> xs = samplePoses(rng);
  const std::vector<Pose3> ys = samplePoses(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    EXPECT_TRUE(poseNear(xs[i].boxplus(ys[i].boxminus(xs[i])), ys[i], 1e-11));
    const Pose3 near = xs[i] * Pose3(test::randomRot3NearIdentity(rng), test::randomVector<3>(rng, 1e-3));
    EXPECT_TRUE(poseNear(xs[i].boxplus(near.boxminus(xs[i])), near, 1e-13));
  }
}

TEST(Pose3, BoxminusOfBoxplusRecoversDelta) {
  std::mt19937 rng(7);
  const std::vector<Pose3> xs = samplePoses(rng);
  const std::vector<Vector6> deltas = sampleTwists(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const Vector6& d = deltas[i % deltas.size()];
    const double angle = d.head<3>().norm();
    const double tol = angle > kPi - 1e-3 ? 1e-11 / (kPi - angle) : 1e-11;
    EXPECT_TRUE(vecNear(xs[i].boxplus(d).boxminus(xs[i]), d, tol)) << "angle " << angle;
  }
}

TEST(Pose3, BoxplusIsRightMultiplication) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<Pose3>;
  static_assert(Traits::kDim == 6 && Pose3::kDim == 6);
  EXPECT_STREQ(Traits::name, "Pose3");
  for (int i = 0; i < 20; ++i) {
    const Pose3 T = test::randomPose3(rng), U = test::randomPose3(rng);
    const Vector6 d = twist(test::randomTangent<3>(rng, 2.0), test::randomVector<3>(rng, 2.0));
    EXPECT_TRUE(poseNear(T.boxplus(d), T * Pose3::exp(d), 1e-14));
    EXPECT_TRUE(poseNear(Traits::boxplus(T, d), T.boxplus(d), 0.0));
    EXPECT_TRUE(vecNear(Traits::boxminus(U, T), (T.inverse() * U).log(), 1e-13));
  }
}

// ---- matrices and group operations ------------------------------------------------------

TEST(Pose3, MatrixRoundTrip) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    const Eigen::Matrix4d M = T.matrix();
    EXPECT_EQ(Eigen::Matrix3d(M.block(0, 0, 3, 3)), T.rotation().matrix());
    EXPECT_EQ(Eigen::Vector3d(M.topRightCorner<3, 1>()), T.translation());
    EXPECT_EQ(Eigen::RowVector4d(M.row(3)), Eigen::RowVector4d(0, 0, 0, 1));
    EXPECT_TRUE(poseNear(Pose3::fromMatrix(M), T, 0.0));
    // The homogeneous matrix acts on points as the pose does.
    const Eigen::Vector3d p = test::randomVector<3>(rng, 3.0);
    EXPECT_TRUE(vecNear((M * p.homogeneous()).head<3>(), T * p, 1e-13));
  }
}

TEST(Pose3, InverseAndCompose) {
  std::mt19937 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const Pose3 a = test::randomPose3(rng), b = test::randomPose3(rng), c = test::randomPose3(rng);
    EXPECT_TRUE(poseNear(a * a.inverse(), Pose3::identity(), 1e-13));
    EXPECT_TRUE(poseNear(a.inverse() * a, Pose3::identity(), 1e-13));
    EXPECT_TRUE(poseNear((a * b) * c, a * (b * c), 1e-13));
    EXPECT_TRUE(poseNear((a * b).inverse(), b.inverse() * a.inverse(), 1e-13));
    EXPECT_TRUE(poseNear(a * b, Pose3::fromMatrix(a.matrix() * b.matrix()), 1e-13));
    EXPECT_TRUE(poseNear(a.inverse(), Pose3::fromMatrix(a.matrix().inverse()), 1e-13));
    const Eigen::Vector3d p = test::randomVector<3>(rng, 10.0);
    EXPECT_TRUE(vecNear(a * p, a.rotation().matrix() * p + a.translation(), 1e-14));
    EXPECT_TRUE(vecNear(a.inverse() * (a * p), p, 1e-13));
    EXPECT_TRUE(a.isApprox(a));
    EXPECT_FALSE(a.isApprox(a * Pose3(Rot3::identity(), Eigen::Vector3d(1e-6, 0, 0))));
  }
}

TEST(Pose3, ExpIsOneParameterGroup) {
  std::mt19937 rng(7);
  for (const Vector6& xi : sampleTwists(rng)) {
    EXPECT_TRUE(poseNear(Pose3::exp(0.25 * xi) * Pose3::exp(0.5 * xi), Pose3::exp(0.75 * xi), 1e-13));
    EXPECT_TRUE(poseNear(Pose3::exp(-xi), Pose3::exp(xi).inverse(), 1e-13));
  }
}

TEST(Pose3, AdjointConjugatesExp) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    const Vector6 xi = twist(test::randomTangent<3>(rng, 2.0), test::randomVector<3>(rng, 2.0));
    const Pose3 lhs = T * Pose3::exp(xi) * T.inverse();
    EXPECT_TRUE(poseNear(lhs, Pose3::exp(T.adjoint() * xi), 1e-12));
  }
}

TEST(Pose3, AdjointIsAHomomorphism) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const Pose3 a = test::randomPose3(rng), b = test::randomPose3(rng);
    EXPECT_TRUE(jacobianNear((a * b).adjoint(), a.adjoint() * b.adjoint(), 1e-12));
    EXPECT_TRUE(jacobianNear(a.inverse().adjoint(), Matrix6(a.adjoint().inverse()), 1e-12));
    EXPECT_TRUE(jacobianNear(Pose3::identity().adjoint(), Matrix6::Identity(), 0.0));
  }
}

// ---- point transforms and between -------------------------------------------------------

TEST(Pose3, TransformFromJacobians) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    const Eigen::Vector3d p = test::randomVector<3>(rng, 5.0);
    Eigen::Matrix<double, 3, 6> d_T;
    Eigen::Matrix3d d_p;
    const Eigen::Vector3d y = T.transformFrom(p, &d_T, &d_p);
    EXPECT_TRUE(vecNear(y, T * p, 1e-14));
    const Eigen::MatrixXd num_T = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Pose3& X) { return X.transformFrom(p, nullptr, nullptr); }, T);
    const Eigen::MatrixXd num_p = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Eigen::Vector3d& q) { return T.transformFrom(q, nullptr, nullptr); }, p);
    EXPECT_TRUE(jacobianNear(d_T, num_T, 1e-9));
    EXPECT_TRUE(jacobianNear(d_p, num_p, 1e-9));
  }
}

TEST(Pose3, TransformToJacobians) {
  std::mt19937 rng(7);
  for (const Pose3& T : samplePoses(rng)) {
    const Eigen::Vector3d p = test::randomVector<3>(rng, 5.0);
    Eigen::Matrix<double, 3, 6> d_T;
    Eigen::Matrix3d d_p;
    const Eigen::Vector3d y = T.transformTo(p, &d_T, &d_p);
    EXPECT_TRUE(vecNear(y, T.inverse() * p, 1e-13));
    EXPECT_TRUE(vecNear(T.transformFrom(y, nullptr, nullptr), p, 1e-13));
    const Eigen::MatrixXd num_T = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Pose3& X) { return X.transformTo(p, nullptr, nullptr); }, T);
    const Eigen::MatrixXd num_p = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Eigen::Vector3d& q) { return T.transformTo(q, nullptr, nullptr); }, p);
    EXPECT_TRUE(jacobianNear(d_T, num_T, 1e-9));
    EXPECT_TRUE(jacobianNear(d_p, num_p, 1e-9));
  }
}

TEST(Pose3, BetweenValueAndJacobians) {
  std::mt19937 rng(7);
  const std::vector<Pose3> as = samplePoses(rng);
  const std::vector<Pose3> bs = samplePoses(rng);
  for (std::size_t i = 0; i < as.size(); ++i) {
    const Pose3& a = as[i];
    const Pose3& b = bs[i];
    Matrix6 d_a, d_b;
    const Pose3 ab = Pose3::between(a, b, &d_a, &d_b);
    EXPECT_TRUE(poseNear(ab, a.inverse() * b, 1e-13));
    EXPECT_TRUE(poseNear(Pose3::between(a, b), ab, 0.0));
    const Eigen::MatrixXd num_a =
        numericalJacobianRidders<Pose3>([&](const Pose3& A) { return Pose3::between(A, b); }, a);
    const Eigen::MatrixXd num_b =
        numericalJacobianRidders<Pose3>([&](const Pose3& Bv) { return Pose3::between(a, Bv); }, b);
    EXPECT_TRUE(jacobianNear(d_a, num_a, 1e-8));
    EXPECT_TRUE(jacobianNear(d_b, num_b, 1e-8));
    // Either Jacobian alone.
    Matrix6 only_a, only_b;
    (void)Pose3::between(a, b, &only_a, nullptr);
    (void)Pose3::between(a, b, nullptr, &only_b);
    EXPECT_EQ(only_a, d_a);
    EXPECT_EQ(only_b, d_b);
  }
}

// ---- SE(3) Jacobians --------------------------------------------------------------------

// Twists for the Jacobians: random, plus rotation angles at the series threshold of Q
// (1e-2) on both sides, tiny angles, zero rotation, and angles approaching π.
std::vector<Vector6> jacobianTwists(std::mt19937& rng) {
  std::vector<Vector6> out;
  for (int i = 0; i < 30; ++i) {
    out.push_back(twist(test::randomTangent<3>(rng, kPi - 0.1), test::randomVector<3>(rng, 3.0)));
  }
  for (double angle : {0.0, 1e-9, 1e-7, 1e-5, 1e-3, 1e-2 * (1 - 1e-6), 1e-2, 1e-2 * (1 + 1e-6),
                       2e-2, 0.5, 2.0, 3.0}) {
    out.push_back(twist(test::randomRotationVector(rng, angle), test::randomVector<3>(rng, 3.0)));
  }
  return out;
}

TEST(Pose3, RightJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  for (const Vector6& xi : jacobianTwists(rng)) {
    const Pose3 T_inv = Pose3::exp(xi).inverse();
    // Exp(ξ + δ) ≈ Exp(ξ)·Exp(Jr δ).
    const auto f = [&](const Vector6& d) -> Vector6 { return (T_inv * Pose3::exp(xi + d)).log(); };
    const Eigen::MatrixXd num = numericalJacobianRidders<Vector6>(f, Vector6::Zero().eval());
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobian(xi), num, 1e-9))
        << "angle " << xi.head<3>().norm();
    // Through the manifold-valued helper: d Exp(ξ) / dξ = Jr(ξ).
    const Eigen::MatrixXd num_exp =
        numericalJacobian<Pose3>([](const Vector6& v) { return Pose3::exp(v); }, xi);
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobian(xi), num_exp, 1e-8));
  }
}

TEST(Pose3, LeftJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  for (const Vector6& xi : jacobianTwists(rng)) {
    const Pose3 T_inv = Pose3::exp(xi).inverse();
    // Exp(ξ + δ) ≈ Exp(Jl δ)·Exp(ξ).
    const auto f = [&](const Vector6& d) -> Vector6 { return (Pose3::exp(xi + d) * T_inv).log(); };
    const Eigen::MatrixXd num = numericalJacobianRidders<Vector6>(f, Vector6::Zero().eval());
    EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(xi), num, 1e-9))
        << "angle " << xi.head<3>().norm();
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobian(xi), Pose3::leftJacobian(-xi), 0.0));
    // Jl(ξ) = Ad(Exp(ξ))·Jr(ξ).
    EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(xi),
                             Pose3::exp(xi).adjoint() * Pose3::rightJacobian(xi), 1e-12));
    // Block structure in (ω, ρ) order: [Jl(ω) 0; Q Jl(ω)].
    const Matrix6 Jl = Pose3::leftJacobian(xi);
    const Eigen::Matrix3d J3 = Rot3::leftJacobian(xi.head<3>());
    EXPECT_TRUE(jacobianNear(Jl.topLeftCorner<3, 3>(), J3, 1e-15));
    EXPECT_TRUE(jacobianNear(Jl.bottomRightCorner<3, 3>(), J3, 1e-15));
    EXPECT_TRUE(jacobianNear(Jl.topRightCorner<3, 3>(), Eigen::Matrix3d::Zero(), 0.0));
  }
}

TEST(Pose3, InverseJacobiansMatchNumerical) {
  std::mt19937 rng(7);
  for (const Vector6& xi : jacobianTwists(rng)) {
    const Pose3 T = Pose3::exp(xi);
    // Log(Exp(ξ)·Exp(δ)) ≈ ξ + Jr⁻¹ δ and Log(Exp(δ)·Exp(ξ)) ≈ ξ + Jl⁻¹ δ.
    const auto right = [&](const Vector6& d) -> Vector6 { return (T * Pose3::exp(d)).log(); };
    const auto left = [&](const Vector6& d) -> Vector6 { return (Pose3::exp(d) * T).log(); };
    const Eigen::MatrixXd num_r = numericalJacobianRidders<Vector6>(right, Vector6::Zero().eval(), 1e-3);
    const Eigen::MatrixXd num_l = numericalJacobianRidders<Vector6>(left, Vector6::Zero().eval(), 1e-3);
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobianInverse(xi), num_r, 1e-8))
        << "angle " << xi.head<3>().norm();
    EXPECT_TRUE(jacobianNear(Pose3::leftJacobianInverse(xi), num_l, 1e-8))
        << "angle " << xi.head<3>().norm();
  }
}

TEST(Pose3, JacobianTimesInverseIsIdentity) {
  std::mt19937 rng(7);
  for (const Vector6& xi : jacobianTwists(rng)) {
    const Matrix6 I = Matrix6::Identity();
    EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(xi) * Pose3::leftJacobianInverse(xi), I, 1e-12));
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobian(xi) * Pose3::rightJacobianInverse(xi), I, 1e-12));
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobianInverse(xi) * Pose3::rightJacobian(xi), I, 1e-12));
  }
}

TEST(Pose3, JacobiansAtZero) {
  const Matrix6 I = Matrix6::Identity();
  EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(Vector6::Zero()), I, 0.0));
  EXPECT_TRUE(jacobianNear(Pose3::rightJacobianInverse(Vector6::Zero()), I, 0.0));
  // Pure translation: Jl = [I 0; ½hat(ρ) I].
  const Eigen::Vector3d rho(0.4, -1.0, 2.0);
  Matrix6 expected = I;
  expected.bottomLeftCorner<3, 3>() = 0.5 * Rot3::hat(rho);
  EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(twist(Eigen::Vector3d::Zero(), rho)), expected, 1e-16));
}

TEST(Pose3, JacobiansContinuousAtSeriesThreshold) {
  // Q switches from its series to the closed form at |ω| = 1e-2. Points 2e-14 apart in angle
  // differ by ~1e-13 in Q; a wrong series or a lossy closed form shows as a larger jump.
  std::mt19937 rng(7);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d axis = test::randomUnitVector(rng);
    const Eigen::Vector3d rho = test::randomVector<3>(rng, 5.0);
    const Vector6 below = twist(1e-2 * (1.0 - 1e-12) * axis, rho);
    const Vector6 above = twist(1e-2 * (1.0 + 1e-12) * axis, rho);
    EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(below), Pose3::leftJacobian(above), 1e-12));
    EXPECT_TRUE(
        jacobianNear(Pose3::leftJacobianInverse(below), Pose3::leftJacobianInverse(above), 1e-12));
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobian(below), Pose3::rightJacobian(above), 1e-12));
    EXPECT_TRUE(jacobianNear(Pose3::rightJacobianInverse(below),
                             Pose3::rightJacobianInverse(above), 1e-12));
  }
  // Across the whole small-angle range Jl is smooth in θ: compare each against the
  // matrix-exponential definition through numerical differentiation at tight tolerance.
  for (double angle : {1e-7, 1e-4, 1e-3, 5e-3, 9.999e-3, 1.0001e-2, 2e-2}) {
    const Vector6 xi = twist(angle * test::randomUnitVector(rng), test::randomVector<3>(rng, 5.0));
    const Pose3 T_inv = Pose3::exp(xi).inverse();
    const auto f = [&](const Vector6& d) -> Vector6 { return (Pose3::exp(xi + d) * T_inv).log(); };
    EXPECT_TRUE(jacobianNear(Pose3::leftJacobian(xi),
                             numericalJacobianRidders<Vector6>(f, Vector6::Zero().eval()), 1e-9))
        << "angle " << angle;
  }
}

TEST(Pose3, BoxminusJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<Pose3>;
  for (const Pose3& x : samplePoses(rng)) {
    const Vector6 offset =
        twist(test::randomTangent<3>(rng, kPi - 0.1), test::randomVector<3>(rng, 3.0));
    const Pose3 y = x * Pose3::exp(offset);
    const Eigen::MatrixXd num = numericalJacobianRidders<Vector6>(
        [&](const Pose3& Y) { return Traits::boxminus(Y, x); }, y, 1e-3);
    EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(y, x), num, 1e-8));
  }
}

}  // namespace
}  // namespace canopy
