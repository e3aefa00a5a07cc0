// Replay of a sequence in the EuRoC ASL layout with Canopy's `mav0/tracks0/` (DESIGN.md)
// through vio::Backend: the engine of canopy_euroc_replay, canopy_demo and canopy_bench_vio.
//
// Reads imu0/ and tracks0/ (calibration from their sensor.yaml), initializes from the
// ground truth at the first frame when there is one (the `groundtruth` file, else the
// sequence's state_groundtruth_estimate0/data.csv; static start otherwise), feeds
// the IMU and the frames in time order, and writes into `out_dir`:
//   trajectory.csv (EuRoC: t_ns,px,py,pz,qw,qx,qy,qz), trajectory.tum (the output at each
//   keyframe, as a front end gets it), trajectory_smoothed.tum (each keyframe's estimate when
//   it left the window), imu_rate_trajectory.csv (EuRoC format: the IMU-rate state,
//   Backend::predict, at every IMU sample after the first keyframe),
//   keyframes.csv (per keyframe: state, velocity, biases, status, statistics, the time of each
//   phase of the back end),
//   summary.json (keyframes, latency_ms_p50/p95/p99/max/mean, phase_ms_p50 and phase_ms_p99,
//   peak_rss_mb, start_rss_mb, heap_mb_after_warmup, heap_mb_end, and with ground truth
//   ate_rmse_m (position+yaw alignment), rot_rmse_deg, RPE), eval/ (the evaluation report
//   with SVG plots, datasets/evaluation/evaluation_report.h);
//   with batch: trajectory_batch.{csv,tum}, eval_batch/ and batch_* keys in summary.json.
// A dataset with cam0/cam1 images but no tracks0 is tracked first by the separate canopy_track
// program, into <out_dir>/tracks0 (vio/tools/replay_input.h: resolveTracksDir).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/common/expected.h"
#include "vio/backend/backend_params.h"

namespace canopy::vio {

struct ReplayOptions {
  std::string dataset;  // the mav0 folder or the folder containing it
  // Trajectory file for the initialization and the evaluation (default: the dataset's): an
  // EuRoC state csv, or poses only (TUM, EuRoC pose csv; the initial velocity is then the
  // central difference of the poses around the first frame, the biases zero).
  std::string groundtruth;
  std::string config;  // backend yaml (default: BackendParams defaults)
  // Empty: nothing written. Refused inside the dataset's input folders (cam0, cam1, imu0,
  // tracks0, state_groundtruth_estimate0).
  std::string out_dir;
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
  // With NEES on and ground-truth biases (a state csv): the estimated biases are compared with
  // them (in σ of the marginal covariance) from this many seconds after the first keyframe on.
  double bias_check_after_s = 10.0;
  // The tracker run when the dataset has images but no tracks0 (empty: canopy_track next to
  // this program's executable, else on PATH).
  std::string tracker;
  // Read imu0 and tracks0 completely before the first keyframe, so that the keyframe loop does
  // no file I/O (canopy_bench_vio counts the back end's heap allocations in it). Costs the
  // inputs' size in memory (about 7 MB for the tracks of anchor_sim_V1_02); off, the files are
  // streamed.
  bool preload = false;
  // heap_mb_after_warmup is taken once this many keyframes are out.
  int warmup_keyframes = 50;
  // Called just before and just after the back end is handed each frame and the IMU samples
  // up to it (addImu, addFrame); the replay does nothing else in between, so what a caller
  // measures between the two (e.g. heap allocations) is the back end's. The argument is the
  // number of keyframe outputs so far. Either may be empty.
  std::function<void(int keyframes_out)> before_backend;
  std::function<void()> after_backend;
  // > 0: the streams paced by their timestamps at this speed (1: real time) through a
  // vio::Pipeline (the back end on its thread, as a front end runs it); summary.json then has
  // end_to_end_ms_p50/p99 (frame arrival to keyframe output) and dropped_frames, and the
  // latency_ms_* are the update times. The hooks above are not called.
  double realtime_speed = 0.0;
};

// The wall time of each phase of the back end per keyframe [ms] (BackendStats::seconds_*):
// one percentile of each over the keyframes.
struct PhaseMs {
  double preintegrate = 0, tracks = 0, update = 0, isam2_relinearize = 0, isam2_ordering = 0;
  double isam2_eliminate = 0, isam2_backsubstitute = 0, marginalize = 0, output = 0;
};
// `"preintegrate": 0.1, "tracks": 0.4, ...`: the members as JSON fields, without braces.
std::string phaseJsonFields(const PhaseMs& phases);

struct ReplaySummary {
  int keyframes = 0;
  int failed_keyframes = 0;
  // IMU samples the back end refused (out of any IMU's range); the replay goes on without
  // them, and warns on stderr for the first few.
  int refused_imu_samples = 0;
  int zero_motion_keyframes = 0;
  int imu_only_keyframes = 0;
  int recovered_keyframes = 0;
  // Faults the back end handled: keyframes across an IMU gap (on vision), windows restarted
  // after repeated failures, frames processed before the IMU covered them (it stopped
  // first), outputs dropped from a full queue (Backend::faults()).
  int imu_gap_keyframes = 0;
  int reinitialized_keyframes = 0;
  // Keyframes per rule that made them (KeyframeReason; index 0, kNone, stays 0).
  std::array<int, kNumKeyframeReasons> keyframe_reasons{};
  int frames_without_imu = 0;
  int outputs_dropped = 0;
  // Observations used as monocular for a disparity that is not positive, and pixels outside
  // the image refused, summed over the keyframes (BackendStats).
  int mono_disparity_observations = 0, outside_image_observations = 0;
  double latency_ms_p50 = 0, latency_ms_p95 = 0, latency_ms_p99 = 0, latency_ms_max = 0;
  double latency_ms_mean = 0;
  PhaseMs phase_ms_p50, phase_ms_p99;
  double mean_smart_factors = 0, mean_landmarks = 0, mean_factors = 0;
  double peak_rss_mb = 0;
  // Resident set size when the replay started: the program's code and shared libraries, not
  // the back end's data.
  double start_rss_mb = 0;
  // Heap in use by the whole process (heapInUseMb) once warmup_keyframes keyframes are out
  // (negative when the run had fewer), and after the last keyframe. Besides the back end it
  // holds the replay's inputs (all of them with preload), the ground truth's poses when NEES
  // is on, and about 400 bytes per keyframe output.
  double heap_mb_after_warmup = -1, heap_mb_end = 0;
  double wall_s = 0;
  double sequence_s = 0;  // time span of the keyframes
  bool has_groundtruth = false;
  double ate_rmse_m = 0, rot_rmse_deg = 0;
  // ATE of each keyframe's last estimate before it left the window (trajectory_smoothed.tum).
  double smoothed_ate_rmse_m = 0;
  // The IMU-rate state at every sample (imu_rate_trajectory.csv) and its ATE (same alignment).
  std::size_t imu_rate_samples = 0;
  double imu_rate_ate_rmse_m = 0;
  // ReplayOptions::realtime_speed > 0: end-to-end latency and frames the pipeline dropped.
  double realtime_speed = 0;
  double end_to_end_ms_p50 = 0, end_to_end_ms_p99 = 0;
  std::uint64_t dropped_frames = 0;
  double rpe_trans_mean_pct = 0, rpe_rot_mean_deg_per_m = 0;
  // Pose NEES (6 dof) averaged over the keyframes where it was computed.
  int nees_samples = 0;
  double nees_mean = 0;
  // The estimated biases against the ground truth's where NEES was computed, after
  // bias_check_after_s: the keyframes compared, the fraction of components within 2σ, and the
  // RMS of (b_est - b_true)/σ, for the accelerometer and the gyroscope.
  int bias_samples = 0;
  double bias_acc_within_2sigma = 0, bias_gyro_within_2sigma = 0;
  double bias_acc_z_rms = 0, bias_gyro_z_rms = 0;
  bool has_batch = false;
  double batch_ate_rmse_m = 0, batch_rot_rmse_deg = 0, batch_seconds = 0;
  int batch_iterations = 0;
  std::string json;  // summary.json's text
};

Expected<ReplaySummary> runReplay(const ReplayOptions& options);

// Peak and current resident set size of this process [MB].
double peakRssMb();
double currentRssMb();
// Heap in use by this process [MB]: malloc's allocated bytes (glibc mallinfo2's uordblks, plus
// its mmapped blocks hblkhd); 0 where that is not available.
double heapInUseMb();

}  // namespace canopy::vio
