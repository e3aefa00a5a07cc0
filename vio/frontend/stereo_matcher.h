// StereoMatcher: finds each left feature of a rectified stereo pair in the right image with
// pyramidal Lucas-Kanade from left to right, then checks the match: KLT converged, the row
// differs by at most `max_row_error` px (rectified: a true match lies on the same row), the
// disparity u_left - u_right lies in [min_disparity, max_disparity], and (for the matches that
// pass these) the right-to-left flow comes back within `fb_threshold` px. Unmatched features get
// a NaN right pixel.
//
// The left pyramid is the tracker's (FeatureTracker::pyramid()); the right pyramid is a member
// rebuilt into the same buffers every frame.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace canopy::frontend {

struct StereoMatcherParams {
  int klt_window = 15;  // px, square
  int pyramid_levels = 3;
  int klt_max_iterations = 20;
  double klt_epsilon = 0.01;
  double fb_threshold = 1.0;        // px, left -> right -> left
  double max_row_error = 1.0;       // px
  double min_disparity = 0.0;       // px; negative disparities are never valid
  double max_disparity = 150.0;     // px (EuRoC: fx·b ≈ 48 px·m, so depth ≥ 0.32 m)
  double default_disparity = 10.0;  // px, the starting guess of features with no earlier match
};

struct StereoMatchStats {
  int attempted = 0;
  int matched = 0;
  int lost_klt = 0;        // did not converge or left the image
  int lost_fb = 0;         // right-to-left check
  int lost_row = 0;        // off the epipolar row
  int lost_disparity = 0;  // outside the disparity range
  double ms = 0.0;         // right pyramid + matching
};

class StereoMatcher {
 public:
  explicit StereoMatcher(const StereoMatcherParams& params);

  // `left_pyramid`: of the left image, built with the same window and at least as many levels.
  // `disparity_guess[i]` (NaN: default_disparity) starts the search at u - guess. Writes
  // right[i] (NaN, NaN when unmatched); left, guesses and right have the same size.
  void match(const std::vector<cv::Mat>& left_pyramid, const cv::Mat& right_image,
             const std::vector<cv::Point2f>& left, const std::vector<float>& disparity_guess,
             std::vector<cv::Point2f>* right);

  const StereoMatchStats& stats() const { return stats_; }
  const StereoMatcherParams& params() const { return params_; }

 private:
  StereoMatcherParams params_;
  StereoMatchStats stats_;
  std::vector<cv::Mat> right_pyramid_;
  std::vector<int> candidates_;  // features that passed the one-way checks
  std::vector<cv::Point2f> fwd_, back_;
  std::vector<unsigned char> status_, back_status_;
  std::vector<float> err_;
};

}  // namespace canopy::frontend
