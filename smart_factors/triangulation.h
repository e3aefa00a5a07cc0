// Triangulation of one landmark from rectified stereo (or mono-only) observations, with a
// status instead of an exception when the geometry does not determine a good point.
//
// Views are given by the world pose of each left camera, T_w_c, and its measurement
// (u_left, u_right, v) (stereo_camera.h). A right pixel whose disparity u_left - u_right is
// below `min_disparity` (or missing) is not used: that view counts as mono.
//   - One stereo view: the point at the depth of its disparity (exact back-projection).
//   - Otherwise: linear least squares over the planes through each camera centre that each
//     pixel coordinate defines (two per mono view, three per stereo view; each plane
//     normalized to a unit normal, so the residual is a distance in metres), then
//     Gauss-Newton on the pixel reprojection error (Hartley & Zisserman 2004, §12.2 and
//     §12.4 for the linear and the geometric error).
// Checks, in this order: rank (kDegenerate), cheirality (kBehindCamera), distance
// (kFarPoint), reprojection error (kOutlier).
//
// Nothing here allocates: the functions run inside SmartStereoFactor's re-linearization.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <vector>

#include "core/manifold/pose3.h"
#include "smart_factors/stereo_camera.h"

namespace canopy {

enum class TriangulationStatus {
  kValid,
  kDegenerate,    // too few independent constraints: one mono view, parallel rays, zero disparity
  kBehindCamera,  // the point is not in front of every camera (depth ≤ 0)
  kOutlier,       // the largest reprojection error exceeds outlier_threshold
  kFarPoint,      // farther than landmark_distance_threshold from a camera centre
};

const char* toString(TriangulationStatus status);

struct TriangulationParams {
  // kDegenerate when σ_min / σ_max of the 3-column linear system (unit plane normals) is below
  // this: the smallest angle between the constraining planes, roughly, in radians.
  double rank_tolerance = 1e-4;
  // kFarPoint when the point is farther than this [m] from any camera centre.
  double landmark_distance_threshold = std::numeric_limits<double>::infinity();
  // kOutlier when the MAXIMUM over views of the reprojection error ‖z - π(p)‖ [px] (over
  // the pixels the view has: 3 stereo, 2 mono) exceeds this.
  double outlier_threshold = std::numeric_limits<double>::infinity();
  // SmartStereoFactor re-triangulates only when some camera pose moved by more than this
  // (the largest change of an entry of [R | t], as GTSAM's Pose3::equals tolerance).
  double retriangulation_threshold = 1e-5;
  // Right pixels with a disparity below this [px] (or missing) are not used.
  double min_disparity = 0.1;
  // Gauss-Newton refinement: at most this many iterations, stopping early once the step is
  // below step_tolerance·(1 + ‖p‖).
  int max_iterations = 10;
  double step_tolerance = 1e-6;
};

struct TriangulationResult {
  TriangulationStatus status = TriangulationStatus::kDegenerate;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  // world frame; meaningful when kValid
  double max_reprojection_error = 0.0;              // [px], when a point was found

  bool valid() const { return status == TriangulationStatus::kValid; }
};

// From one stereo view by its disparity.
TriangulationResult triangulateStereo(const StereoCalibration& K, const Pose3& T_w_c,
                                      const StereoMeasurement& z,
                                      const TriangulationParams& params);

// From all views (T_w_c[i], z[i]); the two vectors have the same size.
TriangulationResult triangulate(const StereoCalibration& K, const std::vector<Pose3>& T_w_c,
                                const std::vector<StereoMeasurement>& z,
                                const TriangulationParams& params);

// The same point as triangulate(), found by Gauss-Newton from `p_initial` (e.g. the point
// of the previous linearization, with one more view or slightly moved poses): the linear
// step is skipped. Falls back to triangulate() when the start is behind a camera or
// Gauss-Newton does not converge within params.max_iterations (so with max_iterations 0,
// the linear solution, as triangulate() gives it).
TriangulationResult triangulateFrom(const StereoCalibration& K, const std::vector<Pose3>& T_w_c,
                                    const std::vector<StereoMeasurement>& z,
                                    const Eigen::Vector3d& p_initial,
                                    const TriangulationParams& params);

// The checks that follow triangulation, for a given point (cheirality, distance, outliers).
TriangulationResult checkTriangulation(const StereoCalibration& K, const std::vector<Pose3>& T_w_c,
                                       const std::vector<StereoMeasurement>& z,
                                       const Eigen::Vector3d& p_w,
                                       const TriangulationParams& params);

}  // namespace canopy
