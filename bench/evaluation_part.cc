// The evaluation half of canopy_bench_datasets: seconds to evaluate a 30 000-pose trajectory
// (association, ATE with each alignment, RPE at the five default segment lengths), one JSON object
// per line. The trajectory: 150 s of a smooth 3D path at 200 Hz (about 270 m) as ground truth, and
// an estimate at the same rate with a yaw drift, a scale error, a time offset of 1 ms and noise. A
// last case times what canopy_evaluate does: read both files (EuRoC csv and TUM) and evaluate with
// posyaw.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <vector>

#include "datasets/evaluation/trajectory_metrics.h"

namespace {

using canopy::Pose3;
using canopy::Rot3;
namespace eval = canopy::eval;

void makeTrajectories(int n, eval::Trajectory* gt, eval::Trajectory* est) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  for (int k = 0; k < n; ++k) {
    const double s = 0.005 * k;  // 200 Hz: s is time in seconds
    const Eigen::Vector3d p(6.0 * std::cos(0.2 * s) + 0.5 * std::sin(1.1 * s),
                            4.0 * std::sin(0.3 * s), 1.0 + 0.5 * std::sin(0.5 * s));
    const Rot3 R = Rot3::fromYawPitchRoll(0.2 * s, 0.1 * std::sin(s), 0.1 * std::cos(0.7 * s));
    const std::int64_t t = 1'000'000'000LL + 5'000'000LL * k;
    gt->add(t, Pose3(R, p));
    const Rot3 drift = Rot3::fromYawPitchRoll(1e-3 * s, 0.0, 0.0);
    est->add(
        t + 1'000'000,
        Pose3(drift * R, drift * (1.01 * p) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
  }
}

}  // namespace

int benchEvaluation() {
  constexpr int kPoses = 30000;
  eval::Trajectory gt, est;
  makeTrajectories(kPoses, &gt, &est);
  double total = 0.0;
  for (eval::AlignmentType align :
       {eval::AlignmentType::kSe3, eval::AlignmentType::kPosYaw, eval::AlignmentType::kSim3}) {
    eval::EvaluationOptions options;
    options.align = align;
    // Best of 5: the machine is shared, the minimum is the least disturbed run.
    double best = 1e9;
    double rmse = 0.0;
    std::size_t rpe_pairs = 0;
    for (int rep = 0; rep < 5; ++rep) {
      const auto start = std::chrono::steady_clock::now();
      const canopy::Expected<eval::EvaluationResult> r = eval::evaluateTrajectory(gt, est, options);
      const double sec =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      if (!r.isOk()) {
        std::fprintf(stderr, "evaluation failed: %s\n", r.status().toString().c_str());
        return 1;
      }
      best = std::min(best, sec);
      rmse = r->ate.translation.rmse;
      rpe_pairs = 0;
      for (const eval::RpeSegment& seg : r->rpe) rpe_pairs += seg.pairs;
    }
    total += best;
    std::printf(
        "{\"bench\": \"evaluation\", \"case\": \"evaluate_30000_poses\", \"align\": \"%s\", "
        "\"poses\": %d, \"rpe_lengths\": 5, \"rpe_pairs\": %zu, \"ate_rmse_m\": %.6f, "
        "\"seconds\": %.6f}\n",
        eval::toString(align), kPoses, rpe_pairs, rmse, best);
  }
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string gt_path = (dir / "canopy_bench_eval_gt.csv").string();
  const std::string est_path = (dir / "canopy_bench_eval_est.txt").string();
  if (!eval::writeTrajectory(gt, gt_path, eval::TrajectoryFormat::kEurocCsv).isOk() ||
      !eval::writeTrajectory(est, est_path, eval::TrajectoryFormat::kTum).isOk()) {
    std::fprintf(stderr, "cannot write the trajectories to %s\n", dir.c_str());
    return 1;
  }
  double best_io = 1e9;
  for (int rep = 0; rep < 5; ++rep) {
    const auto start = std::chrono::steady_clock::now();
    const canopy::Expected<eval::Trajectory> g = eval::readTrajectory(gt_path);
    const canopy::Expected<eval::Trajectory> e = eval::readTrajectory(est_path);
    if (!g.isOk() || !e.isOk()) {
      std::fprintf(stderr, "reading back failed\n");
      return 1;
    }
    const canopy::Expected<eval::EvaluationResult> r =
        eval::evaluateTrajectory(g.value(), e.value());
    if (!r.isOk()) return 1;
    best_io = std::min(
        best_io, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::filesystem::remove(gt_path);
  std::filesystem::remove(est_path);
  std::printf(
      "{\"bench\": \"evaluation\", \"case\": \"read_files_and_evaluate_30000_poses\", "
      "\"align\": \"posyaw\", \"poses\": %d, \"seconds\": %.6f}\n",
      kPoses, best_io);
  std::printf(
      "{\"bench\": \"evaluation\", \"case\": \"evaluate_30000_poses_all_alignments\", "
      "\"poses\": %d, \"seconds\": %.6f}\n",
      kPoses, total);
  return 0;
}
