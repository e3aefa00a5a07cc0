// Rot3: exp/log, the ⊞/⊟ chart, conversions, group operations and every analytic Jacobian,
// on uniform samples and at the delicate angles (near 0, near π, exactly π).
#include "core/manifold/rot3.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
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

constexpr int kSamples = 50;

::testing::AssertionResult rotNear(const Rot3& a, const Rot3& b, double tol) {
  const double d = (a.matrix() - b.matrix()).cwiseAbs().maxCoeff();
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "rotations differ by " << d << " > " << tol << "\n"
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

double orthonormalityError(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
}

// Tangent vectors covering the whole chart: uniform directions with angles spread over
// (0, π), plus the delicate regions near 0 and near π.
std::vector<Eigen::Vector3d> sampleTangents(std::mt19937& rng) {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < kSamples; ++i) out.push_back(test::randomTangent<3>(rng, kPi - 1e-3));
  for (int i = 0; i < 10; ++i) {
    out.push_back(test::randomRotationVector(rng, test::angleNearZero(rng)));
    out.push_back(test::randomRotationVector(rng, test::angleNearPi(rng)));
  }
  out.push_back(Eigen::Vector3d::Zero());
  return out;
}

std::vector<Rot3> sampleRotations(std::mt19937& rng) {
  std::vector<Rot3> out;
  for (int i = 0; i < kSamples; ++i) out.push_back(test::randomRot3(rng));
  for (int i = 0; i < 10; ++i) {
    out.push_back(test::randomRot3NearIdentity(rng));
    out.push_back(test::randomRot3NearPi(rng));
    out.push_back(test::randomRot3AtPi(rng));
  }
  out.push_back(Rot3::identity());
  return out;
}

// ---- exp / log ---------------------------------------------------------------------------

TEST(Rot3, ExpLogRoundTrip) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : sampleTangents(rng)) {
    // Relative accuracy near 0 (the series), absolute elsewhere.
    const double tol = 1e-12 * std::max(1e-3, w.norm());
    EXPECT_TRUE(vecNear(Rot3::exp(w).log(), w, tol)) << "angle " << w.norm();
  }
}

TEST(Rot3, ExpOfLogIsIdentityMap) {
  std::mt19937 rng(7);
  for (const Rot3& R : sampleRotations(rng)) {
    const Eigen::Vector3d w = R.log();
    EXPECT_LE(w.norm(), kPi + 1e-12);
    EXPECT_TRUE(rotNear(Rot3::exp(w), R, 1e-12)) << "angle " << w.norm();
  }
}

TEST(Rot3, ExpIsOrthonormalWithUnitDeterminant) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : sampleTangents(rng)) {
    const Eigen::Matrix3d R = Rot3::exp(w).matrix();
    EXPECT_LE(orthonormalityError(R), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  }
}

TEST(Rot3, ExpMatchesMatrixExponential) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : sampleTangents(rng)) {
    const Eigen::Matrix3d expected = Rot3::hat(w).exp();
    EXPECT_TRUE(rotNear(Rot3::exp(w), Rot3(expected), 1e-13)) << "angle " << w.norm();
  }
}

TEST(Rot3, ExpMatchesAngleAxis) {
  std::mt19937 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const Eigen::Vector3d axis = test::randomUnitVector(rng);
    const double angle = test::uniform(rng, -2.0 * kPi, 2.0 * kPi);
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_TRUE(rotNear(Rot3::exp(angle * axis), Rot3(expected), 1e-13));
  }
}

TEST(Rot3, LogAtExactlyPi) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d axis = test::randomUnitVector(rng);
    const Rot3 R(Eigen::Matrix3d(2.0 * axis * axis.transpose() - Eigen::Matrix3d::Identity()));
    const Eigen::Vector3d w = R.log();
    ASSERT_TRUE(w.allFinite());
    EXPECT_NEAR(w.norm(), kPi, 1e-12);
    // Either sign of the axis is a valid logarithm at π.
    EXPECT_NEAR(std::abs(w.normalized().dot(axis)), 1.0, 1e-12);
    EXPECT_TRUE(rotNear(Rot3::exp(w), R, 1e-12));
    // The same rotation from exp of π·axis.
    const Rot3 R2 = Rot3::exp(kPi * axis);
    EXPECT_NEAR(R2.log().norm(), kPi, 1e-12);
    EXPECT_TRUE(rotNear(Rot3::exp(R2.log()), R2, 1e-12));
  }
}

TEST(Rot3, LogAtZeroAndTinyAngles) {
  EXPECT_EQ(Rot3::identity().log(), Eigen::Vector3d::Zero());
  EXPECT_EQ(Rot3::exp(Eigen::Vector3d::Zero()).matrix(), Eigen::Matrix3d::Identity());
  for (double angle : {1e-15, 1e-12, 1e-9, 1e-7, 1e-5 * (1 - 1e-9), 1e-5 * (1 + 1e-9), 1e-4}) {
    const Eigen::Vector3d w = angle * Eigen::Vector3d(0.6, -0.8, 0.0);
    EXPECT_TRUE(vecNear(Rot3::exp(w).log(), w, 1e-14 * angle)) << "angle " << angle;
  }
}

TEST(Rot3, ExpContinuousAtSeriesThreshold) {
  // The series branch is taken below 1e-5; both sides must agree to rounding.
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, 2.0, -2.0) / 3.0;
  for (double scale : {1.0 - 1e-10, 1.0 + 1e-10}) {
    const double angle = 1e-5 * scale;
    const Eigen::Matrix3d expected = Eigen::AngleAxisd(angle, axis).toRotationMatrix();
    EXPECT_TRUE(rotNear(Rot3::exp(angle * axis), Rot3(expected), 3e-16)) << "angle " << angle;
  }
  // The two sides differ by 2e-15 rad: their matrices by no more than that.
  EXPECT_TRUE(rotNear(Rot3::exp(1e-5 * (1.0 - 1e-10) * axis),
                      Rot3::exp(1e-5 * (1.0 + 1e-10) * axis), 3e-15));
}

// ---- the ⊞ / ⊟ chart --------------------------------------------------------------------

TEST(Rot3, BoxplusZeroIsIdentity) {
  std::mt19937 rng(7);
  for (const Rot3& R : sampleRotations(rng)) {
    EXPECT_TRUE(rotNear(R.boxplus(Eigen::Vector3d::Zero()), R, 0.0));
  }
}

TEST(Rot3, BoxminusSelfIsZero) {
  std::mt19937 rng(7);
  for (const Rot3& R : sampleRotations(rng)) {
    EXPECT_TRUE(vecNear(R.boxminus(R), Eigen::Vector3d::Zero(), 1e-15));
  }
}

TEST(Rot3, BoxplusOfBoxminusRecoversTarget) {
  std::mt19937 rng(7);
  const std::vector<Rot3> xs = sampleRotations(rng);
  const std::vector<Rot3> ys = sampleRotations(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    EXPECT_TRUE(rotNear(xs[i].boxplus(ys[i].boxminus(xs[i])), ys[i], 1e-12));
    // y close to x, y at π from x.
    const Rot3 near = xs[i] * test::randomRot3NearIdentity(rng);
    EXPECT_TRUE(rotNear(xs[i].boxplus(near.boxminus(xs[i])), near, 1e-14));
    const Rot3 opposite = xs[i] * test::randomRot3AtPi(rng);
    EXPECT_TRUE(rotNear(xs[i].boxplus(opposite.boxminus(xs[i])), opposite, 1e-12));
  }
}

TEST(Rot3, BoxminusOfBoxplusRecoversDelta) {
  std::mt19937 rng(7);
  const std::vector<Rot3> xs = sampleRotations(rng);
  std::vector<Eigen::Vector3d> deltas = sampleTangents(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const Eigen::Vector3d& d = deltas[i % deltas.size()];
    const double tol = 1e-12 * std::max(1e-3, d.norm());
    EXPECT_TRUE(vecNear(xs[i].boxplus(d).boxminus(xs[i]), d, tol)) << "|δ| " << d.norm();
  }
}

TEST(Rot3, TraitsAgreeWithMembers) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<Rot3>;
  static_assert(Traits::kDim == 3 && Rot3::kDim == 3);
  EXPECT_STREQ(Traits::name, "Rot3");
  for (int i = 0; i < 10; ++i) {
    const Rot3 x = test::randomRot3(rng), y = test::randomRot3(rng);
    const Eigen::Vector3d d = test::randomTangent<3>(rng, 2.0);
    EXPECT_TRUE(rotNear(Traits::boxplus(x, d), x * Rot3::exp(d), 1e-14));
    EXPECT_TRUE(vecNear(Traits::boxminus(y, x), (x.inverse() * y).log(), 1e-14));
  }
}

// ---- conversions ------------------------------------------------------------------------

TEST(Rot3, QuaternionRoundTrip) {
  std::mt19937 rng(7);
  for (const Rot3& R : sampleRotations(rng)) {
    const Eigen::Quaterniond q = R.quaternion();
    EXPECT_NEAR(q.norm(), 1.0, 1e-14);
    EXPECT_TRUE(rotNear(Rot3(q), R, 1e-14));
    // q and -q are the same rotation; a scaled quaternion is normalized.
    EXPECT_TRUE(rotNear(Rot3(Eigen::Quaterniond(-q.coeffs())), R, 1e-14));
    EXPECT_TRUE(rotNear(Rot3(Eigen::Quaterniond(3.5 * q.coeffs())), R, 1e-14));
    EXPECT_TRUE(rotNear(Rot3(Eigen::Quaterniond(q.toRotationMatrix())), R, 1e-14));
  }
}

TEST(Rot3, QuaternionMatchesExpConvention) {
  // Hamilton: Exp(θ·a) ↔ (cos θ/2, sin θ/2 · a).
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d a = test::randomUnitVector(rng);
    const double theta = test::uniform(rng, 0.0, kPi);
    const Eigen::Quaterniond q(std::cos(theta / 2), std::sin(theta / 2) * a.x(),
                               std::sin(theta / 2) * a.y(), std::sin(theta / 2) * a.z());
    EXPECT_TRUE(rotNear(Rot3(q), Rot3::exp(theta * a), 1e-14));
    EXPECT_NEAR(std::abs(Rot3::exp(theta * a).quaternion().dot(q)), 1.0, 1e-14);
  }
}

TEST(Rot3, MatrixConstructorKeepsMatrix) {
  std::mt19937 rng(7);
  const Rot3 R = test::randomRot3(rng);
  EXPECT_EQ(Rot3(R.matrix()).matrix(), R.matrix());
  EXPECT_EQ(Rot3().matrix(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(Rot3::identity().matrix(), Eigen::Matrix3d::Identity());
}

TEST(Rot3, FromYawPitchRoll) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const double yaw = test::uniform(rng, -kPi, kPi);
    const double pitch = test::uniform(rng, -kPi / 2, kPi / 2);
    const double roll = test::uniform(rng, -kPi, kPi);
    const Rot3 expected = Rot3::exp(yaw * Eigen::Vector3d::UnitZ()) *
                          Rot3::exp(pitch * Eigen::Vector3d::UnitY()) *
                          Rot3::exp(roll * Eigen::Vector3d::UnitX());
    EXPECT_TRUE(rotNear(Rot3::fromYawPitchRoll(yaw, pitch, roll), expected, 1e-14));
  }
  // Yaw alone turns x towards y.
  const Eigen::Vector3d x_turned = Rot3::fromYawPitchRoll(kPi / 2, 0, 0) * Eigen::Vector3d::UnitX();
  EXPECT_TRUE(vecNear(x_turned, Eigen::Vector3d::UnitY(), 1e-15));
}

TEST(Rot3, FromApproximateMatrix) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const Rot3 R = test::randomRot3(rng);
    // A rotation passes unchanged (to rounding).
    EXPECT_TRUE(rotNear(Rot3::fromApproximateMatrix(R.matrix()), R, 1e-14));
    // Noise of 1e-4 is projected back onto SO(3), close to where it started.
    const Eigen::Matrix3d noisy = R.matrix() + test::randomMatrix(rng, 3, 3, 1e-4);
    const Rot3 fixed = Rot3::fromApproximateMatrix(noisy);
    EXPECT_LE(orthonormalityError(fixed.matrix()), 1e-14);
    EXPECT_NEAR(fixed.matrix().determinant(), 1.0, 1e-14);
    EXPECT_TRUE(rotNear(fixed, R, 5e-4));
    // A uniform scale does not matter.
    EXPECT_TRUE(rotNear(Rot3::fromApproximateMatrix(2.5 * R.matrix()), R, 1e-14));
  }
  // A reflection gives a proper rotation (det +1), never det -1.
  const Eigen::Matrix3d reflection = Eigen::Vector3d(1, 1, -1).asDiagonal();
  EXPECT_NEAR(Rot3::fromApproximateMatrix(reflection).matrix().determinant(), 1.0, 1e-14);
}

// ---- group operations -------------------------------------------------------------------

TEST(Rot3, InverseAndCompose) {
  std::mt19937 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const Rot3 a = test::randomRot3(rng), b = test::randomRot3(rng), c = test::randomRot3(rng);
    // Random rotations are orthonormal to a few ulps, not exactly.
    EXPECT_TRUE(rotNear(a * a.inverse(), Rot3::identity(), 1e-14));
    EXPECT_TRUE(rotNear(a.inverse() * a, Rot3::identity(), 1e-14));
    EXPECT_TRUE(rotNear((a * b) * c, a * (b * c), 1e-14));
    EXPECT_TRUE(rotNear((a * b).inverse(), b.inverse() * a.inverse(), 1e-14));
    EXPECT_TRUE(rotNear(a * b, Rot3(Eigen::Matrix3d(a.matrix() * b.matrix())), 1e-15));
    const Eigen::Vector3d p = test::randomVector<3>(rng, 10.0);
    EXPECT_TRUE(vecNear(a * p, a.matrix() * p, 1e-14));
    EXPECT_TRUE(vecNear(a.inverse() * (a * p), p, 1e-13));
    // Exp is a one-parameter group: Exp(sω)·Exp(tω) = Exp((s + t)ω).
    const Eigen::Vector3d w = test::randomTangent<3>(rng, 1.0);
    EXPECT_TRUE(rotNear(Rot3::exp(0.3 * w) * Rot3::exp(0.5 * w), Rot3::exp(0.8 * w), 1e-14));
    EXPECT_TRUE(rotNear(Rot3::exp(-w), Rot3::exp(w).inverse(), 1e-14));
  }
}

TEST(Rot3, HatVee) {
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d w = test::randomVector<3>(rng, 3.0);
    const Eigen::Vector3d x = test::randomVector<3>(rng, 3.0);
    const Eigen::Matrix3d W = Rot3::hat(w);
    EXPECT_TRUE(vecNear(W * x, w.cross(x), 1e-14));
    EXPECT_EQ(Eigen::Matrix3d(W + W.transpose()), Eigen::Matrix3d::Zero());
    EXPECT_EQ(Rot3::vee(W), w);
  }
}

TEST(Rot3, AdjointConjugatesExp) {
  std::mt19937 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const Rot3 R = test::randomRot3(rng);
    const Eigen::Vector3d w = test::randomTangent<3>(rng, 3.0);
    const Rot3 lhs = R * Rot3::exp(w) * R.inverse();
    EXPECT_TRUE(rotNear(lhs, Rot3::exp(R.adjoint() * w), 1e-13));
    EXPECT_EQ(R.adjoint(), R.matrix());
  }
}

// ---- Jacobians --------------------------------------------------------------------------

// ω samples for the Jacobians: random, tiny, around the series threshold, near and at π.
std::vector<Eigen::Vector3d> jacobianTangents(std::mt19937& rng) {
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < 30; ++i) out.push_back(test::randomTangent<3>(rng, kPi - 1e-2));
  for (double angle : {0.0, 1e-9, 1e-7, 1e-5 * (1 - 1e-6), 1e-5 * (1 + 1e-6), 1e-3, 1e-2, 1.0,
                       3.0, kPi - 1e-6, kPi - 1e-9, kPi}) {
    out.push_back(test::randomRotationVector(rng, angle));
  }
  return out;
}

TEST(Rot3, RightJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : jacobianTangents(rng)) {
    const Rot3 R_inv = Rot3::exp(w).inverse();
    // Exp(ω + δ) ≈ Exp(ω)·Exp(Jr δ): differentiate δ ↦ Log(Exp(ω)⁻¹·Exp(ω + δ)) at 0.
    const auto f = [&](const Eigen::Vector3d& d) -> Eigen::Vector3d {
      return (R_inv * Rot3::exp(w + d)).log();
    };
    const Eigen::MatrixXd J_num =
        numericalJacobianRidders<Eigen::Vector3d>(f, Eigen::Vector3d::Zero().eval());
    EXPECT_TRUE(jacobianNear(Rot3::rightJacobian(w), J_num, 1e-9)) << "angle " << w.norm();
    // The same through the manifold-valued helper: Exp: R³ → SO(3) has Jacobian Jr.
    EXPECT_TRUE(jacobianNear(Rot3::rightJacobian(w),
                             numericalJacobian<Rot3>([](const Eigen::Vector3d& v) { return Rot3::exp(v); }, w),
                             1e-8))
        << "angle " << w.norm();
  }
}

TEST(Rot3, LeftJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : jacobianTangents(rng)) {
    const Rot3 R_inv = Rot3::exp(w).inverse();
    // Exp(ω + δ) ≈ Exp(Jl δ)·Exp(ω).
    const auto f = [&](const Eigen::Vector3d& d) -> Eigen::Vector3d {
      return (Rot3::exp(w + d) * R_inv).log();
    };
    const Eigen::MatrixXd J_num =
        numericalJacobianRidders<Eigen::Vector3d>(f, Eigen::Vector3d::Zero().eval());
    EXPECT_TRUE(jacobianNear(Rot3::leftJacobian(w), J_num, 1e-9)) << "angle " << w.norm();
    EXPECT_TRUE(jacobianNear(Rot3::leftJacobian(w), Rot3::rightJacobian(-w), 0.0));
    // Jl(ω) = R·Jr(ω) with R = Exp(ω).
    EXPECT_TRUE(jacobianNear(Rot3::leftJacobian(w),
                             Rot3::exp(w).matrix() * Rot3::rightJacobian(w), 1e-14));
  }
}

TEST(Rot3, RightJacobianInverseMatchesNumerical) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : jacobianTangents(rng)) {
    // Log is discontinuous at π: keep the finite-difference steps inside the chart.
    if (w.norm() > kPi - 1e-2) continue;
    const Rot3 R = Rot3::exp(w);
    // Log(Exp(ω)·Exp(δ)) ≈ ω + Jr⁻¹ δ.
    const auto f = [&](const Eigen::Vector3d& d) -> Eigen::Vector3d {
      return (R * Rot3::exp(d)).log();
    };
    const Eigen::MatrixXd J_num =
        numericalJacobianRidders<Eigen::Vector3d>(f, Eigen::Vector3d::Zero().eval(), 1e-3);
    EXPECT_TRUE(jacobianNear(Rot3::rightJacobianInverse(w), J_num, 1e-8)) << "angle " << w.norm();
    // Log(Exp(δ)·Exp(ω)) ≈ ω + Jl⁻¹ δ.
    const auto g = [&](const Eigen::Vector3d& d) -> Eigen::Vector3d {
      return (Rot3::exp(d) * R).log();
    };
    const Eigen::MatrixXd J_num_left =
        numericalJacobianRidders<Eigen::Vector3d>(g, Eigen::Vector3d::Zero().eval(), 1e-3);
    EXPECT_TRUE(jacobianNear(Rot3::leftJacobianInverse(w), J_num_left, 1e-8))
        << "angle " << w.norm();
  }
}

TEST(Rot3, JacobianTimesInverseIsIdentity) {
  std::mt19937 rng(7);
  for (const Eigen::Vector3d& w : jacobianTangents(rng)) {
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    EXPECT_TRUE(jacobianNear(Rot3::rightJacobian(w) * Rot3::rightJacobianInverse(w), I, 1e-13))
        << "angle " << w.norm();
    EXPECT_TRUE(jacobianNear(Rot3::rightJacobianInverse(w) * Rot3::rightJacobian(w), I, 1e-13))
        << "angle " << w.norm();
    EXPECT_TRUE(jacobianNear(Rot3::leftJacobian(w) * Rot3::leftJacobianInverse(w), I, 1e-13))
        << "angle " << w.norm();
  }
}

TEST(Rot3, JacobiansContinuousAtSeriesThreshold) {
  const Eigen::Vector3d axis = Eigen::Vector3d(2.0, -1.0, 2.0) / 3.0;
  const Eigen::Vector3d below = 1e-5 * (1.0 - 1e-10) * axis;
  const Eigen::Vector3d above = 1e-5 * (1.0 + 1e-10) * axis;
  EXPECT_TRUE(jacobianNear(Rot3::rightJacobian(below), Rot3::rightJacobian(above), 1e-14));
  EXPECT_TRUE(
      jacobianNear(Rot3::rightJacobianInverse(below), Rot3::rightJacobianInverse(above), 1e-14));
  EXPECT_TRUE(jacobianNear(Rot3::rightJacobian(Eigen::Vector3d::Zero()),
                           Eigen::Matrix3d::Identity(), 0.0));
  EXPECT_TRUE(jacobianNear(Rot3::rightJacobianInverse(Eigen::Vector3d::Zero()),
                           Eigen::Matrix3d::Identity(), 0.0));
}

TEST(Rot3, RightJacobianInverseFiniteAtPi) {
  std::mt19937 rng(7);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector3d w = kPi * test::randomUnitVector(rng);
    const Eigen::Matrix3d Ji = Rot3::rightJacobianInverse(w);
    ASSERT_TRUE(Ji.allFinite());
    // c(π) = 1/π² exactly in the closed form.
    const Eigen::Matrix3d W = Rot3::hat(w);
    const Eigen::Matrix3d expected = Eigen::Matrix3d::Identity() + 0.5 * W + W * W / (kPi * kPi);
    EXPECT_TRUE(jacobianNear(Ji, expected, 1e-14));
  }
}

TEST(Rot3, RotateJacobians) {
  std::mt19937 rng(7);
  for (const Rot3& R : sampleRotations(rng)) {
    const Eigen::Vector3d p = test::randomVector<3>(rng, 5.0);
    Eigen::Matrix3d d_R, d_p;
    const Eigen::Vector3d y = R.rotate(p, &d_R, &d_p);
    EXPECT_TRUE(vecNear(y, R.matrix() * p, 1e-14));
    const Eigen::MatrixXd num_R =
        numericalJacobianRidders<Eigen::Vector3d>([&](const Rot3& X) { return X.rotate(p, nullptr, nullptr); }, R);
    const Eigen::MatrixXd num_p = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Eigen::Vector3d& q) { return R.rotate(q, nullptr, nullptr); }, p);
    EXPECT_TRUE(jacobianNear(d_R, num_R, 1e-9));
    EXPECT_TRUE(jacobianNear(d_p, num_p, 1e-9));
    // Either Jacobian alone.
    Eigen::Matrix3d only_R, only_p;
    EXPECT_TRUE(vecNear(R.rotate(p, &only_R, nullptr), y, 0.0));
    EXPECT_TRUE(vecNear(R.rotate(p, nullptr, &only_p), y, 0.0));
    EXPECT_EQ(only_R, d_R);
    EXPECT_EQ(only_p, d_p);
  }
}

TEST(Rot3, UnrotateJacobians) {
  std::mt19937 rng(7);
  for (const Rot3& R : sampleRotations(rng)) {
    const Eigen::Vector3d p = test::randomVector<3>(rng, 5.0);
    Eigen::Matrix3d d_R, d_p;
    const Eigen::Vector3d y = R.unrotate(p, &d_R, &d_p);
    EXPECT_TRUE(vecNear(y, R.matrix().transpose() * p, 1e-14));
    const Eigen::MatrixXd num_R = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Rot3& X) { return X.unrotate(p, nullptr, nullptr); }, R);
    const Eigen::MatrixXd num_p = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Eigen::Vector3d& q) { return R.unrotate(q, nullptr, nullptr); }, p);
    EXPECT_TRUE(jacobianNear(d_R, num_R, 1e-9));
    EXPECT_TRUE(jacobianNear(d_p, num_p, 1e-9));
    EXPECT_TRUE(vecNear(R.rotate(y, nullptr, nullptr), p, 1e-13));
  }
}

TEST(Rot3, BoxminusJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<Rot3>;
  const std::vector<Rot3> xs = sampleRotations(rng);
  for (const Rot3& x : xs) {
    // y at a random offset from x, keeping y ⊟ x away from π where Log jumps.
    const Rot3 y = x * Rot3::exp(test::randomTangent<3>(rng, kPi - 0.1));
    const Eigen::MatrixXd num = numericalJacobianRidders<Eigen::Vector3d>(
        [&](const Rot3& Y) { return Traits::boxminus(Y, x); }, y, 1e-3);
    EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(y, x), num, 1e-8));
  }
  // At y = x the Jacobian is the identity.
  EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(xs[0], xs[0]), Eigen::Matrix3d::Identity(),
                           1e-15));
}

}  // namespace
}  // namespace canopy
