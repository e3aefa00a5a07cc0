#include "vio/frontend/stereo_matcher.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <opencv2/video/tracking.hpp>

#include "core/common/check.h"

namespace canopy::frontend {

StereoMatcher::StereoMatcher(const StereoMatcherParams& params) : params_(params) {
  CANOPY_CHECK(params.klt_window >= 3 && params.pyramid_levels >= 0) << "bad KLT window/levels";
  CANOPY_CHECK(params.min_disparity >= 0.0 && params.max_disparity > params.min_disparity)
      << "disparity range [" << params.min_disparity << ", " << params.max_disparity
      << "] is empty";
}

void StereoMatcher::match(const std::vector<cv::Mat>& left_pyramid, const cv::Mat& right_image,
                          const std::vector<cv::Point2f>& left,
                          const std::vector<float>& disparity_guess,
                          std::vector<cv::Point2f>* right) {
  CANOPY_CHECK(disparity_guess.size() == left.size()) << "one disparity guess per feature";
  const auto t0 = std::chrono::steady_clock::now();
  stats_ = StereoMatchStats();
  const std::size_t n = left.size();
  stats_.attempted = static_cast<int>(n);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  right->resize(n);
  if (n == 0) return;

  const cv::Size win(params_.klt_window, params_.klt_window);
  cv::buildOpticalFlowPyramid(right_image, right_pyramid_, win, params_.pyramid_levels, true);
  for (std::size_t i = 0; i < n; ++i) {
    const float d = std::isnan(disparity_guess[i]) ? static_cast<float>(params_.default_disparity)
                                                   : disparity_guess[i];
    (*right)[i] = cv::Point2f(left[i].x - d, left[i].y);
  }
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  params_.klt_max_iterations, params_.klt_epsilon);
  cv::calcOpticalFlowPyrLK(left_pyramid, right_pyramid_, left, *right, status_, err_, win,
                           params_.pyramid_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  // Checks that need no second KLT first; the right-to-left flow only for the survivors.
  const float w = static_cast<float>(right_image.cols), h = static_cast<float>(right_image.rows);
  candidates_.clear();
  fwd_.clear();
  back_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    cv::Point2f& r = (*right)[i];
    const double disparity = left[i].x - r.x;
    if (!status_[i] || !(r.x >= 0.0f && r.y >= 0.0f && r.x <= w - 1.0f && r.y <= h - 1.0f)) {
      ++stats_.lost_klt;
    } else if (std::abs(r.y - left[i].y) > params_.max_row_error) {
      ++stats_.lost_row;
    } else if (disparity < params_.min_disparity || disparity > params_.max_disparity) {
      ++stats_.lost_disparity;
    } else {
      candidates_.push_back(static_cast<int>(i));
      fwd_.push_back(r);
      back_.push_back(left[i]);
      continue;
    }
    r = cv::Point2f(nan, nan);
  }
  if (!candidates_.empty()) {
    cv::calcOpticalFlowPyrLK(right_pyramid_, left_pyramid, fwd_, back_, back_status_, err_, win,
                             params_.pyramid_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  }
  const double fb2 = params_.fb_threshold * params_.fb_threshold;
  for (std::size_t k = 0; k < candidates_.size(); ++k) {
    const std::size_t i = static_cast<std::size_t>(candidates_[k]);
    const cv::Point2f b = back_[k] - left[i];
    if (!back_status_[k] || b.dot(b) > fb2) {
      ++stats_.lost_fb;
      (*right)[i] = cv::Point2f(nan, nan);
    } else {
      ++stats_.matched;
    }
  }
  stats_.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace canopy::frontend
