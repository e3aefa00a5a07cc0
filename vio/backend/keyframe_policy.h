// KeyframePolicy: whether a frame becomes a keyframe, and why (issue 17, section 3). A pure
// decision on what the back end knows when a frame comes: its tracks' left pixels, the left
// pixels of the previous keyframe's tracks, the body rotation since that keyframe from the
// IMU, and the time since it.
//
// The rules, in this order (the first that holds is the reason):
//   kInterval     at least interval_s has passed (the time rule; the maximum interval);
//   before min_interval_s nothing else makes a keyframe; after it:
//   kTrackCount   fewer than min_tracked_features of the keyframe's tracks are still seen;
//   kTrackLoss    the fraction of the keyframe's tracks still seen is below min_track_fraction;
//   kParallax     the median parallax of those tracks exceeds max_parallax_px;
//   kRotation     the body turned by more than max_rotation_rad since the keyframe.
// A threshold of 0 turns its rule off; with all of them off the time rule alone decides
// (today's fixed interval). Both intervals have a 1 ms tolerance for camera jitter.
//
// Parallax is rotation-compensated, as VINS-Fusion's and Kimera's keyframe tests intend: each
// track's bearing now is rotated into the keyframe camera's orientation with the IMU's
// rotation R_kf_now (the preintegrated gyro since the keyframe) and projected again, so
// that only the translation-induced motion of the pixel counts:
//   f_now = K⁻¹ (u, v, 1),  f_kf = R_c_b · R_kf_now · R_b_c · f_now,  parallax = |π(f_kf) − u_kf|.
// Pure rotation moves every pixel but gives no parallax to triangulate from; it has its own
// rule (kRotation), since the tracks leave the image the faster for it.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "core/manifold/rot3.h"
#include "smart_factors/stereo_calibration.h"

namespace canopy::vio {

struct TrackObservation;

// The previous keyframe's left pixel (u, v) of each of its tracks, sorted by track id.
using KeyframePixels = std::vector<std::pair<std::int64_t, Eigen::Vector2d>>;
// The pixel of `track` in `pixels` (nullptr: not a track of that keyframe).
const Eigen::Vector2d* findKeyframePixel(const KeyframePixels& pixels, std::int64_t track);

enum class KeyframeReason {
  kNone,          // not a keyframe
  kWindowStart,   // the first keyframe of a window (decided by the back end)
  kInterval,
  kTrackCount,
  kTrackLoss,
  kParallax,
  kRotation,
};
constexpr std::size_t kNumKeyframeReasons = 7;
const char* toString(KeyframeReason reason);

// The keyframe rules' thresholds (BackendParams, section keyframes); 0 turns a rule off.
struct KeyframeCriteria {
  double interval_s = 0.2;
  double min_interval_s = 0.0;
  int min_tracked_features = 0;
  double min_track_fraction = 0.0;  // in [0, 1]
  double max_parallax_px = 0.0;
  double max_rotation_rad = 0.0;
  // Any rule but the time rule is on.
  bool early() const {
    return min_tracked_features > 0 || min_track_fraction > 0.0 || max_parallax_px > 0.0 ||
           max_rotation_rad > 0.0;
  }
  // The shortest time after a keyframe at which the next one can come, in ns (the tolerance
  // taken off): interval_s when only the time rule is on, else min_interval_s.
  std::int64_t earliestNs() const;
  std::int64_t intervalNs() const;
};

struct KeyframeDecision {
  KeyframeReason reason = KeyframeReason::kNone;
  bool keyframe() const { return reason != KeyframeReason::kNone; }
  // What the rules looked at (NaN when not computed: no track in common, or not needed).
  int tracked = 0;                    // keyframe tracks still seen
  double track_fraction = std::nan("");
  double parallax_px = std::nan("");  // median, rotation-compensated
  double rotation_rad = 0.0;          // |log(R_kf_now)|
};

class KeyframePolicy {
 public:
  // `K` and `R_b_c` (body <- left camera) compensate the parallax for the rotation.
  KeyframePolicy(const KeyframeCriteria& criteria, const StereoCalibration& K, const Rot3& R_b_c);

  // The decision for a frame of `observations` dt_ns after the keyframe of `keyframe_pixels`;
  // R_kf_now: the body rotation from that keyframe to now (identity when unknown). Reuses
  // its buffer: no allocation once it has held the largest frame.
  KeyframeDecision decide(const std::vector<TrackObservation>& observations,
                          const KeyframePixels& keyframe_pixels, const Rot3& R_kf_now,
                          std::int64_t dt_ns);
  // Whether decide() at dt_ns after the keyframe looks at R_kf_now (the caller may skip
  // integrating the gyro otherwise).
  bool needsRotation(std::int64_t dt_ns) const {
    return (criteria_.max_parallax_px > 0.0 || criteria_.max_rotation_rad > 0.0) &&
           dt_ns >= criteria_.earliestNs() && dt_ns < criteria_.intervalNs();
  }
  const KeyframeCriteria& criteria() const { return criteria_; }
  // The median left-pixel motion (not rotation-compensated) of the tracks in `observations`
  // also in `keyframe_pixels`; NaN when there are none. In decide()'s buffer: no allocation
  // once it has held the largest frame.
  double medianPixelMotion(const std::vector<TrackObservation>& observations,
                           const KeyframePixels& keyframe_pixels);

 private:
  // The median of parallax_ (reordered); NaN when empty.
  double medianOfBuffer();

  KeyframeCriteria criteria_;
  StereoCalibration K_;
  Rot3 R_b_c_;
  std::vector<double> parallax_;  // scratch for the median (nth_element)
};

}  // namespace canopy::vio
