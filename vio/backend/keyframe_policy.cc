#include "vio/backend/keyframe_policy.h"

#include <algorithm>

#include "vio/backend/backend.h"

namespace canopy::vio {
namespace {

// Camera jitter: a frame 1 ms early still counts as on time.
constexpr std::int64_t kToleranceNs = 1'000'000;

std::int64_t toNs(double s) { return static_cast<std::int64_t>(s * 1e9); }

}  // namespace

const Eigen::Vector2d* findKeyframePixel(const KeyframePixels& pixels, std::int64_t track) {
  const auto it = std::lower_bound(
      pixels.begin(), pixels.end(), track,
      [](const std::pair<std::int64_t, Eigen::Vector2d>& p, std::int64_t id) { return p.first < id; });
  return it != pixels.end() && it->first == track ? &it->second : nullptr;
}

const char* toString(KeyframeReason reason) {
  switch (reason) {
    case KeyframeReason::kNone:
      return "none";
    case KeyframeReason::kWindowStart:
      return "window_start";
    case KeyframeReason::kInterval:
      return "interval";
    case KeyframeReason::kTrackCount:
      return "track_count";
    case KeyframeReason::kTrackLoss:
      return "track_loss";
    case KeyframeReason::kParallax:
      return "parallax";
    case KeyframeReason::kRotation:
      return "rotation";
  }
  return "unknown";
}

std::int64_t KeyframeCriteria::intervalNs() const { return toNs(interval_s) - kToleranceNs; }

std::int64_t KeyframeCriteria::earliestNs() const {
  return early() ? std::min(toNs(min_interval_s) - kToleranceNs, intervalNs()) : intervalNs();
}

KeyframePolicy::KeyframePolicy(const KeyframeCriteria& criteria, const StereoCalibration& K,
                               const Rot3& R_b_c)
    : criteria_(criteria), K_(K), R_b_c_(R_b_c) {}

KeyframeDecision KeyframePolicy::decide(const std::vector<TrackObservation>& observations,
                                        const KeyframePixels& keyframe_pixels,
                                        const Rot3& R_kf_now, std::int64_t dt_ns) {
  KeyframeDecision d;
  d.rotation_rad = R_kf_now.log().norm();
  if (dt_ns >= criteria_.intervalNs()) {
    d.reason = KeyframeReason::kInterval;
    return d;
  }
  if (!criteria_.early() || dt_ns < criteria_.earliestNs()) return d;

  // The keyframe camera's orientation from now's: R_kf_c_now = R_c_b · R_kf_now · R_b_c.
  const Eigen::Matrix3d R = R_b_c_.matrix().transpose() * R_kf_now.matrix() * R_b_c_.matrix();
  parallax_.clear();
  for (const TrackObservation& o : observations) {
    const Eigen::Vector2d* kf = findKeyframePixel(keyframe_pixels, o.track_id);
    if (kf == nullptr) continue;
    ++d.tracked;
    if (criteria_.max_parallax_px <= 0.0) continue;
    // The bearing now (K⁻¹ of the pixel, skew included), seen from the keyframe's orientation.
    const double y = (o.v_left - K_.cy) / K_.fy;
    const double x = (o.u_left - K_.cx - K_.skew * y) / K_.fx;
    const Eigen::Vector3d f = R * Eigen::Vector3d(x, y, 1.0);
    if (!(f.z() > 1e-6)) continue;  // behind the keyframe camera: no pixel to compare with
    const double u = K_.fx * f.x() / f.z() + K_.skew * f.y() / f.z() + K_.cx;
    const double v = K_.fy * f.y() / f.z() + K_.cy;
    parallax_.push_back((Eigen::Vector2d(u, v) - *kf).norm());
  }
  if (!keyframe_pixels.empty()) {
    d.track_fraction = static_cast<double>(d.tracked) / static_cast<double>(keyframe_pixels.size());
  }
  if (!parallax_.empty()) d.parallax_px = medianOfBuffer();
  if (d.tracked < criteria_.min_tracked_features) {
    d.reason = KeyframeReason::kTrackCount;
  } else if (d.track_fraction < criteria_.min_track_fraction) {
    d.reason = KeyframeReason::kTrackLoss;
  } else if (d.parallax_px > criteria_.max_parallax_px && criteria_.max_parallax_px > 0.0) {
    d.reason = KeyframeReason::kParallax;
  } else if (criteria_.max_rotation_rad > 0.0 && d.rotation_rad > criteria_.max_rotation_rad) {
    d.reason = KeyframeReason::kRotation;
  }
  return d;
}

double KeyframePolicy::medianPixelMotion(const std::vector<TrackObservation>& observations,
                                         const KeyframePixels& keyframe_pixels) {
  parallax_.clear();
  for (const TrackObservation& o : observations) {
    const Eigen::Vector2d* kf = findKeyframePixel(keyframe_pixels, o.track_id);
    if (kf != nullptr) parallax_.push_back((Eigen::Vector2d(o.u_left, o.v_left) - *kf).norm());
  }
  return medianOfBuffer();
}

double KeyframePolicy::medianOfBuffer() {
  if (parallax_.empty()) return std::nan("");
  const auto mid = parallax_.begin() + static_cast<std::ptrdiff_t>(parallax_.size() / 2);
  std::nth_element(parallax_.begin(), mid, parallax_.end());
  return *mid;
}

}  // namespace canopy::vio
