#include "vio/frontend/frontend.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <string>

#include "core/common/check.h"

namespace canopy::frontend {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

PinholeIntrinsics intrinsicsOf(const datasets::StereoTracksCalibration& c) {
  return PinholeIntrinsics{c.fx, c.fy, c.cx, c.cy};
}

}  // namespace

Expected<StereoFrontend> StereoFrontend::create(const datasets::CameraSensorInfo& cam0,
                                                const datasets::CameraSensorInfo& cam1,
                                                const FrontendParams& params) {
  Expected<StereoRectification> rect =
      StereoRectification::create(cam0, cam1, params.rectification);
  if (!rect.isOk()) return rect.status();
  if (params.stereo.pyramid_levels > params.tracker.pyramid_levels ||
      params.stereo.klt_window > params.tracker.klt_window) {
    return Status(StatusCode::kInvalidArgument,
                  "stereo matching reuses the tracker's left pyramid: it needs a KLT window and "
                  "a number of pyramid levels no larger than the tracker's");
  }
  return StereoFrontend(std::move(rect).value(), params);
}

StereoFrontend::StereoFrontend(StereoRectification rectification, const FrontendParams& params)
    : params_(params),
      rectification_(std::move(rectification)),
      tracker_(params.tracker, intrinsicsOf(rectification_.calibration())),
      matcher_(params.stereo) {}

datasets::StereoTracksCalibration StereoFrontend::tracksCalibration() const {
  datasets::StereoTracksCalibration c = rectification_.calibration();
  c.pixel_noise_sigma = params_.pixel_noise_sigma;
  c.comment =
      "canopy_frontend: Bouguet rectification of cam0/cam1, Shi-Tomasi + pyramidal KLT with "
      "forward-backward check and essential-matrix RANSAC, left-to-right KLT stereo matching";
  return c;
}

Status StereoFrontend::checkImage(const cv::Mat& image, const char* side, std::int64_t t_ns) const {
  const datasets::StereoTracksCalibration& c = rectification_.calibration();
  if (image.type() != CV_8UC1) {
    return Status(
        StatusCode::kInvalidArgument,
        std::string(side) + " image at t " + std::to_string(t_ns) + " ns is not 8-bit grayscale");
  }
  if (image.cols != c.width || image.rows != c.height) {
    return Status(StatusCode::kInvalidArgument,
                  std::string(side) + " image at t " + std::to_string(t_ns) + " ns is " +
                      std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                      ", the calibration is for " + std::to_string(c.width) + "x" +
                      std::to_string(c.height));
  }
  return Status::ok();
}

Status StereoFrontend::process(std::int64_t t_ns, const cv::Mat& left, const cv::Mat& right,
                               datasets::StereoFrame* frame) {
  return processFrame(t_ns, left, right, nullptr, frame);
}

Status StereoFrontend::process(std::int64_t t_ns, const cv::Mat& left, const cv::Mat& right,
                               const cv::Matx33d& R_cur_prev, datasets::StereoFrame* frame) {
  return processFrame(t_ns, left, right, &R_cur_prev, frame);
}

Status StereoFrontend::processFrame(std::int64_t t_ns, const cv::Mat& left, const cv::Mat& right,
                                    const cv::Matx33d* R_cur_prev, datasets::StereoFrame* frame) {
  CANOPY_CHECK(!has_last_ || t_ns > last_t_ns_)
      << "frame time " << t_ns << " ns does not increase (last " << last_t_ns_ << " ns)";
  CANOPY_RETURN_IF_ERROR(checkImage(left, "left", t_ns));
  const bool stereo = !right.empty();
  if (stereo) CANOPY_RETURN_IF_ERROR(checkImage(right, "right", t_ns));
  last_t_ns_ = t_ns;
  has_last_ = true;
  timings_ = FrontendTimings();
  const Clock::time_point t0 = Clock::now();

  rectification_.rectifyLeft(left, &rect_left_);
  if (stereo) {
    rectification_.rectifyRight(right, &rect_right_);
    if (params_.compensate_stereo_gain) {
      const double mean_left = cv::mean(rect_left_)[0], mean_right = cv::mean(rect_right_)[0];
      if (mean_right > 1.0) rect_right_.convertTo(rect_right_, -1, mean_left / mean_right);
    }
  } else {
    rect_right_.release();
  }
  timings_.rectify_ms = msSince(t0);

  if (R_cur_prev != nullptr) {
    tracker_.process(rect_left_, *R_cur_prev);
  } else {
    tracker_.process(rect_left_);
  }
  timings_.track_ms = tracker_.stats().track_ms;
  timings_.detect_ms = tracker_.stats().detect_ms;

  const std::vector<Feature>& features = tracker_.features();
  const std::size_t n = features.size();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  if (stereo) {
    left_pts_.resize(n);
    guesses_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      left_pts_[i] = features[i].px;
      guesses_[i] = std::isnan(features[i].disparity) ? median_disparity_ : features[i].disparity;
    }
    matcher_.match(tracker_.pyramid(), rect_right_, left_pts_, guesses_, &right_pts_);
    timings_.stereo_ms = matcher_.stats().ms;
  } else {
    right_pts_.assign(n, cv::Point2f(nan, nan));
  }

  frame->t_ns = t_ns;
  frame->observations.resize(n);
  disparities_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    datasets::StereoObservation& o = frame->observations[i];
    o.track_id = features[i].id;
    o.u_left = features[i].px.x;
    o.v_left = features[i].px.y;
    const cv::Point2f& r = right_pts_[i];
    if (std::isnan(r.x)) {
      o.u_right = o.v_right = std::numeric_limits<double>::quiet_NaN();
      // A mono frame keeps the old disparity as the next guess; a failed match forgets it.
      if (stereo) tracker_.setDisparity(i, nan);
    } else {
      o.u_right = r.x;
      o.v_right = r.y;
      tracker_.setDisparity(i, features[i].px.x - r.x);
      disparities_.push_back(features[i].px.x - r.x);
    }
  }
  if (!disparities_.empty()) {
    const auto mid = disparities_.begin() + static_cast<long>(disparities_.size() / 2);
    std::nth_element(disparities_.begin(), mid, disparities_.end());
    median_disparity_ = *mid;
  }
  timings_.total_ms = msSince(t0);
  return Status::ok();
}

}  // namespace canopy::frontend
