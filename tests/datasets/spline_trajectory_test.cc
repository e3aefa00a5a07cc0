// SplineTrajectory: analytic velocity, acceleration and angular velocity against numerical
// derivatives of the evaluated pose, continuity across knots, and fitting a sampled trajectory.
#include "datasets/simulator/spline_trajectory.h"

#include <gtest/gtest.h>

#include <random>

#include "datasets/simulator/procedural_trajectory.h"
#include "tests/support/random.h"

namespace canopy::datasets {
namespace {

constexpr std::int64_t kSpacingNs = 100000000;

SplineTrajectory randomSpline(std::mt19937& rng, int n) {
  std::vector<Pose3> control;
  Pose3 T = canopy::test::randomPose3(rng, 2.0);
  for (int k = 0; k < n; ++k) {
    control.push_back(T);
    // Steps of up to 0.3 rad and 0.2 m between control points (fast, irregular motion).
    Pose3::Tangent xi;
    xi << canopy::test::randomVector<3>(rng, 0.3), canopy::test::randomVector<3>(rng, 0.2);
    T = T.boxplus(xi);
  }
  Expected<SplineTrajectory> s =
      SplineTrajectory::fromControlPoints(1000000000, kSpacingNs, std::move(control));
  EXPECT_TRUE(s.isOk());
  return std::move(s).value();
}

// Central differences with h = 10 µs: truncation O(h²) ≈ 1e-8 relative to the motion scale.
TEST(SplineTrajectory, DerivativesMatchNumericalDifferentiation) {
  std::mt19937 rng(7);
  const SplineTrajectory s = randomSpline(rng, 12);
  const std::int64_t h = 10000;
  const double hs = 1e-5;
  for (int i = 0; i < 200; ++i) {
    const std::int64_t t =
        s.startNs() + h +
        static_cast<std::int64_t>(canopy::test::uniform01(rng) *
                                  static_cast<double>(s.endNs() - s.startNs() - 2 * h));
    const TrajectoryPoint x = s.evaluate(t);
    const TrajectoryPoint xp = s.evaluate(t + h);
    const TrajectoryPoint xm = s.evaluate(t - h);
    const Eigen::Vector3d v_num = (xp.T_w_b.translation() - xm.T_w_b.translation()) / (2 * hs);
    const Eigen::Vector3d a_num = (xp.v_w - xm.v_w) / (2 * hs);
    const Eigen::Vector3d w_num =
        (xm.T_w_b.rotation().inverse() * xp.T_w_b.rotation()).log() / (2 * hs);
    EXPECT_LT((x.v_w - v_num).norm(), 1e-6) << t;
    EXPECT_LT((x.a_w - a_num).norm(), 1e-5) << t;
    // Log(R(t-h)ᵀR(t+h))/2h = ω(t) + O(h²) in the body frame at t.
    EXPECT_LT((x.omega_b - w_num).norm(), 1e-6) << t;
  }
}

// C² position and C¹ attitude rate: the derivatives agree on both sides of every knot.
TEST(SplineTrajectory, ContinuousAcrossKnots) {
  std::mt19937 rng(3);
  const SplineTrajectory s = randomSpline(rng, 10);
  for (std::int64_t knot = s.startNs() + kSpacingNs; knot < s.endNs(); knot += kSpacingNs) {
    const TrajectoryPoint a = s.evaluate(knot - 1);
    const TrajectoryPoint b = s.evaluate(knot);
    EXPECT_LT((a.T_w_b.translation() - b.T_w_b.translation()).norm(), 1e-7);
    EXPECT_LT((a.v_w - b.v_w).norm(), 1e-6);
    EXPECT_LT((a.a_w - b.a_w).norm(), 1e-4);  // a is C⁰ with a bounded slope
    EXPECT_LT((a.omega_b - b.omega_b).norm(), 1e-6);
  }
}

// Constant control points: the body stands still; the specific force is then pure gravity.
TEST(SplineTrajectory, ConstantControlPointsStandStill) {
  const Pose3 T(Rot3::exp(Eigen::Vector3d(0.3, -0.2, 1.0)), Eigen::Vector3d(1, 2, 3));
  Expected<SplineTrajectory> s =
      SplineTrajectory::fromControlPoints(0, kSpacingNs, std::vector<Pose3>(6, T));
  ASSERT_TRUE(s.isOk());
  for (std::int64_t t = s->startNs(); t <= s->endNs(); t += 7000000) {
    const TrajectoryPoint x = s->evaluate(t);
    EXPECT_TRUE(x.T_w_b.isApprox(T, 1e-12));
    EXPECT_LT(x.v_w.norm(), 1e-12);
    EXPECT_LT(x.a_w.norm(), 1e-10);
    EXPECT_LT(x.omega_b.norm(), 1e-12);
  }
}

// Fitting the 200 Hz samples of a smooth trajectory: the spline stays within the smoothing
// error of a 0.1 s cubic B-spline (well under a centimetre and a degree for this motion).
TEST(SplineTrajectory, FitFollowsASampledTrajectory) {
  std::vector<StampedPose> poses;
  for (int k = 0; k <= 2000; ++k) {
    const Expected<Pose3> T = proceduralPose("lissajous", k * 0.005);
    ASSERT_TRUE(T.isOk());
    poses.push_back({1000000000 + k * 5000000LL, *T});
  }
  Expected<SplineTrajectory> s = SplineTrajectory::fit(poses, kSpacingNs, 1000000000);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_EQ(s->startNs(), 1000000000 + kSpacingNs);
  for (std::size_t k = 40; k + 40 < poses.size(); k += 13) {
    const TrajectoryPoint x = s->evaluate(poses[k].t_ns);
    EXPECT_LT((x.T_w_b.translation() - poses[k].T_w_b.translation()).norm(), 5e-3);
    EXPECT_LT((poses[k].T_w_b.rotation().inverse() * x.T_w_b.rotation()).log().norm(), 0.01);
  }
}

TEST(SplineTrajectory, Errors) {
  EXPECT_FALSE(SplineTrajectory::fromControlPoints(0, kSpacingNs, std::vector<Pose3>(3)).isOk());
  EXPECT_FALSE(SplineTrajectory::fromControlPoints(0, 0, std::vector<Pose3>(5)).isOk());
  std::vector<StampedPose> gap = {{0, Pose3()}, {100000000, Pose3()}, {5000000000, Pose3()}};
  Expected<SplineTrajectory> s = SplineTrajectory::fit(gap, kSpacingNs, 1000000000);
  ASSERT_FALSE(s.isOk());
  EXPECT_NE(s.status().message().find("gap of 4.9"), std::string::npos) << s.status().toString();
  std::vector<StampedPose> back = {{0, Pose3()}, {0, Pose3()}};
  EXPECT_FALSE(SplineTrajectory::fit(back, kSpacingNs, 1000000000).isOk());
}

}  // namespace
}  // namespace canopy::datasets
