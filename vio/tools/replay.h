// Replay of a sequence in the EuRoC ASL layout with Canopy's `mav0/tracks0/` (DESIGN.md)
// through vio::Backend: the engine of canopy_euroc_replay, canopy_demo and canopy_bench_vio.
//
// Reads imu0/ and tracks0/ (calibration from their sensor.yaml), initializes from the
// ground truth at the first frame when the sequence has one (static start otherwise), feeds
// the IMU and the frames in time order, and writes into `out_dir`:
//   trajectory.csv (EuRoC: t_ns,px,py,pz,qw,qx,qy,qz), trajectory.tum (the output at each
//   keyframe, as a front end gets it), trajectory_smoothed.tum (each keyframe's estimate when
//   it left the window),
//   keyframes.csv (per keyframe: state, velocity, biases, status, statistics, phase times),
//   summary.json (keyframes, latency_ms_p50/p95/p99/max/mean, peak_rss_mb, and with ground
//   truth ate_rmse_m (position+yaw alignment), rot_rmse_deg, RPE), eval/ (the evaluation
//   report with SVG plots, datasets/evaluation/evaluation_report.h);
//   with batch: trajectory_batch.{csv,tum}, eval_batch/ and batch_* keys in summary.json.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "vio/backend/backend_params.h"

namespace canopy::vio {

struct ReplayOptions {
  std::string dataset;      // the mav0 folder or the folder containing it
  std::string groundtruth;  // trajectory file for the evaluation (default: the dataset's)
  std::string config;       // backend yaml (default: BackendParams defaults)
  std::string out_dir;      // empty: nothing written
  // Also solve the same factors over all keyframes with the batch solver (no
  // marginalization), starting from the fixed-lag estimate.
  bool batch = false;
  bool progress = false;  // a progress bar on stderr
  // Use these params instead of reading `config` (tests, the demo).
  const BackendParams* params = nullptr;
  // Initialize by the static start even when ground truth is present.
  bool static_init = false;
  // Every n-th keyframe: the marginal covariance of the pose, and its NEES against the ground
  // truth (0: off).
  int nees_every_n = 0;
};

struct ReplaySummary {
  int keyframes = 0;
  int failed_keyframes = 0;
  // IMU samples the back end refused (out of any IMU's range); the replay goes on without
  // them, and warns on stderr for the first few.
  int refused_imu_samples = 0;
  int zero_motion_keyframes = 0;
  int imu_only_keyframes = 0;
  int recovered_keyframes = 0;
  double latency_ms_p50 = 0, latency_ms_p95 = 0, latency_ms_p99 = 0, latency_ms_max = 0;
  double latency_ms_mean = 0;
  // Medians of the phases [ms].
  double preintegrate_ms_p50 = 0, tracks_ms_p50 = 0, update_ms_p50 = 0, output_ms_p50 = 0;
  double isam2_relinearize_ms_p50 = 0, isam2_ordering_ms_p50 = 0, isam2_eliminate_ms_p50 = 0;
  double isam2_backsubstitute_ms_p50 = 0, marginalize_ms_p50 = 0;
  double mean_smart_factors = 0, mean_landmarks = 0, mean_factors = 0;
  double peak_rss_mb = 0;
  // Resident set size when the replay started: the program's code and shared libraries
  // (OpenCV's alone are about 55 MB when the front end is linked), not the back end's data.
  double start_rss_mb = 0;
  double wall_s = 0;
  double sequence_s = 0;  // time span of the keyframes
  bool has_groundtruth = false;
  double ate_rmse_m = 0, rot_rmse_deg = 0;
  // ATE of each keyframe's last estimate before it left the window (trajectory_smoothed.tum).
  double smoothed_ate_rmse_m = 0;
  double rpe_trans_mean_pct = 0, rpe_rot_mean_deg_per_m = 0;
  // Pose NEES (6 dof) averaged over the keyframes where it was computed.
  int nees_samples = 0;
  double nees_mean = 0;
  bool has_batch = false;
  double batch_ate_rmse_m = 0, batch_rot_rmse_deg = 0, batch_seconds = 0;
  int batch_iterations = 0;
  std::string json;  // summary.json's text
};

Expected<ReplaySummary> runReplay(const ReplayOptions& options);

// Peak and current resident set size of this process [MB].
double peakRssMb();
double currentRssMb();

}  // namespace canopy::vio
