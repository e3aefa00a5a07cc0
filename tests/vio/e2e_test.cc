// End to end on the built-in trajectories (no data needed): robustness in memory (5% outlier
// observations, 5% outlier tracks, a 3 s stretch without features, a 5 s stationary start with
// the static initialization), and the replay on simulator files (outputs, summary keys, the
// static start without ground truth in the sequence).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "datasets/simulator/simulation_writer.h"
#include "tests/vio/sim_driver.h"
#include "vio/tools/replay.h"

namespace canopy::vio {
namespace {

// 5% of the observations displaced by 10-50 px (the simulator's outliers).
TEST(VioE2eRobust, FivePercentOutlierObservations) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 30.0, 0.0), 30.0, 21, 0.05);
  const test::SimRun run = test::runSimulation(&sim, BackendParams());
  std::printf("{\"test\": \"outlier_observations_5pct\", \"ate_rmse_m\": %.4f}\n", run.ate_rmse_m);
  EXPECT_GE(run.outputs.size(), 149u);
  EXPECT_LT(run.ate_rmse_m, 0.03);
}

// 5% of the tracks wrong as a whole (every observation displaced by 20 px), on top of the
// simulator's 1% outlier observations. Reference: the same sequence without outlier tracks.
TEST(VioE2eRobust, FivePercentOutlierTracks) {
  const datasets::SplineTrajectory traj = test::proceduralWithStill("lissajous", 30.0, 0.0);
  datasets::Simulator clean_sim = test::makeSimulator(traj, 30.0, 24);
  const test::SimRun clean = test::runSimulation(&clean_sim, BackendParams());
  datasets::Simulator sim = test::makeSimulator(traj, 30.0, 24);
  test::SimRunOptions o;
  o.outlier_track_every = 20;
  const test::SimRun run = test::runSimulation(&sim, BackendParams(), o);
  std::printf(
      "{\"test\": \"outlier_tracks_5pct\", \"ate_rmse_m\": %.4f, \"clean_ate_rmse_m\": %.4f, "
      "\"rejected_tracks\": %d, \"gated_observations\": %d, \"clean_rejected\": %d, "
      "\"clean_gated\": %d}\n",
      run.ate_rmse_m, clean.ate_rmse_m, run.rejected_tracks, run.gated_observations,
      clean.rejected_tracks, clean.gated_observations);
  EXPECT_GE(run.outputs.size(), 149u);
  // The wrong tracks are rejected at creation, gated when extended, or down-weighted (Huber):
  // the accuracy stays that of the clean run.
  EXPECT_LT(run.ate_rmse_m, 1.3 * clean.ate_rmse_m);
  EXPECT_LT(run.ate_rmse_m, 0.03);
}

TEST(VioE2eRobust, ThreeSecondsWithoutFeatures) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 30.0, 0.0), 30.0, 22);
  test::SimRunOptions o;
  o.blackout_start_s = 10.0;
  o.blackout_duration_s = 3.0;
  const test::SimRun run = test::runSimulation(&sim, BackendParams(), o);
  int imu_only = 0;
  for (const KeyframeOutput& out : run.outputs) {
    imu_only += out.keyframe_status == KeyframeStatus::kImuOnly ? 1 : 0;
  }
  std::printf(
      "{\"test\": \"no_features_3s\", \"imu_only\": %d, \"ate_rmse_m\": %.4f, "
      "\"max_error_m\": %.4f}\n",
      imu_only, run.ate_rmse_m, run.max_position_error_m);
  EXPECT_GE(imu_only, 14);
  EXPECT_LT(run.ate_rmse_m, 0.1);
  EXPECT_LT(run.max_position_error_m, 0.3);
}

TEST(VioE2eRobust, StationaryStartOfFiveSeconds) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 30.0, 5.0), 30.0, 23);
  test::SimRunOptions o;
  o.static_init = true;
  const test::SimRun run = test::runSimulation(&sim, BackendParams(), o);
  int zero = 0;
  for (const KeyframeOutput& out : run.outputs) {
    zero += out.keyframe_status == KeyframeStatus::kZeroMotion ? 1 : 0;
  }
  std::printf("{\"test\": \"stationary_start_5s\", \"zero_motion\": %d, \"ate_rmse_m\": %.4f}\n",
              zero, run.ate_rmse_m);
  EXPECT_GE(zero, 15);
  EXPECT_LT(run.ate_rmse_m, 0.05);
}

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The replay on files written by the simulator: with the sequence's ground truth (given-state
// initialization), and without it (static start, evaluated against --groundtruth).
// issue 15: an IMU recording that stops 1 s before the frames is no silent stop of the run:
// the frames after it go on vision (imu_gap keyframes), are counted in summary.json, and no
// keyframe fails.
TEST(VioReplay, ImuEndingBeforeTheFramesIsReported) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / "canopy_vio_replay_imu_end_test").string();
  std::filesystem::remove_all(dir);
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("circle", 6.0, 0.0), 6.0, 32);
  ASSERT_TRUE(datasets::writeSimulationEuroc(&sim, dir + "/seq").isOk());
  const std::string imu_csv = dir + "/seq/mav0/imu0/data.csv";
  {
    std::stringstream in(readFile(imu_csv));
    std::ofstream out(imu_csv);
    std::string line;
    for (int row = 0; std::getline(in, line) && row <= 1000; ++row) out << line << '\n';  // 5 s
  }
  ReplayOptions o;
  o.dataset = dir + "/seq";
  o.out_dir = dir + "/out";
  Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_EQ(s->failed_keyframes, 0);
  EXPECT_GE(s->keyframes, 29);  // all 6 s at 5 keyframes/s, not only the 5 s with IMU
  EXPECT_GE(s->imu_gap_keyframes, 4);
  EXPECT_GT(s->frames_without_imu, 0);
  const std::string json = readFile(o.out_dir + "/summary.json");
  for (const char* key : {"\"imu_gap_keyframes\"", "\"frames_without_imu\"",
                          "\"reinitialized_keyframes\"", "\"outputs_dropped\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  EXPECT_LT(s->ate_rmse_m, 0.05);
  std::filesystem::remove_all(dir);
}

TEST(VioReplay, RealtimeThroughThePipelineReportsEndToEndLatency) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / "canopy_vio_replay_realtime_test").string();
  std::filesystem::remove_all(dir);
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("circle", 6.0, 0.0), 6.0, 31);
  ASSERT_TRUE(datasets::writeSimulationEuroc(&sim, dir + "/seq").isOk());
  ReplayOptions o;
  o.dataset = dir + "/seq";
  o.out_dir = dir + "/out";
  o.realtime_speed = 4.0;  // 6 s of data in 1.5 s
  const auto t0 = std::chrono::steady_clock::now();
  Expected<ReplaySummary> s = runReplay(o);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_GE(wall_s, 1.4);  // paced, not as fast as possible
  // A keyframe per 0.2 s of data unless frames were dropped (a loaded machine).
  EXPECT_GE(s->keyframes + static_cast<int>(s->dropped_frames), 29);
  EXPECT_GE(s->keyframes, 15);
  EXPECT_GT(s->end_to_end_ms_p50, 0.0);
  EXPECT_GE(s->end_to_end_ms_p99, s->end_to_end_ms_p50);
  EXPECT_LT(s->ate_rmse_m, 0.1);
  EXPECT_GT(s->imu_rate_samples, 0u);
  const std::string json = readFile(o.out_dir + "/summary.json");
  for (const char* key : {"\"realtime_speed\": 4", "\"end_to_end_ms_p50\"",
                          "\"end_to_end_ms_p99\"", "\"dropped_frames\"", "\"latency_ms_p99\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  std::printf("{\"test\": \"replay_realtime\", \"end_to_end_ms_p50\": %.2f, "
              "\"end_to_end_ms_p99\": %.2f, \"dropped_frames\": %llu, \"ate_rmse_m\": %.4f}\n",
              s->end_to_end_ms_p50, s->end_to_end_ms_p99,
              static_cast<unsigned long long>(s->dropped_frames), s->ate_rmse_m);
  std::filesystem::remove_all(dir);
}

TEST(VioReplay, WritesTrajectoriesSummaryAndPlots) {
  const std::string dir =
      (std::filesystem::temp_directory_path() / "canopy_vio_replay_test").string();
  std::filesystem::remove_all(dir);
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("circle", 12.0, 2.0), 12.0, 31);
  ASSERT_TRUE(datasets::writeSimulationEuroc(&sim, dir + "/seq").isOk());

  ReplayOptions o;
  o.dataset = dir + "/seq";
  o.out_dir = dir + "/out";
  o.batch = true;
  Expected<ReplaySummary> s = runReplay(o);
  ASSERT_TRUE(s.isOk()) << s.status().toString();
  EXPECT_EQ(s->keyframes, 60);
  EXPECT_TRUE(s->has_groundtruth);
  EXPECT_LT(s->ate_rmse_m, 0.05);
  EXPECT_LT(s->batch_ate_rmse_m, 0.05);
  // The IMU-rate state: one row per IMU sample from the first keyframe on (200 Hz), about as
  // good as the keyframes'.
  EXPECT_GT(s->imu_rate_samples, 2300u);
  EXPECT_LT(s->imu_rate_ate_rmse_m, 0.06);
  for (const char* f :
       {"trajectory.csv", "trajectory.tum", "trajectory_smoothed.tum", "keyframes.csv",
        "imu_rate_trajectory.csv", "summary.json", "eval/trajectory_top.svg", "eval/error_over_time.svg",
        "trajectory_batch.csv", "eval_batch/summary.json"}) {
    EXPECT_TRUE(std::filesystem::exists(o.out_dir + "/" + f)) << f;
  }
  const std::string json = readFile(o.out_dir + "/summary.json");
  for (const char* key :
       {"\"keyframes\": 60", "\"latency_ms_p50\"", "\"latency_ms_p99\"", "\"latency_ms_max\"",
        "\"phase_ms_p50\": {\"preintegrate\"", "\"phase_ms_p99\": {\"preintegrate\"",
        "\"isam2_relinearize\"", "\"peak_rss_mb\"", "\"start_rss_mb\"", "\"warmup_keyframes\": 50",
        "\"heap_mb_after_warmup\"", "\"heap_mb_end\"", "\"ate_rmse_m\"", "\"rpe_trans_mean_pct\"",
        "\"batch_ate_rmse_m\"", "\"imu_rate_ate_rmse_m\""}) {
    EXPECT_NE(json.find(key), std::string::npos) << key << " in " << json;
  }
  // Each phase's p99 is at least its median; the heap figures are there (glibc) and plausible.
  const PhaseMs& p50 = s->phase_ms_p50;
  const PhaseMs& p99 = s->phase_ms_p99;
  EXPECT_GE(p99.update, p50.update);
  EXPECT_GE(p99.isam2_relinearize, p50.isam2_relinearize);
  EXPECT_GE(p99.isam2_eliminate, p50.isam2_eliminate);
  EXPECT_GE(p99.tracks, p50.tracks);
  EXPECT_GT(p50.update, 0.0);
  EXPECT_GT(s->heap_mb_after_warmup, 0.1);
  EXPECT_GT(s->heap_mb_end, 0.1);
  EXPECT_LT(s->heap_mb_end, 1000.0);
  // keyframes.csv: a header naming every phase, and one row per keyframe.
  const std::string rows = readFile(o.out_dir + "/keyframes.csv");
  EXPECT_EQ(std::count(rows.begin(), rows.end(), '\n'), 61);
  const std::string header = rows.substr(0, rows.find('\n'));
  for (const char* column :
       {"preintegrate_ms", "tracks_ms", "update_ms", "relinearize_ms", "ordering_ms",
        "eliminate_ms", "backsubstitute_ms", "marginalize_ms", "output_ms", "backend_ms",
        "explicit_landmarks", "new_landmarks", "marginalized_landmarks", "restarted_tracks"}) {
    EXPECT_NE(header.find(column), std::string::npos) << column << " in " << header;
  }

  // Without ground truth in the sequence: static start (2 s still), evaluated against the
  // moved-away truth. One IMU row is corrupt (an acceleration of 1e300): the replay skips it
  // and goes on.
  {
    const std::string imu_csv = dir + "/seq/mav0/imu0/data.csv";
    std::stringstream in(readFile(imu_csv));
    std::ofstream out(imu_csv);
    std::string line;
    for (int row = 0; std::getline(in, line); ++row) {
      if (row == 1200) {  // 6 s in: t,wx,wy,wz,ax,ay,az
        std::size_t comma = 0;
        for (int c = 0; c < 4; ++c) comma = line.find(',', comma) + 1;
        line = line.substr(0, comma) + "1e300" + line.substr(line.find(',', comma));
      }
      out << line << '\n';
    }
  }
  const std::string gt = dir + "/groundtruth.csv";
  std::filesystem::rename(dir + "/seq/mav0/state_groundtruth_estimate0/data.csv", gt);
  std::filesystem::remove_all(dir + "/seq/mav0/state_groundtruth_estimate0");
  ReplayOptions st;
  st.dataset = dir + "/seq";
  st.groundtruth = gt;
  Expected<ReplaySummary> s2 = runReplay(st);
  ASSERT_TRUE(s2.isOk()) << s2.status().toString();
  EXPECT_GE(s2->keyframes, 50);  // the first second of IMU is the static window
  EXPECT_GE(s2->zero_motion_keyframes, 3);
  EXPECT_EQ(s2->refused_imu_samples, 1);
  EXPECT_EQ(s2->failed_keyframes, 0);
  EXPECT_LT(s2->ate_rmse_m, 0.05);
  std::printf("{\"test\": \"replay\", \"ate_rmse_m\": %.4f, \"static_start_ate_rmse_m\": %.4f}\n",
              s->ate_rmse_m, s2->ate_rmse_m);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace canopy::vio
