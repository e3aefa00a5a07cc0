// Trajectory error metrics: absolute trajectory error (ATE) after alignment and relative
// pose error (RPE) over travelled-distance segments, following Zhang & Scaramuzza, "A
// Tutorial on Quantitative Trajectory Evaluation for Visual(-Inertial) Odometry", IROS 2018
// (the rpg_trajectory_evaluation definitions, which are KITTI's relative error).
//
// ATE, per associated pair k after alignment A (alignment.h):
//   translation e_k = ‖p_gt_k - A(p_est_k)‖ [m],
//   orientation  φ_k = ‖Log(R_gt_kᵀ · R · R_est_k)‖ [deg].
// RPE for a segment length L [m] (default lengths: 10, 20, 30, 40, 50 % of the path length of
// the associated ground truth, truncated to 0.01 m as rpg_trajectory_evaluation does): with
// d_k the ground-truth distance travelled up to pair k, every pair i is joined to the pair j
// >= i whose d_j is nearest to d_i + L, if |d_j - (d_i + L)| < 0.2 L. The error of the pair
// is E = (T_gt_i⁻¹ T_gt_j)⁻¹ · (T_est_i⁻¹ T_est_j), with the estimate's relative translation
// multiplied by the alignment scale (sim3); translation error ‖t_E‖ [m] and in percent of L,
// rotation error ‖Log(R_E)‖ [deg]. Relative errors do not depend on a rigid alignment.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/common/expected.h"
#include "datasets/evaluation/alignment.h"
#include "datasets/evaluation/association.h"
#include "datasets/evaluation/trajectory_io.h"

namespace canopy::eval {

// Statistics of a set of non-negative errors, as numpy computes them: std is the population
// standard deviation, median the mean of the two middle values for an even count. All NaN
// when count == 0.
struct ErrorStats {
  std::size_t count = 0;
  double rmse, mean, median, std, min, max;
};
ErrorStats computeErrorStats(const std::vector<double>& values);

struct AteResult {
  std::vector<double> translation_m;  // per pair
  std::vector<double> rotation_deg;   // per pair
  ErrorStats translation;
  ErrorStats rotation;
};

// `groundtruth[k]` and `estimate[k]` are associated pairs; the estimate is mapped by `align`.
AteResult computeAte(const std::vector<Pose3>& groundtruth, const std::vector<Pose3>& estimate,
                     const Sim3Alignment& align);

struct RpeOptions {
  std::vector<double> path_fractions = {0.1, 0.2, 0.3, 0.4, 0.5};
  // Segment lengths [m]; when not empty they replace path_fractions.
  std::vector<double> lengths_m;
  double max_length_deviation = 0.2;  // fraction of L, rpg_trajectory_evaluation's default
};

struct RpeSegment {
  double length_m = 0.0;
  std::size_t pairs = 0;
  // Per pair: start index i and end index j into the associated pairs.
  std::vector<std::size_t> first, last;
  std::vector<double> translation_m, translation_pct, rotation_deg;
  ErrorStats translation, translation_percent, rotation;
};

// The ground-truth distance travelled up to each pose (first 0).
std::vector<double> distanceTravelled(const std::vector<Pose3>& poses);

// RPE at one segment length.
RpeSegment computeRpe(const std::vector<Pose3>& groundtruth, const std::vector<Pose3>& estimate,
                      const std::vector<double>& distance, double length_m, double scale,
                      double max_length_deviation);

// Segment lengths for a path: L = trunc(fraction · path, 0.01 m), or options.lengths_m.
std::vector<double> rpeLengths(double path_length_m, const RpeOptions& options);

struct EvaluationOptions {
  AssociationOptions association;
  AlignmentType align = AlignmentType::kPosYaw;
  int align_frames = -1;  // -1: all pairs
  RpeOptions rpe;
};

struct EvaluationResult {
  AlignmentType align = AlignmentType::kPosYaw;
  int align_frames = -1;
  std::size_t groundtruth_poses = 0;
  std::size_t estimate_poses = 0;
  Sim3Alignment alignment;
  // The associated pairs, in time order.
  std::vector<std::int64_t> t_ns;  // estimate timestamps (without the offset)
  std::vector<Pose3> groundtruth;  // T_w_b of the truth
  std::vector<Pose3> estimate;     // T_w_b as estimated
  std::vector<Pose3> aligned;      // alignment.apply(estimate)
  std::vector<double> distance_m;  // ground-truth distance travelled
  double path_length_m = 0.0;
  AteResult ate;
  std::vector<RpeSegment> rpe;
};

// Associates, aligns and computes ATE and RPE. Fails (kFailedPrecondition) when fewer than
// 2 poses associate, and with the alignment's error when it cannot align.
Expected<EvaluationResult> evaluateTrajectory(const Trajectory& groundtruth,
                                              const Trajectory& estimate,
                                              const EvaluationOptions& options = {});

}  // namespace canopy::eval
