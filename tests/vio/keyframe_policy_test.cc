// KeyframePolicy: each rule fires when, and only when, its threshold is passed (thresholds at
// their edge), the earlier rules wait for min_interval_s, and the parallax is the median of
// the rotation-compensated pixel motion; a warm policy decides without allocating.
#include "vio/backend/keyframe_policy.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "tests/support/allocation_counter.h"
#include "vio/backend/backend.h"

namespace canopy::vio {
namespace {

constexpr std::int64_t kMs = 1'000'000;

StereoCalibration calibration() { return StereoCalibration::create(450, 440, 0, 376, 240, 0.11).value(); }

// EuRoC-like: the camera looks along the body's x axis (z_c = x_b).
Rot3 bodyToCamera() { return Rot3::fromYawPitchRoll(-1.57, 0.02, -1.55); }

// Keyframe tracks 0..n-1 on a grid; the frame sees the same tracks at the same pixels.
KeyframePixels gridPixels(int n) {
  KeyframePixels px;
  for (int i = 0; i < n; ++i) px.emplace_back(i, Eigen::Vector2d(100.0 + 50.0 * (i % 10), 80.0 + 40.0 * (i / 10)));
  return px;
}

std::vector<TrackObservation> seen(const KeyframePixels& px, int first, int count,
                                   const Eigen::Vector2d& shift = Eigen::Vector2d::Zero()) {
  std::vector<TrackObservation> obs;
  for (int i = first; i < first + count; ++i) {
    obs.push_back({px[i].first, px[i].second.x() + shift.x(), px[i].second.y() + shift.y()});
  }
  return obs;
}

KeyframeReason reasonOf(const KeyframeCriteria& c, const std::vector<TrackObservation>& obs,
                        const KeyframePixels& px, std::int64_t dt_ns, const Rot3& R = Rot3()) {
  KeyframePolicy policy(c, calibration(), bodyToCamera());
  return policy.decide(obs, px, R, dt_ns).reason;
}

TEST(KeyframePolicy, TimeRuleAloneAtItsEdge) {
  const KeyframeCriteria c;  // 0.2 s, no other rule
  const KeyframePixels px = gridPixels(20);
  // Even all tracks lost and a large motion do not make a keyframe before the interval.
  EXPECT_EQ(reasonOf(c, {}, px, 198 * kMs), KeyframeReason::kNone);
  EXPECT_EQ(reasonOf(c, seen(px, 0, 20, {80, 0}), px, 198 * kMs), KeyframeReason::kNone);
  EXPECT_EQ(reasonOf(c, {}, px, 199 * kMs), KeyframeReason::kInterval);  // 1 ms tolerance
  EXPECT_EQ(reasonOf(c, seen(px, 0, 20), px, 200 * kMs), KeyframeReason::kInterval);
}

TEST(KeyframePolicy, EarlyRulesWaitForTheMinimumInterval) {
  KeyframeCriteria c;
  c.interval_s = 0.5;
  c.min_interval_s = 0.1;
  c.max_parallax_px = 5.0;
  const KeyframePixels px = gridPixels(20);
  const auto moved = seen(px, 0, 20, {10, 0});
  EXPECT_EQ(reasonOf(c, moved, px, 98 * kMs), KeyframeReason::kNone);
  EXPECT_EQ(reasonOf(c, moved, px, 99 * kMs), KeyframeReason::kParallax);
  // Without the motion, the maximum interval still makes one.
  EXPECT_EQ(reasonOf(c, seen(px, 0, 20), px, 498 * kMs), KeyframeReason::kNone);
  EXPECT_EQ(reasonOf(c, seen(px, 0, 20), px, 499 * kMs), KeyframeReason::kInterval);
}

TEST(KeyframePolicy, TrackCountAndTrackFractionAtTheirEdges) {
  KeyframeCriteria c;
  c.min_tracked_features = 8;
  const KeyframePixels px = gridPixels(10);
  EXPECT_EQ(reasonOf(c, seen(px, 2, 8), px, 50 * kMs), KeyframeReason::kNone);
  EXPECT_EQ(reasonOf(c, seen(px, 3, 7), px, 50 * kMs), KeyframeReason::kTrackCount);

  KeyframeCriteria f;
  f.min_track_fraction = 0.6;
  EXPECT_EQ(reasonOf(f, seen(px, 0, 6), px, 50 * kMs), KeyframeReason::kNone);  // 0.6: not below
  EXPECT_EQ(reasonOf(f, seen(px, 0, 5), px, 50 * kMs), KeyframeReason::kTrackLoss);
  // New tracks do not count as the keyframe's.
  std::vector<TrackObservation> renewed = seen(px, 0, 5);
  for (int i = 0; i < 10; ++i) renewed.push_back({100 + i, 300.0, 300.0});
  EXPECT_EQ(reasonOf(f, renewed, px, 50 * kMs), KeyframeReason::kTrackLoss);
  // A keyframe without tracks has no fraction to lose.
  EXPECT_EQ(reasonOf(f, {}, {}, 50 * kMs), KeyframeReason::kNone);
}

TEST(KeyframePolicy, ParallaxIsTheMedianAtItsEdge) {
  KeyframeCriteria c;
  c.max_parallax_px = 5.0;
  const KeyframePixels px = gridPixels(5);
  KeyframePolicy policy(c, calibration(), bodyToCamera());
  std::vector<TrackObservation> obs = seen(px, 0, 5, {3, 4 - 1e-6});  // just under 5 px each
  KeyframeDecision d = policy.decide(obs, px, Rot3(), 50 * kMs);
  EXPECT_NEAR(d.parallax_px, 5.0, 1e-6);
  EXPECT_EQ(d.reason, KeyframeReason::kNone);
  obs = seen(px, 0, 5, {3, 4 + 1e-6});
  EXPECT_EQ(policy.decide(obs, px, Rot3(), 50 * kMs).reason, KeyframeReason::kParallax);
  // Two tracks moving by 60 px (a mean of 24.6, a maximum of 60) and three by 1 px: the
  // median is 1 px.
  obs = seen(px, 0, 5, {1, 0});
  obs[1].u_left += 59.0;
  obs[4].u_left += 59.0;
  d = policy.decide(obs, px, Rot3(), 50 * kMs);
  EXPECT_NEAR(d.parallax_px, 1.0, 1e-9);
  EXPECT_EQ(d.reason, KeyframeReason::kNone);
  EXPECT_EQ(d.tracked, 5);
  EXPECT_DOUBLE_EQ(d.track_fraction, 1.0);
}

TEST(KeyframePolicy, ParallaxIsCompensatedForTheGyroRotation) {
  KeyframeCriteria c;
  c.max_parallax_px = 3.0;
  const StereoCalibration K = calibration();
  const Rot3 R_b_c = bodyToCamera();
  const Rot3 R_kf_now = Rot3::exp(Eigen::Vector3d(0.05, -0.08, 0.1));  // body, kf <- now
  const Rot3 R_ckf_cnow = R_b_c.inverse() * R_kf_now * R_b_c;
  // Points at infinity (pure rotation): the pixel now of a direction seen at the keyframe.
  KeyframePixels px = gridPixels(12);
  std::vector<TrackObservation> obs;
  for (const auto& [id, uv] : px) {
    const Eigen::Vector3d f_kf((uv.x() - K.cx) / K.fx, (uv.y() - K.cy) / K.fy, 1.0);
    const Eigen::Vector3d f_now = R_ckf_cnow.inverse() * f_kf;
    obs.push_back({id, K.fx * f_now.x() / f_now.z() + K.cx, K.fy * f_now.y() / f_now.z() + K.cy});
  }
  KeyframePolicy policy(c, K, R_b_c);
  const KeyframeDecision with_gyro = policy.decide(obs, px, R_kf_now, 50 * kMs);
  EXPECT_LT(with_gyro.parallax_px, 1e-6);
  EXPECT_EQ(with_gyro.reason, KeyframeReason::kNone);
  EXPECT_NEAR(with_gyro.rotation_rad, R_kf_now.log().norm(), 1e-12);
  // Uncompensated, the same pixels moved by tens of pixels.
  const KeyframeDecision without = policy.decide(obs, px, Rot3(), 50 * kMs);
  EXPECT_GT(without.parallax_px, 20.0);
  EXPECT_EQ(without.reason, KeyframeReason::kParallax);
}

TEST(KeyframePolicy, RotationAtItsEdge) {
  KeyframeCriteria c;
  c.max_rotation_rad = 0.2;
  const KeyframePixels px = gridPixels(10);
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -2).normalized();
  EXPECT_EQ(reasonOf(c, seen(px, 0, 10), px, 50 * kMs, Rot3::exp(0.199 * axis)),
            KeyframeReason::kNone);
  EXPECT_EQ(reasonOf(c, seen(px, 0, 10), px, 50 * kMs, Rot3::exp(0.201 * axis)),
            KeyframeReason::kRotation);
  // Off, a fast turn makes no keyframe by itself.
  KeyframeCriteria off;
  off.min_track_fraction = 0.5;
  EXPECT_EQ(reasonOf(off, seen(px, 0, 10), px, 50 * kMs, Rot3::exp(0.5 * axis)),
            KeyframeReason::kNone);
}

TEST(KeyframePolicy, DecidesWithoutAllocatingOnceWarm) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  KeyframeCriteria c;
  c.interval_s = 0.5;
  c.min_interval_s = 0.1;
  c.min_track_fraction = 0.5;
  c.max_parallax_px = 30.0;
  c.max_rotation_rad = 0.3;
  KeyframePolicy policy(c, calibration(), bodyToCamera());
  const KeyframePixels px = gridPixels(200);
  const std::vector<TrackObservation> obs = seen(px, 0, 200, {2, 1});
  const Rot3 R = Rot3::exp(Eigen::Vector3d(0.01, 0.02, 0.0));
  policy.decide(obs, px, R, 200 * kMs);  // warm: the median's buffer grows once
  const long long before = test::operatorNewCalls();
  KeyframeReason reason = KeyframeReason::kInterval;
  for (int i = 0; i < 100; ++i) reason = policy.decide(obs, px, R, 200 * kMs).reason;
  EXPECT_EQ(test::operatorNewCalls() - before, 0);
  EXPECT_EQ(reason, KeyframeReason::kNone);
}

TEST(KeyframePolicy, RotationIsNeededOnlyWhereARuleUsesIt) {
  KeyframeCriteria c;
  c.interval_s = 0.5;
  c.min_interval_s = 0.1;
  c.min_track_fraction = 0.5;
  const StereoCalibration K = calibration();
  EXPECT_FALSE(KeyframePolicy(c, K, Rot3()).needsRotation(200 * kMs));
  c.max_rotation_rad = 0.1;
  const KeyframePolicy policy(c, K, Rot3());
  EXPECT_FALSE(policy.needsRotation(98 * kMs));
  EXPECT_TRUE(policy.needsRotation(99 * kMs));
  EXPECT_TRUE(policy.needsRotation(498 * kMs));
  EXPECT_FALSE(policy.needsRotation(499 * kMs));  // the time rule decides
}

}  // namespace
}  // namespace canopy::vio
