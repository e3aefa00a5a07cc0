// FeatureTracker: mono feature tracks on the rectified left image of a stereo stream.
//
// Per frame: (1) pyramidal Lucas-Kanade from the previous frame (Bouguet 2000), (2) the same
// flow backwards, dropping tracks that do not come back within `fb_threshold` px, (3) RANSAC
// on the essential matrix (Nistér's 5-point solver, cv::findEssentialMat) over the surviving
// tracks, dropping those off the epipolar geometry, (4) Shi-Tomasi corners (Shi & Tomasi 1994,
// the smaller eigenvalue of the structure tensor) where tracks are missing: at least
// `min_distance` px from every feature and at most a per-cell budget in a grid, so features
// spread over the image (only when fewer than `redetect_fraction` · max_features tracks are
// left, and on the first frame). Track ids start at 0, increase, and are never reused.
//
// Pixels are those of the rectified image (x right, y down, pixel centres at integers). The
// image pyramids and every work buffer are members reused from frame to frame: after the first
// frames nothing large is allocated (OpenCV's RANSAC allocates small per-call buffers).
#pragma once

#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

namespace canopy::frontend {

struct TrackerParams {
  int max_features = 200;  // target number of tracked features
  int grid_cols = 8;       // the per-cell budget is ceil(max_features / (cols · rows))
  int grid_rows = 5;
  // New corners are looked for only when fewer than this fraction of max_features is tracked
  // (the corner score over the whole image is the costliest step).
  double redetect_fraction = 0.9;
  double min_distance = 15.0;    // px between features
  double quality_level = 0.003;  // corners need min-eigenvalue ≥ this · the image maximum
  int block_size = 3;            // structure-tensor window
  int border = 8;                // px: no corner closer than this to the image border
  int klt_window = 15;           // px, square
  int pyramid_levels = 3;        // levels above the full image
  int klt_max_iterations = 20;
  double klt_epsilon = 0.01;      // px
  double fb_threshold = 0.5;      // px, forward-backward round trip
  double ransac_threshold = 1.0;  // px, distance to the epipolar line
  double ransac_confidence = 0.999;
  int ransac_min_tracks = 10;    // fewer surviving tracks: no RANSAC
  double ransac_min_flow = 0.5;  // px: below this median flow the epipolar geometry is
                                 // undetermined (pure rotation / standstill): no RANSAC
};

// Rectified pinhole intrinsics of the tracked image [px].
struct PinholeIntrinsics {
  double fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0;
};

struct Feature {
  std::int64_t id = 0;
  cv::Point2f px;
  int length = 1;  // frames observed, this one included
  // Disparity [px] of the last stereo match of this track, NaN when none: the stereo matcher's
  // starting guess. The tracker carries it; the caller sets it (setDisparity).
  float disparity = std::numeric_limits<float>::quiet_NaN();
};

// What happened in the last process() call.
struct TrackerStats {
  int tracked = 0;      // tracks carried over from the previous frame
  int lost_klt = 0;     // KLT failed or left the image
  int lost_fb = 0;      // forward-backward check
  int lost_ransac = 0;  // essential-matrix outliers
  int detected = 0;     // new tracks
  bool ransac_run = false;
  bool detection_run = false;  // too few tracks (or the first frame): corners were looked for
  double track_ms = 0.0;       // pyramid + KLT + forward-backward + RANSAC
  double detect_ms = 0.0;
};

class FeatureTracker {
 public:
  FeatureTracker(const TrackerParams& params, const PinholeIntrinsics& intrinsics);

  // Tracks into `image` (8-bit grayscale, rectified left; every call the same size) and
  // replenishes. The first call only detects.
  void process(const cv::Mat& image);
  // The same with the camera's rotation since the previous image (p_cur = R_cur_prev · p_prev
  // in the rectified camera frame, e.g. from the integrated gyro): KLT starts each feature at
  // its prediction through the infinite homography K·R·K⁻¹ instead of its old position, so
  // tracks survive rotations whose image motion exceeds what the pyramid reaches.
  void process(const cv::Mat& image, const cv::Matx33d& R_cur_prev);

  const std::vector<Feature>& features() const { return features_; }
  // NaN clears it.
  void setDisparity(std::size_t index, float disparity);
  // The pyramid of the last image (cv::buildOpticalFlowPyramid layout, with derivatives),
  // for matching the same image against the right one.
  const std::vector<cv::Mat>& pyramid() const { return cur_pyramid_; }
  const TrackerStats& stats() const { return stats_; }
  const TrackerParams& params() const { return params_; }
  std::int64_t nextId() const { return next_id_; }

 private:
  void processImage(const cv::Mat& image, const cv::Matx33d* R_cur_prev);
  // `R_cur_prev` (may be null): the rotation prior.
  void track(const cv::Matx33d* R_cur_prev);
  void rejectWithRansac();
  void detect(const cv::Mat& image);
  // Keeps features_[i] (and the matching point entries) for keep[i] != 0.
  void compact(const std::vector<unsigned char>& keep);

  TrackerParams params_;
  PinholeIntrinsics intrinsics_;
  cv::Matx33d K_;
  std::int64_t next_id_ = 0;
  std::vector<Feature> features_;
  TrackerStats stats_;
  cv::Size image_size_;

  // Reused work buffers.
  std::vector<cv::Mat> prev_pyramid_, cur_pyramid_;
  std::vector<cv::Point2f> prev_pts_, cur_pts_, back_pts_;
  std::vector<unsigned char> status_, back_status_, keep_;
  std::vector<float> err_;
  cv::Mat ransac_mask_;
  cv::Mat eig_, dilated_;
  struct Candidate {
    float score;
    int x, y;
  };
  std::vector<Candidate> candidates_;
  // Occupancy grid with cells of min_distance px: indices into features_ per cell.
  std::vector<std::vector<int>> occupancy_;
  int occ_cols_ = 0, occ_rows_ = 0;
  std::vector<int> budget_count_;
};

}  // namespace canopy::frontend
