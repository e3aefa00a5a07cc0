// StereoFrontend: raw EuRoC stereo images in, one `tracks0` frame out (DESIGN.md, "File
// formats"): rectification (rectification.h), mono tracking on the rectified left image
// (feature_tracker.h) and left-to-right matching (stereo_matcher.h). Observations are in
// rectified pixels; a feature without a right match (or a frame with no right image) has NaN
// right pixels, and its track goes on.
//
//   Expected<StereoFrontend> fe = StereoFrontend::create(cam0, cam1, FrontendParams());
//   datasets::StereoFrame frame;
//   fe->process(t_ns, left_raw, right_raw, &frame);   // right_raw may be empty (mono frame)
#pragma once

#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "core/common/expected.h"
#include "datasets/euroc/euroc_types.h"
#include "vio/frontend/feature_tracker.h"
#include "vio/frontend/rectification.h"
#include "vio/frontend/stereo_matcher.h"

namespace canopy::frontend {

struct FrontendParams {
  RectificationParams rectification;
  TrackerParams tracker;
  StereoMatcherParams stereo;
  // Scale the rectified right image so its mean intensity matches the left one before stereo
  // matching: KLT assumes equal brightness, and EuRoC's two cameras differ by ~10% in gain.
  bool compensate_stereo_gain = true;
  // Written to tracks0/sensor.yaml as pixel_noise_sigma [px].
  double pixel_noise_sigma = 1.0;
};

// Wall time of the last process() call [ms].
struct FrontendTimings {
  double rectify_ms = 0.0;
  double track_ms = 0.0;   // pyramid, KLT, forward-backward, RANSAC
  double detect_ms = 0.0;  // new corners
  double stereo_ms = 0.0;  // right pyramid and matching
  double total_ms = 0.0;
};

class StereoFrontend {
 public:
  // Fails (kInvalidArgument, naming the camera and field) when the pair cannot be rectified.
  static Expected<StereoFrontend> create(const datasets::CameraSensorInfo& cam0,
                                         const datasets::CameraSensorInfo& cam1,
                                         const FrontendParams& params = {});

  // One stereo frame: `left` and (when not empty) `right` are raw 8-bit grayscale images of the
  // calibrated size (kInvalidArgument otherwise; the frame is then not processed and the
  // tracker state is unchanged). Timestamps must increase (CANOPY_CHECK).
  Status process(std::int64_t t_ns, const cv::Mat& left, const cv::Mat& right,
                 datasets::StereoFrame* frame);
  // The same with a rotation prior for the tracking: R_cur_prev rotates points of the
  // previous frame's rectified left camera into this frame's (p_cur = R_cur_prev · p_prev),
  // e.g. the integrated gyro conjugated by the rectified T_b_c (tracksCalibration().T_b_c):
  // R_cur_prev = R_b_cᵀ · ΔR_bᵀ · R_b_c with ΔR_b = R_w_b(prev)ᵀ R_w_b(cur).
  Status process(std::int64_t t_ns, const cv::Mat& left, const cv::Mat& right,
                 const cv::Matx33d& R_cur_prev, datasets::StereoFrame* frame);

  // The rectified calibration with the comment and pixel noise filled in, for tracks0/sensor.yaml.
  datasets::StereoTracksCalibration tracksCalibration() const;
  const StereoRectification& rectification() const { return rectification_; }
  const FeatureTracker& tracker() const { return tracker_; }
  const StereoMatcher& matcher() const { return matcher_; }
  const FrontendTimings& timings() const { return timings_; }
  // Rectified images of the last frame (the right one is empty on a mono frame).
  const cv::Mat& rectifiedLeft() const { return rect_left_; }
  const cv::Mat& rectifiedRight() const { return rect_right_; }

 private:
  StereoFrontend(StereoRectification rectification, const FrontendParams& params);
  Status checkImage(const cv::Mat& image, const char* side, std::int64_t t_ns) const;
  Status processFrame(std::int64_t t_ns, const cv::Mat& left, const cv::Mat& right,
                      const cv::Matx33d* R_cur_prev, datasets::StereoFrame* frame);

  FrontendParams params_;
  StereoRectification rectification_;
  FeatureTracker tracker_;
  StereoMatcher matcher_;
  FrontendTimings timings_;
  std::int64_t last_t_ns_ = 0;
  bool has_last_ = false;
  cv::Mat rect_left_, rect_right_;
  std::vector<cv::Point2f> left_pts_, right_pts_;
  std::vector<float> guesses_;
  std::vector<float> disparities_;  // of the last matches, for their median
  // Starting disparity of features never matched: the median of the last frame's matches.
  float median_disparity_ = std::numeric_limits<float>::quiet_NaN();
};

}  // namespace canopy::frontend
