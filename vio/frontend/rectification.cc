#include "vio/frontend/rectification.h"

#include <Eigen/Core>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/common/check.h"
#include "core/manifold/rot3.h"

namespace canopy::frontend {
namespace {

Status invalid(const std::string& camera, const std::string& what) {
  return Status(StatusCode::kInvalidArgument, camera + ": " + what);
}

Status validateCamera(const datasets::CameraSensorInfo& cam, const std::string& name) {
  if (cam.camera_model != "pinhole") {
    return invalid(name, "camera_model '" + cam.camera_model + "' is not supported (pinhole only)");
  }
  if (cam.distortion_model != "radial-tangential" && cam.distortion_model != "radtan") {
    return invalid(name, "distortion_model '" + cam.distortion_model +
                             "' is not supported (radial-tangential only)");
  }
  if (cam.distortion_coefficients.size() != 4) {
    return invalid(name, "distortion_coefficients has " +
                             std::to_string(cam.distortion_coefficients.size()) +
                             " values, expected 4 (k1 k2 p1 p2)");
  }
  for (double d : cam.distortion_coefficients) {
    if (!std::isfinite(d)) return invalid(name, "distortion_coefficients are not finite");
  }
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(cam.intrinsics[i])) return invalid(name, "intrinsics are not finite");
  }
  if (!(cam.intrinsics[0] > 0.0) || !(cam.intrinsics[1] > 0.0)) {
    return invalid(name, "intrinsics fu, fv must be positive");
  }
  if (cam.width <= 0 || cam.height <= 0) {
    return invalid(name, "resolution must be positive, got [" + std::to_string(cam.width) + ", " +
                             std::to_string(cam.height) + "]");
  }
  return Status::ok();
}

cv::Matx33d cameraMatrix(const Eigen::Vector4d& k) {
  return cv::Matx33d(k[0], 0.0, k[2], 0.0, k[1], k[3], 0.0, 0.0, 1.0);
}

cv::Mat distortion(const std::vector<double>& d) {
  cv::Mat out(1, 4, CV_64F);
  for (int i = 0; i < 4; ++i) out.at<double>(0, i) = d[static_cast<std::size_t>(i)];
  return out;
}

}  // namespace

Expected<StereoRectification> StereoRectification::create(const datasets::CameraSensorInfo& left,
                                                          const datasets::CameraSensorInfo& right,
                                                          const RectificationParams& params) {
  CANOPY_RETURN_IF_ERROR(validateCamera(left, "cam0 (left)"));
  CANOPY_RETURN_IF_ERROR(validateCamera(right, "cam1 (right)"));
  if (left.width != right.width || left.height != right.height) {
    return Status(StatusCode::kInvalidArgument,
                  "cam0 and cam1 resolutions differ: [" + std::to_string(left.width) + ", " +
                      std::to_string(left.height) + "] and [" + std::to_string(right.width) + ", " +
                      std::to_string(right.height) + "]");
  }
  // T_c1_c0 maps left-camera points into the right camera: cv::stereoRectify's (R, T).
  const Pose3 T_c1_c0 = right.T_b_c.inverse() * left.T_b_c;
  if (T_c1_c0.translation().norm() < 1e-3) {
    return Status(StatusCode::kInvalidArgument,
                  "cam0 and cam1 T_BS give a baseline below 1 mm: not a stereo pair");
  }
  StereoRectification rect;
  rect.K1_ = cameraMatrix(left.intrinsics);
  rect.K2_ = cameraMatrix(right.intrinsics);
  rect.dist1_ = distortion(left.distortion_coefficients);
  rect.dist2_ = distortion(right.distortion_coefficients);
  cv::Matx33d R;
  cv::Vec3d T;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = T_c1_c0.rotation().matrix()(r, c);
    T[r] = T_c1_c0.translation()[r];
  }
  const cv::Size size(left.width, left.height);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(rect.K1_, rect.dist1_, rect.K2_, rect.dist2_, size, R, T, R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, params.alpha, size);
  rect.R1_ = cv::Matx33d(R1);
  rect.R2_ = cv::Matx33d(R2);
  rect.P1_ = cv::Matx34d(P1);
  rect.P2_ = cv::Matx34d(P2);

  // P2 = K_rect [I | (-baseline, 0, 0)], so P2(0,3) = -fx·baseline.
  const double baseline = -rect.P2_(0, 3) / rect.P2_(0, 0);
  if (!(baseline > 0.0)) {
    return Status(StatusCode::kInvalidArgument,
                  "cam1 is not to the right of cam0 after rectification (baseline " +
                      std::to_string(baseline) + " m); swap the cameras");
  }
  datasets::StereoTracksCalibration& cal = rect.calibration_;
  cal.fx = rect.P1_(0, 0);
  cal.fy = rect.P1_(1, 1);
  cal.cx = rect.P1_(0, 2);
  cal.cy = rect.P1_(1, 2);
  cal.baseline = baseline;
  cal.width = left.width;
  cal.height = left.height;
  cal.rate_hz = left.rate_hz;
  // p_r = R1 · p_c0, so T_b_r = T_b_c0 · (R1ᵀ, 0).
  Eigen::Matrix3d R_r_c0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R_r_c0(r, c) = rect.R1_(r, c);
  }
  cal.T_b_c =
      left.T_b_c * Pose3(Rot3::fromApproximateMatrix(R_r_c0.transpose()), Eigen::Vector3d::Zero());

  cv::initUndistortRectifyMap(rect.K1_, rect.dist1_, rect.R1_, rect.P1_, size, CV_16SC2,
                              rect.map1_left_, rect.map2_left_);
  cv::initUndistortRectifyMap(rect.K2_, rect.dist2_, rect.R2_, rect.P2_, size, CV_16SC2,
                              rect.map1_right_, rect.map2_right_);
  return rect;
}

void StereoRectification::rectifyLeft(const cv::Mat& raw, cv::Mat* out) const {
  CANOPY_CHECK(raw.cols == calibration_.width && raw.rows == calibration_.height)
      << "left image is " << raw.cols << "x" << raw.rows << ", calibrated for "
      << calibration_.width << "x" << calibration_.height;
  cv::remap(raw, *out, map1_left_, map2_left_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

void StereoRectification::rectifyRight(const cv::Mat& raw, cv::Mat* out) const {
  CANOPY_CHECK(raw.cols == calibration_.width && raw.rows == calibration_.height)
      << "right image is " << raw.cols << "x" << raw.rows << ", calibrated for "
      << calibration_.width << "x" << calibration_.height;
  cv::remap(raw, *out, map1_right_, map2_right_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

cv::Point2d StereoRectification::rectifyPixel(bool right, const cv::Point2d& raw) const {
  // The default 5 fixed-point iterations leave ~0.1 px at EuRoC's corners (k1 = -0.28).
  const cv::TermCriteria kCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-12);
  std::vector<cv::Point2d> in{raw}, out;
  if (right) {
    cv::undistortPoints(in, out, K2_, dist2_, R2_, P2_, kCriteria);
  } else {
    cv::undistortPoints(in, out, K1_, dist1_, R1_, P1_, kCriteria);
  }
  return out[0];
}

}  // namespace canopy::frontend
