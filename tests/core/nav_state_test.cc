// NavState (R, p, v with body-frame tangent) and ImuBias (a vector space): the ⊞/⊟ chart,
// accessors and ManifoldTraits, including boxminusJacobian against numerical derivatives.
// Also ManifoldTraits for the vector types.
#include "core/manifold/nav_state.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "core/manifold/imu_bias.h"
#include "core/manifold/manifold_traits.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

using test::jacobianNear;
using test::kPi;
using test::numericalJacobianRidders;
using Vector6 = Eigen::Matrix<double, 6, 1>;
using Vector9 = Eigen::Matrix<double, 9, 1>;

constexpr int kSamples = 50;

::testing::AssertionResult navNear(const NavState& a, const NavState& b, double tol) {
  const double dR = (a.attitude().matrix() - b.attitude().matrix()).cwiseAbs().maxCoeff();
  const double dp = (a.position() - b.position()).cwiseAbs().maxCoeff();
  const double dv = (a.velocity() - b.velocity()).cwiseAbs().maxCoeff();
  if (dR <= tol && dp <= tol && dv <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "states differ (R " << dR << ", p " << dp << ", v " << dv
                                       << ") > " << tol;
}

::testing::AssertionResult vecNear(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                   double tol) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "sizes differ";
  const double d = (a - b).cwiseAbs().maxCoeff();
  if (d <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "vectors differ by " << d << " > " << tol << ": ["
                                       << a.transpose() << "] vs [" << b.transpose() << "]";
}

Vector9 stack(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  Vector9 v;
  v << a, b, c;
  return v;
}

std::vector<NavState> sampleStates(std::mt19937& rng) {
  std::vector<NavState> out;
  for (int i = 0; i < kSamples; ++i) out.push_back(test::randomNavState(rng));
  for (int i = 0; i < 10; ++i) {
    out.emplace_back(test::randomRot3NearIdentity(rng), test::randomVector<3>(rng, 5.0),
                     test::randomVector<3>(rng, 3.0));
    out.emplace_back(test::randomRot3NearPi(rng), test::randomVector<3>(rng, 5.0),
                     test::randomVector<3>(rng, 3.0));
    out.emplace_back(test::randomRot3AtPi(rng), test::randomVector<3>(rng, 5.0),
                     test::randomVector<3>(rng, 3.0));
  }
  out.emplace_back();
  return out;
}

// Tangents with the rotation part spread over [0, π) plus near 0 and near π.
std::vector<Vector9> sampleDeltas(std::mt19937& rng) {
  std::vector<Vector9> out;
  for (int i = 0; i < kSamples; ++i) {
    out.push_back(stack(test::randomTangent<3>(rng, kPi - 1e-3), test::randomVector<3>(rng, 5.0),
                        test::randomVector<3>(rng, 3.0)));
  }
  for (int i = 0; i < 10; ++i) {
    out.push_back(stack(test::randomRotationVector(rng, test::angleNearZero(rng)),
                        test::randomVector<3>(rng, 5.0), test::randomVector<3>(rng, 3.0)));
    out.push_back(stack(test::randomRotationVector(rng, test::angleNearPi(rng)),
                        test::randomVector<3>(rng, 5.0), test::randomVector<3>(rng, 3.0)));
  }
  return out;
}

// ---- NavState ---------------------------------------------------------------------------

TEST(NavState, ConstructorsAndAccessors) {
  std::mt19937 rng(7);
  const Rot3 R = test::randomRot3(rng);
  const Eigen::Vector3d p = test::randomVector<3>(rng, 5.0), v = test::randomVector<3>(rng, 3.0);
  const NavState x(R, p, v);
  EXPECT_EQ(x.attitude().matrix(), R.matrix());
  EXPECT_EQ(x.position(), p);
  EXPECT_EQ(x.velocity(), v);
  EXPECT_TRUE(x.pose().isApprox(Pose3(R, p), 0.0));
  const NavState y(Pose3(R, p), v);
  EXPECT_TRUE(navNear(x, y, 0.0));
  const NavState zero;
  EXPECT_EQ(zero.attitude().matrix(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(zero.position(), Eigen::Vector3d::Zero());
  EXPECT_EQ(zero.velocity(), Eigen::Vector3d::Zero());
  EXPECT_TRUE(x.isApprox(y));
  EXPECT_FALSE(x.isApprox(NavState(R, p, v + Eigen::Vector3d(0, 0, 1e-6))));
  EXPECT_FALSE(x.isApprox(NavState(R, p + Eigen::Vector3d(1e-6, 0, 0), v)));
}

TEST(NavState, BoxplusFollowsBodyFrameChart) {
  std::mt19937 rng(7);
  const std::vector<NavState> xs = sampleStates(rng);
  const std::vector<Vector9> ds = sampleDeltas(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const NavState& x = xs[i];
    const Vector9& d = ds[i % ds.size()];
    const NavState y = x.boxplus(d);
    const Eigen::Matrix3d& R = x.attitude().matrix();
    EXPECT_TRUE(y.attitude().isApprox(x.attitude() * Rot3::exp(d.head<3>()), 1e-14));
    EXPECT_TRUE(vecNear(y.position(), x.position() + R * d.segment<3>(3), 1e-13));
    EXPECT_TRUE(vecNear(y.velocity(), x.velocity() + R * d.tail<3>(), 1e-13));
  }
}

TEST(NavState, BoxplusZeroIsIdentity) {
  std::mt19937 rng(7);
  for (const NavState& x : sampleStates(rng)) EXPECT_TRUE(navNear(x.boxplus(Vector9::Zero()), x, 1e-15));
}

TEST(NavState, BoxminusSelfIsZero) {
  std::mt19937 rng(7);
  for (const NavState& x : sampleStates(rng)) EXPECT_TRUE(vecNear(x.boxminus(x), Vector9::Zero(), 1e-15));
}

TEST(NavState, BoxplusOfBoxminusRecoversTarget) {
  std::mt19937 rng(7);
  const std::vector<NavState> xs = sampleStates(rng);
  const std::vector<NavState> ys = sampleStates(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    EXPECT_TRUE(navNear(xs[i].boxplus(ys[i].boxminus(xs[i])), ys[i], 1e-12));
  }
}

TEST(NavState, BoxminusOfBoxplusRecoversDelta) {
  std::mt19937 rng(7);
  const std::vector<NavState> xs = sampleStates(rng);
  const std::vector<Vector9> ds = sampleDeltas(rng);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const Vector9& d = ds[i % ds.size()];
    EXPECT_TRUE(vecNear(xs[i].boxplus(d).boxminus(xs[i]), d, 1e-12)) << "angle " << d.head<3>().norm();
  }
}

TEST(NavState, BoxminusFollowsBodyFrameChart) {
  std::mt19937 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const NavState a = test::randomNavState(rng), b = test::randomNavState(rng);
    const Vector9 d = b.boxminus(a);
    const Eigen::Matrix3d Rt = a.attitude().matrix().transpose();
    EXPECT_TRUE(vecNear(d.head<3>(), b.attitude().boxminus(a.attitude()), 1e-15));
    EXPECT_TRUE(vecNear(d.segment<3>(3), Rt * (b.position() - a.position()), 1e-13));
    EXPECT_TRUE(vecNear(d.tail<3>(), Rt * (b.velocity() - a.velocity()), 1e-13));
  }
}

TEST(NavState, TraitsAgreeWithMembers) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<NavState>;
  static_assert(Traits::kDim == 9 && NavState::kDim == 9);
  EXPECT_STREQ(Traits::name, "NavState");
  for (int i = 0; i < 10; ++i) {
    const NavState x = test::randomNavState(rng), y = test::randomNavState(rng);
    const Vector9 d = test::randomTangent<9>(rng, 2.0);
    EXPECT_TRUE(navNear(Traits::boxplus(x, d), x.boxplus(d), 0.0));
    EXPECT_TRUE(vecNear(Traits::boxminus(y, x), y.boxminus(x), 0.0));
  }
}

TEST(NavState, BoxminusJacobianMatchesNumerical) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<NavState>;
  for (const NavState& x : sampleStates(rng)) {
    const Vector9 offset = stack(test::randomTangent<3>(rng, kPi - 0.1),
                                 test::randomVector<3>(rng, 5.0), test::randomVector<3>(rng, 3.0));
    const NavState y = x.boxplus(offset);
    const Eigen::MatrixXd num = numericalJacobianRidders<Vector9>(
        [&](const NavState& Y) { return Traits::boxminus(Y, x); }, y, 1e-3);
    EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(y, x), num, 1e-8));
    // At y = x it is the identity.
    EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(x, x), Eigen::Matrix<double, 9, 9>::Identity(),
                             1e-14));
  }
}

TEST(NavState, PoseBlockOfChartMatchesSeparateRotationAndPosition) {
  // The NavState chart moves position in the body frame, p + R·δp (not Pose3's Jl(ω)·ρ):
  // so (x ⊞ δ).pose() = (R·Exp(δθ), p + R·δp) for any δθ.
  std::mt19937 rng(7);
  for (int i = 0; i < 20; ++i) {
    const NavState x = test::randomNavState(rng);
    const Vector9 d = test::randomTangent<9>(rng, 2.0);
    const Pose3 expected(x.attitude() * Rot3::exp(d.head<3>()),
                         x.position() + x.attitude() * Eigen::Vector3d(d.segment<3>(3)));
    EXPECT_TRUE(x.boxplus(d).pose().isApprox(expected, 1e-13));
  }
}

// ---- ImuBias ----------------------------------------------------------------------------

TEST(ImuBias, VectorLayoutIsAccThenGyro) {
  const ImuBias zero;
  EXPECT_EQ(zero.vector(), Vector6::Zero());
  const ImuBias b(Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6));
  Vector6 expected;
  expected << 1, 2, 3, 4, 5, 6;
  EXPECT_EQ(b.vector(), expected);
  EXPECT_EQ(b.acc, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(b.gyro, Eigen::Vector3d(4, 5, 6));
}

TEST(ImuBias, ChartInvariants) {
  std::mt19937 rng(7);
  for (int i = 0; i < kSamples; ++i) {
    const ImuBias x = test::randomImuBias(rng), y = test::randomImuBias(rng);
    const Vector6 d = test::randomVector<6>(rng, 0.5);
    EXPECT_TRUE(vecNear(x.boxplus(Vector6::Zero()).vector(), x.vector(), 0.0));
    EXPECT_TRUE(vecNear(x.boxminus(x), Vector6::Zero(), 0.0));
    EXPECT_TRUE(vecNear(x.boxplus(y.boxminus(x)).vector(), y.vector(), 1e-15));
    EXPECT_TRUE(vecNear(x.boxplus(d).boxminus(x), d, 1e-15));
    // A vector space: ⊞ is + and ⊟ is -, acc block first.
    EXPECT_TRUE(vecNear(x.boxplus(d).vector(), x.vector() + d, 0.0));
    EXPECT_TRUE(vecNear(x.boxplus(d).acc, x.acc + d.head<3>(), 0.0));
    EXPECT_TRUE(vecNear(x.boxplus(d).gyro, x.gyro + d.tail<3>(), 0.0));
    EXPECT_TRUE(vecNear(y.boxminus(x), y.vector() - x.vector(), 0.0));
  }
}

TEST(ImuBias, TraitsAndBoxminusJacobian) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<ImuBias>;
  static_assert(Traits::kDim == 6 && ImuBias::kDim == 6);
  EXPECT_STREQ(Traits::name, "ImuBias");
  for (int i = 0; i < 10; ++i) {
    const ImuBias x = test::randomImuBias(rng), y = test::randomImuBias(rng);
    const Vector6 d = test::randomVector<6>(rng, 0.5);
    EXPECT_TRUE(vecNear(Traits::boxplus(x, d).vector(), x.boxplus(d).vector(), 0.0));
    EXPECT_TRUE(vecNear(Traits::boxminus(y, x), y.boxminus(x), 0.0));
    const Eigen::MatrixXd num = numericalJacobianRidders<Vector6>(
        [&](const ImuBias& Y) { return Traits::boxminus(Y, x); }, y);
    EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(y, x), num, 1e-10));
    EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(y, x), Eigen::Matrix<double, 6, 6>::Identity(), 0.0));
  }
}

// ---- vector types -----------------------------------------------------------------------

TEST(VectorTraits, Vector3IsAVectorSpace) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<Eigen::Vector3d>;
  static_assert(Traits::kDim == 3);
  EXPECT_STREQ(Traits::name, "Vector3");
  const Eigen::Vector3d x = test::randomVector<3>(rng), y = test::randomVector<3>(rng);
  const Eigen::Vector3d d = test::randomVector<3>(rng);
  EXPECT_EQ(Traits::boxplus(x, d), Eigen::Vector3d(x + d));
  EXPECT_EQ(Traits::boxminus(y, x), Eigen::Vector3d(y - x));
  const Eigen::MatrixXd num = numericalJacobianRidders<Eigen::Vector3d>(
      [&](const Eigen::Vector3d& Y) { return Traits::boxminus(Y, x); }, y);
  EXPECT_TRUE(jacobianNear(Traits::boxminusJacobian(y, x), num, 1e-10));
}

TEST(VectorTraits, DynamicVectorIsAVectorSpace) {
  std::mt19937 rng(7);
  using Traits = ManifoldTraits<Eigen::VectorXd>;
  static_assert(Traits::kDim == Eigen::Dynamic);
  EXPECT_STREQ(Traits::name, "Vector");
  for (int n : {1, 4, 11}) {
    const Eigen::VectorXd x = test::randomVectorX(rng, n), y = test::randomVectorX(rng, n);
    const Eigen::VectorXd d = test::randomVectorX(rng, n);
    EXPECT_EQ(Traits::boxplus(x, d), Eigen::VectorXd(x + d));
    EXPECT_EQ(Traits::boxminus(y, x), Eigen::VectorXd(y - x));
    const Eigen::MatrixXd J = Traits::boxminusJacobian(y, x);
    ASSERT_EQ(J.rows(), n);
    ASSERT_EQ(J.cols(), n);
    const Eigen::MatrixXd num = numericalJacobianRidders<Eigen::VectorXd>(
        [&](const Eigen::VectorXd& Y) { return Traits::boxminus(Y, x); }, y);
    EXPECT_TRUE(jacobianNear(J, num, 1e-10));
  }
}

}  // namespace
}  // namespace canopy
