// Output of a trajectory evaluation: a JSON summary, a per-pose csv and SVG plots.
//
// JSON summary keys (one object; lengths in m, angles in deg, NaN written as null):
//   groundtruth, estimate (file names when given), align, align_frames, pairs,
//   groundtruth_poses, estimate_poses, max_dt_ms, offset_ms, scale, path_length_m,
//   ate_rmse_m, ate_mean_m, ate_median_m, ate_std_m, ate_min_m, ate_max_m,
//   rot_rmse_deg, rot_mean_deg, rot_median_deg, rot_max_deg,
//   rpe: [{length_m, pairs, trans_rmse_m, trans_mean_m, trans_median_m, trans_max_m,
//          trans_mean_pct, trans_median_pct, rot_rmse_deg, rot_mean_deg, rot_median_deg,
//          rot_mean_deg_per_m}],
//   rpe_trans_mean_pct, rpe_rot_mean_deg_per_m (the means over the segment lengths).
// Per-pose csv (one row per associated pair):
//   t_ns, gt x y z, aligned estimate x y z, ate_trans_m, ate_rot_deg.
// Plots: a top view (x-y, equal axes) of the ground truth and the aligned estimate, and the
// translation error over time; plain SVG 1.1 that browsers open directly.
#pragma once

#include <string>

#include "core/common/status.h"
#include "datasets/evaluation/trajectory_metrics.h"

namespace canopy::eval {

struct ReportContext {
  std::string groundtruth_path;
  std::string estimate_path;
  AssociationOptions association;
};

std::string summaryJson(const EvaluationResult& result, const ReportContext& context);
std::string perPoseCsv(const EvaluationResult& result);
std::string topViewSvg(const EvaluationResult& result);
std::string errorOverTimeSvg(const EvaluationResult& result);

// Writes summary.json, errors.csv, trajectory_top.svg, error_over_time.svg and the aligned
// estimate (aligned_estimate.txt, TUM) into `dir`, creating it if needed.
Status writeReport(const EvaluationResult& result, const ReportContext& context,
                   const std::string& dir);

}  // namespace canopy::eval
