#include "datasets/evaluation/trajectory_metrics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/common/check.h"

namespace canopy::eval {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

double angleDeg(const Rot3& R) { return R.log().norm() * kRadToDeg; }

}  // namespace

ErrorStats computeErrorStats(const std::vector<double>& values) {
  ErrorStats s;
  s.count = values.size();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.rmse = s.mean = s.median = s.std = s.min = s.max = nan;
  if (values.empty()) return s;
  double sum = 0.0, sum_sq = 0.0;
  s.min = s.max = values[0];
  for (double v : values) {
    sum += v;
    sum_sq += v * v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  const double n = static_cast<double>(values.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double dev = 0.0;  // two-pass variance: no cancellation when the errors are nearly equal
  for (double v : values) dev += (v - s.mean) * (v - s.mean);
  s.std = std::sqrt(dev / n);
  std::vector<double> sorted(values);
  const std::size_t mid = sorted.size() / 2;
  std::nth_element(sorted.begin(), sorted.begin() + mid, sorted.end());
  s.median = sorted[mid];
  if (sorted.size() % 2 == 0) {
    s.median = 0.5 * (s.median + *std::max_element(sorted.begin(), sorted.begin() + mid));
  }
  return s;
}

AteResult computeAte(const std::vector<Pose3>& groundtruth, const std::vector<Pose3>& estimate,
                     const Sim3Alignment& align) {
  CANOPY_CHECK(groundtruth.size() == estimate.size()) << "ATE needs associated pairs";
  AteResult r;
  r.translation_m.resize(groundtruth.size());
  r.rotation_deg.resize(groundtruth.size());
  for (std::size_t k = 0; k < groundtruth.size(); ++k) {
    const Pose3 T = align.apply(estimate[k]);
    r.translation_m[k] = (groundtruth[k].translation() - T.translation()).norm();
    r.rotation_deg[k] = angleDeg(groundtruth[k].rotation().inverse() * T.rotation());
  }
  r.translation = computeErrorStats(r.translation_m);
  r.rotation = computeErrorStats(r.rotation_deg);
  return r;
}

std::vector<double> distanceTravelled(const std::vector<Pose3>& poses) {
  std::vector<double> d(poses.size(), 0.0);
  for (std::size_t k = 1; k < poses.size(); ++k) {
    d[k] = d[k - 1] + (poses[k].translation() - poses[k - 1].translation()).norm();
  }
  return d;
}

RpeSegment computeRpe(const std::vector<Pose3>& groundtruth, const std::vector<Pose3>& estimate,
                      const std::vector<double>& distance, double length_m, double scale,
                      double max_length_deviation) {
  CANOPY_CHECK(groundtruth.size() == estimate.size() && distance.size() == groundtruth.size())
      << "RPE needs associated pairs and their distances";
  RpeSegment seg;
  seg.length_m = length_m;
  const double tolerance = max_length_deviation * length_m;
  const std::size_t n = distance.size();
  if (length_m > 0.0) {
    for (std::size_t i = 0; i < n; ++i) {
      // distance is non-decreasing: the nearest d_j to the target is at the first index with
      // d_j >= target or just before it (the first of a run of equal distances, as a linear
      // scan that keeps the first strict improvement would pick).
      const double target = distance[i] + length_m;
      const auto begin = distance.begin() + static_cast<std::ptrdiff_t>(i);
      const auto above = std::lower_bound(begin, distance.end(), target);
      std::size_t best = n;
      double best_err = tolerance;
      if (above != begin) {
        const auto below = std::lower_bound(begin, above, *(above - 1));
        const double err = target - *below;
        if (err < best_err) {
          best_err = err;
          best = static_cast<std::size_t>(below - distance.begin());
        }
      }
      if (above != distance.end() && *above - target < best_err) {
        best = static_cast<std::size_t>(above - distance.begin());
      }
      if (best == n) continue;
      const Pose3 gt_rel = groundtruth[i].inverse() * groundtruth[best];
      Pose3 est_rel = estimate[i].inverse() * estimate[best];
      est_rel = Pose3(est_rel.rotation(), scale * est_rel.translation());
      const Pose3 E = gt_rel.inverse() * est_rel;
      const double te = E.translation().norm();
      seg.first.push_back(i);
      seg.last.push_back(best);
      seg.translation_m.push_back(te);
      seg.translation_pct.push_back(100.0 * te / length_m);
      seg.rotation_deg.push_back(angleDeg(E.rotation()));
    }
  }
  seg.pairs = seg.first.size();
  seg.translation = computeErrorStats(seg.translation_m);
  seg.translation_percent = computeErrorStats(seg.translation_pct);
  seg.rotation = computeErrorStats(seg.rotation_deg);
  return seg;
}

std::vector<double> rpeLengths(double path_length_m, const RpeOptions& options) {
  if (!options.lengths_m.empty()) return options.lengths_m;
  std::vector<double> lengths;
  for (double f : options.path_fractions) {
    // Truncation (not rounding) to centimetres, like rpg_trajectory_evaluation's
    // Trajectory.truncate(pct * length, 2).
    lengths.push_back(std::trunc(f * path_length_m * 100.0) / 100.0);
  }
  return lengths;
}

Expected<EvaluationResult> evaluateTrajectory(const Trajectory& groundtruth,
                                              const Trajectory& estimate,
                                              const EvaluationOptions& options) {
  EvaluationResult r;
  r.align = options.align;
  r.align_frames = options.align_frames;
  r.groundtruth_poses = groundtruth.size();
  r.estimate_poses = estimate.size();
  const Association assoc = associate(groundtruth, estimate, options.association);
  if (assoc.size() < 2) {
    char what[256];
    std::snprintf(what, sizeof(what),
                  "%zu of %zu estimate poses have a ground-truth pose within %g ms (offset %g ms):"
                  " need at least 2; do the files cover the same time span?",
                  assoc.size(), estimate.size(), options.association.max_dt_ns / 1e6,
                  options.association.estimate_offset_ns / 1e6);
    return Status(StatusCode::kFailedPrecondition, what);
  }
  r.t_ns.reserve(assoc.size());
  r.groundtruth.reserve(assoc.size());
  r.estimate.reserve(assoc.size());
  for (std::size_t k = 0; k < assoc.size(); ++k) {
    r.t_ns.push_back(estimate.t_ns[assoc.est_index[k]]);
    r.groundtruth.push_back(groundtruth.T_w_b[assoc.gt_index[k]]);
    r.estimate.push_back(estimate.T_w_b[assoc.est_index[k]]);
  }
  Expected<Sim3Alignment> a =
      alignTrajectory(r.groundtruth, r.estimate, options.align, options.align_frames);
  if (!a.isOk()) return a.status();
  r.alignment = a.value();
  r.aligned.reserve(assoc.size());
  for (const Pose3& T : r.estimate) r.aligned.push_back(r.alignment.apply(T));
  r.ate = computeAte(r.groundtruth, r.estimate, r.alignment);
  r.distance_m = distanceTravelled(r.groundtruth);
  r.path_length_m = r.distance_m.back();
  for (double L : rpeLengths(r.path_length_m, options.rpe)) {
    r.rpe.push_back(computeRpe(r.groundtruth, r.estimate, r.distance_m, L, r.alignment.scale,
                               options.rpe.max_length_deviation));
  }
  return r;
}

}  // namespace canopy::eval
