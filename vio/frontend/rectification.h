// StereoRectification: rectifies an EuRoC stereo pair (two pinhole cameras with
// radial-tangential distortion k1 k2 p1 p2, each with its T_BS) so that both images share one
// pinhole camera, the right camera sits at +x `baseline` of the left one, and a scene point
// lands on the same row in both images (Bouguet's method, cv::stereoRectify).
//
// Frames: T_b_c of a CameraSensorInfo maps raw camera points into the body (IMU) frame. The
// rectified left camera frame ("r") has the raw left camera's centre and the common rectified
// orientation; calibration().T_b_c maps r points into the body, p_b = T_b_c · p_r, which is
// what `tracks0/sensor.yaml` stores and StereoCamera expects.
//
// The remap tables are computed once at creation (fixed-point CV_16SC2, the fastest layout for
// cv::remap); rectifying an image allocates nothing when the output buffer already has the size.
#pragma once

#include <opencv2/core.hpp>

#include "core/common/expected.h"
#include "datasets/euroc/euroc_types.h"

namespace canopy::frontend {

struct RectificationParams {
  // cv::stereoRectify's free scaling: 0 keeps only valid pixels (no black borders, which would
  // otherwise give corners along the border), 1 keeps every source pixel.
  double alpha = 0.0;
};

class StereoRectification {
 public:
  // kInvalidArgument (naming the camera and the field) unless both cameras are "pinhole" with
  // "radial-tangential" (or "radtan") distortion of 4 coefficients, positive finite intrinsics,
  // the same positive resolution and rate, and a baseline of at least 1 mm.
  static Expected<StereoRectification> create(const datasets::CameraSensorInfo& left,
                                              const datasets::CameraSensorInfo& right,
                                              const RectificationParams& params = {});

  // fx, fy, cx, cy, baseline, T_b_c (body <- rectified left), resolution and rate; the comment
  // and pixel noise are left for the caller.
  const datasets::StereoTracksCalibration& calibration() const { return calibration_; }

  // Rectified image of a raw 8-bit grayscale image of the left / right camera (must have the
  // calibrated resolution; CANOPY_CHECK). `out` is reused when it already has the size.
  void rectifyLeft(const cv::Mat& raw, cv::Mat* out) const;
  void rectifyRight(const cv::Mat& raw, cv::Mat* out) const;

  // The rectified pixel of a raw pixel of the left (right = false) or right camera, through
  // the distortion model, the rectifying rotation and the rectified intrinsics.
  cv::Point2d rectifyPixel(bool right, const cv::Point2d& raw) const;

  // Rectifying rotations R_r_c (raw camera -> rectified camera of the same side).
  const cv::Matx33d& leftRotation() const { return R1_; }
  const cv::Matx33d& rightRotation() const { return R2_; }

 private:
  StereoRectification() = default;

  datasets::StereoTracksCalibration calibration_;
  cv::Matx33d K1_, K2_, R1_, R2_;
  cv::Matx34d P1_, P2_;
  cv::Mat dist1_, dist2_;
  cv::Mat map1_left_, map2_left_, map1_right_, map2_right_;
};

}  // namespace canopy::frontend
