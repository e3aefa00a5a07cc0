// StereoCalibration: the intrinsics of a rectified stereo pair. Both cameras share the
// pinhole (fx, fy, skew, cx, cy) in pixels; the right camera sits at +x `baseline` metres
// of the left one in the left camera frame (z forward, x right, y down), with the same
// orientation. A point p_c = (x, y, z) of the left camera frame projects to
//   u_left  = fx·x/z + skew·y/z + cx
//   u_right = fx·(x - baseline)/z + skew·y/z + cx
//   v       = fy·y/z + cy,
// so the disparity u_left - u_right = fx·baseline/z is positive for points in front.
#pragma once

#include <cmath>
#include <string>

#include "core/common/expected.h"

namespace canopy {

struct StereoCalibration {
  double fx = 1.0;
  double fy = 1.0;
  double skew = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  double baseline = 1.0;  // metres
  // Image size [px] when known, else 0. Pixel centres are at integer coordinates, so the
  // image spans [-0.5, width - 0.5] x [-0.5, height - 0.5]; users (the VIO back end) refuse
  // observations outside it. 0 (the default) disables that check.
  int width = 0;
  int height = 0;

  // kInvalidArgument unless fx, fy and the baseline are positive and everything is finite.
  static Expected<StereoCalibration> create(double fx, double fy, double skew, double cx, double cy,
                                            double baseline) {
    const bool finite = std::isfinite(fx) && std::isfinite(fy) && std::isfinite(skew) &&
                        std::isfinite(cx) && std::isfinite(cy) && std::isfinite(baseline);
    if (!finite || !(fx > 0.0) || !(fy > 0.0) || !(baseline > 0.0)) {
      return Status(StatusCode::kInvalidArgument,
                    "stereo calibration needs finite values and positive fx, fy, baseline; got "
                    "fx " +
                        std::to_string(fx) + ", fy " + std::to_string(fy) + ", baseline " +
                        std::to_string(baseline));
    }
    return StereoCalibration{fx, fy, skew, cx, cy, baseline, 0, 0};
  }

  // fx·baseline: disparity = fxb() / depth.
  double fxb() const { return fx * baseline; }
  // Whether (u, v) lies in the image; always true when the size is unknown.
  bool inImage(double u, double v) const {
    return (width <= 0 || (u >= -0.5 && u <= width - 0.5)) &&
           (height <= 0 || (v >= -0.5 && v <= height - 0.5));
  }
};

}  // namespace canopy
