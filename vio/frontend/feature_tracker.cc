#include "vio/frontend/feature_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "core/common/check.h"

namespace canopy::frontend {
namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

bool inside(const cv::Point2f& p, const cv::Size& size, float margin) {
  return p.x >= margin && p.y >= margin && p.x <= static_cast<float>(size.width) - 1.0f - margin &&
         p.y <= static_cast<float>(size.height) - 1.0f - margin;
}

}  // namespace

FeatureTracker::FeatureTracker(const TrackerParams& params, const PinholeIntrinsics& intrinsics)
    : params_(params),
      intrinsics_(intrinsics),
      K_(intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy, intrinsics.cy, 0.0, 0.0, 1.0) {
  CANOPY_CHECK(params.max_features > 0 && params.grid_cols > 0 && params.grid_rows > 0)
      << "tracker needs positive max_features and grid size";
  CANOPY_CHECK(params.min_distance >= 1.0) << "min_distance must be at least 1 px";
  CANOPY_CHECK(params.klt_window >= 3 && params.pyramid_levels >= 0) << "bad KLT window/levels";
  features_.reserve(static_cast<std::size_t>(2 * params.max_features));
}

void FeatureTracker::setDisparity(std::size_t index, float disparity) {
  CANOPY_CHECK(index < features_.size()) << "feature index " << index << " out of range";
  features_[index].disparity = disparity;
}

void FeatureTracker::process(const cv::Mat& image) { processImage(image, nullptr); }

void FeatureTracker::process(const cv::Mat& image, const cv::Matx33d& R_cur_prev) {
  processImage(image, &R_cur_prev);
}

void FeatureTracker::processImage(const cv::Mat& image, const cv::Matx33d* R_cur_prev) {
  CANOPY_CHECK(image.type() == CV_8UC1) << "tracker needs an 8-bit grayscale image";
  CANOPY_CHECK(image_size_.empty() || image.size() == image_size_)
      << "image size changed from " << image_size_.width << "x" << image_size_.height << " to "
      << image.cols << "x" << image.rows;
  image_size_ = image.size();
  stats_ = TrackerStats();

  const Clock::time_point t0 = Clock::now();
  std::swap(prev_pyramid_, cur_pyramid_);
  const cv::Size win(params_.klt_window, params_.klt_window);
  // Mat::create inside reuses the buffers of two frames ago (same sizes).
  cv::buildOpticalFlowPyramid(image, cur_pyramid_, win, params_.pyramid_levels, true);
  if (!features_.empty() && !prev_pyramid_.empty()) {
    track(R_cur_prev);
    rejectWithRansac();
  }
  stats_.tracked = static_cast<int>(features_.size());
  stats_.track_ms = msSince(t0);

  const Clock::time_point t1 = Clock::now();
  const bool first = next_id_ == 0;
  if (first || static_cast<double>(features_.size()) <
                   params_.redetect_fraction * static_cast<double>(params_.max_features)) {
    stats_.detection_run = true;
    detect(image);
  }
  stats_.detect_ms = msSince(t1);
}

void FeatureTracker::compact(const std::vector<unsigned char>& keep) {
  std::size_t out = 0;
  for (std::size_t i = 0; i < features_.size(); ++i) {
    if (!keep[i]) continue;
    features_[out] = features_[i];
    prev_pts_[out] = prev_pts_[i];
    cur_pts_[out] = cur_pts_[i];
    ++out;
  }
  features_.resize(out);
  prev_pts_.resize(out);
  cur_pts_.resize(out);
}

void FeatureTracker::track(const cv::Matx33d* R_cur_prev) {
  const std::size_t n = features_.size();
  prev_pts_.resize(n);
  for (std::size_t i = 0; i < n; ++i) prev_pts_[i] = features_[i].px;
  cur_pts_ = prev_pts_;  // initial flow: none, or the rotation's homography
  if (R_cur_prev != nullptr) {
    const cv::Matx33d H = K_ * *R_cur_prev * K_.inv();
    for (cv::Point2f& p : cur_pts_) {
      const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
      // Behind the camera or at infinity: no prediction for this one.
      if (q[2] > 1e-9) {
        p = cv::Point2f(static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2]));
      }
    }
  }
  const cv::Size win(params_.klt_window, params_.klt_window);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS,
                                  params_.klt_max_iterations, params_.klt_epsilon);
  cv::calcOpticalFlowPyrLK(prev_pyramid_, cur_pyramid_, prev_pts_, cur_pts_, status_, err_, win,
                           params_.pyramid_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  // Backwards from where the features landed, starting at their old position.
  back_pts_ = prev_pts_;
  cv::calcOpticalFlowPyrLK(cur_pyramid_, prev_pyramid_, cur_pts_, back_pts_, back_status_, err_,
                           win, params_.pyramid_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
  keep_.assign(n, 0);
  const float margin = 1.0f;
  const double fb2 = params_.fb_threshold * params_.fb_threshold;
  for (std::size_t i = 0; i < n; ++i) {
    if (!status_[i] || !inside(cur_pts_[i], image_size_, margin)) {
      ++stats_.lost_klt;
      continue;
    }
    const cv::Point2f d = back_pts_[i] - prev_pts_[i];
    if (!back_status_[i] || d.dot(d) > fb2) {
      ++stats_.lost_fb;
      continue;
    }
    keep_[i] = 1;
  }
  compact(keep_);
  for (std::size_t i = 0; i < features_.size(); ++i) {
    features_[i].px = cur_pts_[i];
    ++features_[i].length;
  }
}

void FeatureTracker::rejectWithRansac() {
  const std::size_t n = features_.size();
  if (static_cast<int>(n) < std::max(params_.ransac_min_tracks, 5)) return;
  // The median flow: below ransac_min_flow the translation direction is undetermined and
  // RANSAC would fit noise.
  err_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const cv::Point2f d = cur_pts_[i] - prev_pts_[i];
    err_[i] = std::sqrt(d.dot(d));
  }
  std::nth_element(err_.begin(), err_.begin() + static_cast<long>(n / 2), err_.end());
  if (err_[n / 2] < params_.ransac_min_flow) return;
  // With a camera matrix, the threshold is in pixels (OpenCV divides by the focal length).
  const cv::Mat E =
      cv::findEssentialMat(prev_pts_, cur_pts_, K_, cv::RANSAC, params_.ransac_confidence,
                           params_.ransac_threshold, ransac_mask_);
  if (E.empty() || ransac_mask_.total() != n) return;
  stats_.ransac_run = true;
  keep_.assign(n, 0);
  const unsigned char* mask = ransac_mask_.ptr<unsigned char>();
  for (std::size_t i = 0; i < n; ++i) {
    keep_[i] = mask[i] ? 1 : 0;
    if (!keep_[i]) ++stats_.lost_ransac;
  }
  compact(keep_);
}

void FeatureTracker::detect(const cv::Mat& image) {
  const int w = image.cols, h = image.rows;
  // Occupancy grid of min_distance cells, filled with the surviving features.
  const double md = params_.min_distance;
  const int occ_cols = static_cast<int>(std::ceil(w / md));
  const int occ_rows = static_cast<int>(std::ceil(h / md));
  if (occ_cols != occ_cols_ || occ_rows != occ_rows_) {
    occ_cols_ = occ_cols;
    occ_rows_ = occ_rows;
    occupancy_.assign(static_cast<std::size_t>(occ_cols * occ_rows), {});
  }
  for (std::vector<int>& cell : occupancy_) cell.clear();
  const int cells = params_.grid_cols * params_.grid_rows;
  const int budget = (params_.max_features + cells - 1) / cells;
  budget_count_.assign(static_cast<std::size_t>(cells), 0);
  auto budgetCell = [&](float x, float y) {
    const int cx = std::min(params_.grid_cols - 1, static_cast<int>(x * params_.grid_cols / w));
    const int cy = std::min(params_.grid_rows - 1, static_cast<int>(y * params_.grid_rows / h));
    return std::max(0, cy) * params_.grid_cols + std::max(0, cx);
  };
  auto occCell = [&](float x, float y) {
    const int cx = std::clamp(static_cast<int>(x / md), 0, occ_cols_ - 1);
    const int cy = std::clamp(static_cast<int>(y / md), 0, occ_rows_ - 1);
    return cy * occ_cols_ + cx;
  };
  for (std::size_t i = 0; i < features_.size(); ++i) {
    const cv::Point2f& p = features_[i].px;
    occupancy_[static_cast<std::size_t>(occCell(p.x, p.y))].push_back(static_cast<int>(i));
    ++budget_count_[static_cast<std::size_t>(budgetCell(p.x, p.y))];
  }

  // Shi-Tomasi score, then its 3x3 local maxima above the quality threshold.
  cv::cornerMinEigenVal(image, eig_, params_.block_size, 3);
  double max_score = 0.0;
  cv::minMaxLoc(eig_, nullptr, &max_score);
  if (!(max_score > 0.0)) return;
  const float threshold = static_cast<float>(params_.quality_level * max_score);
  cv::dilate(eig_, dilated_, cv::Mat());
  candidates_.clear();
  const int b = std::max(params_.border, 1);
  for (int y = b; y < h - b; ++y) {
    const float* e = eig_.ptr<float>(y);
    const float* d = dilated_.ptr<float>(y);
    for (int x = b; x < w - b; ++x) {
      if (e[x] > threshold && e[x] == d[x]) candidates_.push_back({e[x], x, y});
    }
  }
  std::sort(candidates_.begin(), candidates_.end(),
            [](const Candidate& a, const Candidate& c) { return a.score > c.score; });

  const float md2 = static_cast<float>(md * md);
  int room = params_.max_features - static_cast<int>(features_.size());
  for (const Candidate& c : candidates_) {
    if (room <= 0) break;
    const float x = static_cast<float>(c.x), y = static_cast<float>(c.y);
    const std::size_t bc = static_cast<std::size_t>(budgetCell(x, y));
    if (budget_count_[bc] >= budget) continue;
    // Any feature within min_distance lies in the 3x3 block of occupancy cells around (x, y).
    const int ox = std::clamp(static_cast<int>(x / md), 0, occ_cols_ - 1);
    const int oy = std::clamp(static_cast<int>(y / md), 0, occ_rows_ - 1);
    bool free = true;
    for (int yy = std::max(0, oy - 1); free && yy <= std::min(occ_rows_ - 1, oy + 1); ++yy) {
      for (int xx = std::max(0, ox - 1); free && xx <= std::min(occ_cols_ - 1, ox + 1); ++xx) {
        for (int j : occupancy_[static_cast<std::size_t>(yy * occ_cols_ + xx)]) {
          const cv::Point2f d = features_[static_cast<std::size_t>(j)].px - cv::Point2f(x, y);
          if (d.dot(d) < md2) {
            free = false;
            break;
          }
        }
      }
    }
    if (!free) continue;
    Feature f;
    f.id = next_id_++;
    f.px = cv::Point2f(x, y);
    features_.push_back(f);
    occupancy_[static_cast<std::size_t>(oy * occ_cols_ + ox)].push_back(
        static_cast<int>(features_.size() - 1));
    ++budget_count_[bc];
    ++stats_.detected;
    --room;
  }
}

}  // namespace canopy::frontend
