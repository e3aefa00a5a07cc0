// Rectification of the EuRoC stereo pair: every rectified pixel must be the rectified pinhole
// projection (tracks0 calibration, StereoCamera) of the point whose raw pixel it came from, with
// both images on the same row; the remap tables must move image content there too; bad
// calibrations are refused with messages naming the camera and field. Also: StereoFrontend on
// bad images and mono frames.
#include "vio/frontend/rectification.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "smart_factors/stereo_camera.h"
#include "vio/frontend/frontend.h"

namespace canopy::frontend {
namespace {

// The official EuRoC calibration (cam0/cam1 sensor.yaml of every sequence).
datasets::CameraSensorInfo eurocCam(int index) {
  datasets::CameraSensorInfo c;
  Eigen::Matrix4d T;
  if (index == 0) {
    T << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008,
        0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797,
        0.999660727178, 0.00981073058949, 0, 0, 0, 1;
    c.intrinsics << 458.654, 457.296, 367.215, 248.375;
    c.distortion_coefficients = {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05};
  } else {
    T << 0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556, 0.999598781151,
        0.0130119051815, 0.0251588363115, 0.0453689425024, -0.0253898008918, 0.0179005838253,
        0.999517347078, 0.00786212447038, 0, 0, 0, 1;
    c.intrinsics << 457.587, 456.134, 379.999, 255.238;
    c.distortion_coefficients = {-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05};
  }
  // The yaml rotations are orthonormal to ~1e-9 only; project them as the reader does.
  c.T_b_c = Pose3(Rot3::fromApproximateMatrix(T.topLeftCorner<3, 3>()), T.topRightCorner<3, 1>());
  c.rate_hz = 20.0;
  c.width = 752;
  c.height = 480;
  c.camera_model = "pinhole";
  c.distortion_model = "radial-tangential";
  return c;
}

// Raw pixel of a camera-frame point: pinhole with radial-tangential distortion (k1, k2, p1, p2),
// written out here independently of OpenCV.
Eigen::Vector2d projectRaw(const datasets::CameraSensorInfo& c, const Eigen::Vector3d& p) {
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double k1 = c.distortion_coefficients[0], k2 = c.distortion_coefficients[1];
  const double p1 = c.distortion_coefficients[2], p2 = c.distortion_coefficients[3];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  return {c.intrinsics[0] * xd + c.intrinsics[2], c.intrinsics[1] * yd + c.intrinsics[3]};
}

bool inImage(const Eigen::Vector2d& px, double margin) {
  return px.x() > margin && px.y() > margin && px.x() < 751.0 - margin && px.y() < 479.0 - margin;
}

StereoCalibration stereoOf(const datasets::StereoTracksCalibration& c) {
  return StereoCalibration::create(c.fx, c.fy, 0.0, c.cx, c.cy, c.baseline).value();
}

TEST(StereoRectification, EurocCalibrationIsSensible) {
  const datasets::CameraSensorInfo cam0 = eurocCam(0), cam1 = eurocCam(1);
  const StereoRectification rect = StereoRectification::create(cam0, cam1).value();
  const datasets::StereoTracksCalibration& c = rect.calibration();
  // Baseline = distance between the camera centres (README: about 0.110 m).
  EXPECT_NEAR(c.baseline, (cam1.T_b_c.translation() - cam0.T_b_c.translation()).norm(), 1e-9);
  EXPECT_NEAR(c.baseline, 0.110, 0.001);
  EXPECT_DOUBLE_EQ(c.fx, c.fy);
  EXPECT_GT(c.fx, 350.0);
  EXPECT_LT(c.fx, 470.0);
  EXPECT_EQ(c.width, 752);
  EXPECT_EQ(c.height, 480);
  EXPECT_DOUBLE_EQ(c.rate_hz, 20.0);
  // The rectified left camera sits at the raw left camera, rotated by less than 2 degrees.
  EXPECT_TRUE(c.T_b_c.translation().isApprox(cam0.T_b_c.translation(), 1e-12));
  const double angle = (cam0.T_b_c.rotation().inverse() * c.T_b_c.rotation()).log().norm();
  EXPECT_LT(angle, 2.0 * M_PI / 180.0);
  EXPECT_GT(angle, 0.0);
  // The right camera lies along +x of the rectified left camera.
  const Eigen::Vector3d right_in_rect = c.T_b_c.inverse() * cam1.T_b_c.translation();
  EXPECT_NEAR(right_in_rect.x(), c.baseline, 1e-9);
  EXPECT_NEAR(right_in_rect.y(), 0.0, 1e-9);
  EXPECT_NEAR(right_in_rect.z(), 0.0, 1e-9);
}

TEST(StereoRectification, RectifiedPixelsAreTheRectifiedProjection) {
  const datasets::CameraSensorInfo cam0 = eurocCam(0), cam1 = eurocCam(1);
  const StereoRectification rect = StereoRectification::create(cam0, cam1).value();
  const StereoCamera camera(stereoOf(rect.calibration()), rect.calibration().T_b_c);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> lateral(-1.0, 1.0), depth(1.0, 8.0);
  int checked = 0;
  double worst = 0.0;
  for (int i = 0; i < 2000; ++i) {
    // A point in front of cam0, in the body frame.
    const double z = depth(rng);
    const Eigen::Vector3d p_c0(lateral(rng) * z * 0.8, lateral(rng) * z * 0.5, z);
    const Eigen::Vector3d p_b = cam0.T_b_c * p_c0;
    const Eigen::Vector2d raw0 = projectRaw(cam0, p_c0);
    const Eigen::Vector2d raw1 = projectRaw(cam1, cam1.T_b_c.inverse() * p_b);
    if (!inImage(raw0, 20.0) || !inImage(raw1, 20.0)) continue;
    StereoMeasurement expected;
    ASSERT_TRUE(camera.project(Pose3(), p_b, &expected));
    const cv::Point2d l = rect.rectifyPixel(false, cv::Point2d(raw0.x(), raw0.y()));
    const cv::Point2d r = rect.rectifyPixel(true, cv::Point2d(raw1.x(), raw1.y()));
    worst = std::max({worst, std::abs(l.x - expected[0]), std::abs(r.x - expected[1]),
                      std::abs(l.y - expected[2]), std::abs(r.y - expected[2])});
    ++checked;
  }
  EXPECT_GT(checked, 500);
  EXPECT_LT(worst, 1e-3) << "px, over " << checked << " points";
}

// Intensity-weighted centroid of the pixels above `floor` within `radius` of `guess`.
cv::Point2d centroid(const cv::Mat& img, const cv::Point2d& guess, int radius, double floor) {
  double sw = 0.0, sx = 0.0, sy = 0.0;
  for (int y = static_cast<int>(guess.y) - radius; y <= static_cast<int>(guess.y) + radius; ++y) {
    for (int x = static_cast<int>(guess.x) - radius; x <= static_cast<int>(guess.x) + radius; ++x) {
      const double w = std::max(0.0, img.at<unsigned char>(y, x) - floor);
      sw += w;
      sx += w * x;
      sy += w * y;
    }
  }
  return sw > 0.0 ? cv::Point2d(sx / sw, sy / sw) : cv::Point2d(-1.0, -1.0);
}

// A Gaussian blob drawn at a raw pixel must land at the rectified projection after remap.
TEST(StereoRectification, RemapMovesImageContentToTheRectifiedPixel) {
  const datasets::CameraSensorInfo cam0 = eurocCam(0), cam1 = eurocCam(1);
  const StereoRectification rect = StereoRectification::create(cam0, cam1).value();
  const StereoCamera camera(stereoOf(rect.calibration()), rect.calibration().T_b_c);
  const Eigen::Vector3d points_c0[] = {{0.0, 0.0, 3.0}, {-1.2, 0.8, 4.0}, {1.5, -0.9, 3.5}};
  for (const Eigen::Vector3d& p_c0 : points_c0) {
    const Eigen::Vector3d p_b = cam0.T_b_c * p_c0;
    const Eigen::Vector2d raw[2] = {projectRaw(cam0, p_c0),
                                    projectRaw(cam1, cam1.T_b_c.inverse() * p_b)};
    StereoMeasurement z;
    ASSERT_TRUE(camera.project(Pose3(), p_b, &z));
    for (int side = 0; side < 2; ++side) {
      cv::Mat img(480, 752, CV_8UC1);
      for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < img.cols; ++x) {
          const double d2 =
              (x - raw[side].x()) * (x - raw[side].x()) + (y - raw[side].y()) * (y - raw[side].y());
          img.at<unsigned char>(y, x) =
              cv::saturate_cast<unsigned char>(250.0 * std::exp(-d2 / 8.0));
        }
      }
      cv::Mat out;
      if (side == 0) {
        rect.rectifyLeft(img, &out);
      } else {
        rect.rectifyRight(img, &out);
      }
      const cv::Point2d expected(side == 0 ? z[0] : z[1], z[2]);
      const cv::Point2d got = centroid(out, expected, 8, 5.0);
      EXPECT_NEAR(got.x, expected.x, 0.15) << "side " << side;
      EXPECT_NEAR(got.y, expected.y, 0.15) << "side " << side;
    }
  }
}

TEST(StereoRectification, RefusesBadCalibrations) {
  const datasets::CameraSensorInfo good0 = eurocCam(0), good1 = eurocCam(1);
  auto expectError = [&](const datasets::CameraSensorInfo& a, const datasets::CameraSensorInfo& b,
                         const std::string& needle) {
    Expected<StereoRectification> r = StereoRectification::create(a, b);
    ASSERT_FALSE(r.isOk()) << needle;
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(r.status().message().find(needle), std::string::npos) << r.status().message();
  };
  datasets::CameraSensorInfo c = good0;
  c.camera_model = "omni";
  expectError(c, good1, "cam0 (left): camera_model");
  c = good1;
  c.distortion_model = "equidistant";
  expectError(good0, c, "cam1 (right): distortion_model");
  c = good0;
  c.distortion_coefficients.pop_back();
  expectError(c, good1, "distortion_coefficients has 3 values");
  c = good0;
  c.intrinsics[0] = 0.0;
  expectError(c, good1, "fu, fv must be positive");
  c = good1;
  c.width = 640;
  expectError(good0, c, "resolutions differ");
  expectError(good0, good0, "baseline below 1 mm");
  expectError(good1, good0, "not to the right of cam0");
}

// StereoFrontend::process refuses images of the wrong size or type without touching its state,
// and a frame without a right image is tracked with NaN right pixels.
TEST(StereoFrontend, BadImagesAreRefusedAndMonoFramesTracked) {
  StereoFrontend fe = StereoFrontend::create(eurocCam(0), eurocCam(1)).value();
  cv::Mat img(480, 752, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(img, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0);
  datasets::StereoFrame frame;
  const Status small = fe.process(100, cv::Mat(240, 376, CV_8UC1, cv::Scalar(0)), img, &frame);
  EXPECT_EQ(small.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(small.message().find("left image at t 100 ns is 376x240"), std::string::npos)
      << small.message();
  const Status color = fe.process(100, img, cv::Mat(480, 752, CV_8UC3), &frame);
  EXPECT_NE(color.message().find("right image at t 100 ns is not 8-bit grayscale"),
            std::string::npos)
      << color.message();
  EXPECT_EQ(fe.tracker().nextId(), 0);  // nothing was tracked
  // The same time is still accepted: the refused calls left no trace.
  ASSERT_TRUE(fe.process(100, img, cv::Mat(), &frame).isOk());
  EXPECT_EQ(frame.t_ns, 100);
  ASSERT_GT(frame.observations.size(), 50u);
  for (const datasets::StereoObservation& o : frame.observations) EXPECT_FALSE(o.hasRight());
  ASSERT_TRUE(fe.process(200, img, img, &frame).isOk());
  EXPECT_EQ(fe.matcher().stats().attempted, static_cast<int>(frame.observations.size()));
}

}  // namespace
}  // namespace canopy::frontend
