// The whole pipeline on 60 s of rendered images, in memory: the simulator's trajectory and IMU,
// the room rendered by RoomRenderer for each stereo frame, the stereo front end, and the back
// end; compared with the same back end fed the simulator's exact tracks (issue 9: the front
// end + back end ATE within 2x of the exact-tracks ATE). Also checks the front end's tracks
// against the true motion (stereo points reprojected into the next frame).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>
#include <unordered_map>
#include <vector>

#include "core/common/timing.h"
#include "datasets/evaluation/trajectory_metrics.h"
#include "datasets/simulator/room_renderer.h"
#include "smart_factors/stereo_camera.h"
#include "tests/vio/sim_driver.h"
#include "vio/frontend/frontend.h"

namespace canopy::frontend {
namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct RenderedRun {
  std::vector<vio::KeyframeOutput> outputs;
  std::vector<datasets::GroundTruthState> truth;  // every IMU step
  double ate_rmse_m = std::nan("");
  int failed_keyframes = 0;
  // Front-end statistics.
  std::vector<double> features_per_frame;
  std::vector<double> track_lengths;  // of every track, in frames
  std::int64_t observations = 0, stereo_observations = 0;
  std::vector<double> reprojection_next_px;
  double render_s = 0.0, frontend_s = 0.0, backend_s = 0.0;
  int frames = 0;
};

// Runs `sim` to its end: renders each frame, tracks it, and feeds the back end like
// vio/tools/replay.cc (IMU in time order, a frame once the IMU reached it; given-state
// initialization from the truth at the first frame).
RenderedRun runRendered(datasets::Simulator* sim) {
  RenderedRun run;
  datasets::RoomRenderer renderer =
      datasets::RoomRenderer::create(*sim, datasets::RoomRendererConfig(), sim->seed()).value();
  const datasets::CameraSensorInfo cam0 = datasets::renderedCameraInfo(sim->config(), 0);
  const datasets::CameraSensorInfo cam1 = datasets::renderedCameraInfo(sim->config(), 1);
  Expected<StereoFrontend> made = StereoFrontend::create(cam0, cam1, FrontendParams());
  EXPECT_TRUE(made.isOk()) << made.status().toString();
  if (!made.isOk()) return run;
  StereoFrontend frontend = std::move(made).value();
  const datasets::StereoTracksCalibration calib = frontend.tracksCalibration();
  const StereoCalibration K =
      StereoCalibration::create(calib.fx, calib.fy, 0.0, calib.cx, calib.cy, calib.baseline)
          .value();
  std::unique_ptr<vio::Backend> backend =
      vio::Backend::create(vio::BackendParams(), vio::test::imuParamsOf(*sim),
                           StereoCamera(K, calib.T_b_c))
          .value();

  datasets::GrayImage left_img, right_img;
  datasets::SimulationStep step;
  datasets::StereoFrame frame;
  // Per track: its length so far, and its last stereo observation (as a camera point) with
  // the true world <- rectified-camera pose of that frame.
  struct TrackState {
    int length = 0;
    bool has_point = false;
    Eigen::Vector3d p_w = Eigen::Vector3d::Zero();
  };
  std::unordered_map<std::int64_t, TrackState> tracks;
  bool started = false;
  while (sim->next(&step)) {
    run.truth.push_back(step.state);
    vio::ImuSample s;
    s.t_ns = step.imu.t_ns;
    s.acc = step.imu.acc;
    s.gyro = step.imu.gyro;
    EXPECT_TRUE(backend->addImu(s).isOk());
    if (!step.has_frame) continue;
    ++run.frames;

    Clock::time_point t0 = Clock::now();
    const Status rendered = renderer.renderStereo(step.state.T_w_b, &left_img, &right_img);
    EXPECT_TRUE(rendered.isOk()) << rendered.toString();
    if (!rendered.isOk()) break;
    run.render_s += secondsSince(t0);
    t0 = Clock::now();
    const cv::Mat left(left_img.height, left_img.width, CV_8UC1, left_img.pixels.data());
    const cv::Mat right(right_img.height, right_img.width, CV_8UC1, right_img.pixels.data());
    const Status tracked = frontend.process(step.frame.t_ns, left, right, &frame);
    EXPECT_TRUE(tracked.isOk()) << tracked.toString();
    run.frontend_s += secondsSince(t0);

    // Statistics and the check against the true motion.
    const Pose3 T_w_c = step.state.T_w_b * calib.T_b_c;
    const Pose3 T_c_w = T_w_c.inverse();
    run.features_per_frame.push_back(static_cast<double>(frame.observations.size()));
    for (const datasets::StereoObservation& o : frame.observations) {
      TrackState& t = tracks[o.track_id];
      ++t.length;
      ++run.observations;
      if (t.has_point) {
        StereoMeasurement z;
        if (StereoCamera::projectCamera(K, T_c_w * t.p_w, &z)) {
          run.reprojection_next_px.push_back(std::hypot(z[0] - o.u_left, z[2] - o.v_left));
        }
      }
      t.has_point = false;
      if (o.hasRight()) {
        ++run.stereo_observations;
        Eigen::Vector3d p_c;
        if (StereoCamera::backprojectCamera(K, StereoMeasurement(o.u_left, o.u_right, o.v_left),
                                            &p_c)) {
          t.p_w = T_w_c * p_c;
          t.has_point = true;
        }
      }
    }

    t0 = Clock::now();
    if (!started) {
      EXPECT_TRUE(backend
                      ->initialize(step.state.t_ns, NavState(step.state.T_w_b, step.state.v_w),
                                   ImuBias(step.state.bias_acc, step.state.bias_gyro))
                      .isOk());
      started = true;
    }
    const Status added = backend->addFrame(vio::test::toBackendFrame(frame, false));
    EXPECT_TRUE(added.isOk()) << added.toString();
    vio::KeyframeOutput out;
    while (backend->popOutput(&out)) {
      if (out.keyframe_status == vio::KeyframeStatus::kFailed) ++run.failed_keyframes;
      run.outputs.push_back(out);
    }
    run.backend_s += secondsSince(t0);
  }
  for (const auto& [id, t] : tracks) run.track_lengths.push_back(t.length);

  eval::Trajectory gt, est;
  for (const datasets::GroundTruthState& g : run.truth) gt.add(g.t_ns, g.T_w_b);
  for (const vio::KeyframeOutput& o : run.outputs) est.add(o.t_ns, o.T_w_b);
  if (est.size() >= 2) {
    Expected<eval::EvaluationResult> e = eval::evaluateTrajectory(gt, est);
    EXPECT_TRUE(e.isOk()) << e.status().toString();
    if (e.isOk()) run.ate_rmse_m = e->ate.translation.rmse;
  }
  return run;
}

TEST(RenderedPipeline, SixtySecondsWithinTwiceTheExactTracksAte) {
  const Clock::time_point t0 = Clock::now();
  constexpr double kDuration = 60.0;
  const datasets::SplineTrajectory trajectory =
      vio::test::proceduralWithStill("lissajous", kDuration, 0.0);
  datasets::Simulator exact_sim = vio::test::makeSimulator(trajectory, kDuration, 91);
  datasets::Simulator rendered_sim = exact_sim;  // the same frames, poses and IMU

  const Clock::time_point t_exact = Clock::now();
  const vio::test::SimRun exact = vio::test::runSimulation(&exact_sim, vio::BackendParams());
  const double exact_s = secondsSince(t_exact);
  // A sharper reference: the same landmarks' tracks without pixel noise or outliers (the
  // simulator's default tracks carry 1 px of noise and 1 % outliers, far worse than the
  // front end's ~0.06 px).
  datasets::SimulatorConfig clean_config;
  clean_config.pixel_noise_sigma = 0.0;
  clean_config.outlier_fraction = 0.0;
  datasets::Simulator clean_sim =
      datasets::Simulator::create(trajectory, clean_config, 91, kDuration).value();
  const vio::test::SimRun clean = vio::test::runSimulation(&clean_sim, vio::BackendParams());
  const RenderedRun run = runRendered(&rendered_sim);

  std::vector<double> lengths = run.track_lengths;
  const double stereo_fraction =
      run.observations > 0
          ? static_cast<double>(run.stereo_observations) / static_cast<double>(run.observations)
          : 0.0;
  const double mean_features =
      run.features_per_frame.empty()
          ? 0.0
          : std::accumulate(run.features_per_frame.begin(), run.features_per_frame.end(), 0.0) /
                static_cast<double>(run.features_per_frame.size());
  const double min_features =
      run.features_per_frame.empty()
          ? 0.0
          : *std::min_element(run.features_per_frame.begin(), run.features_per_frame.end());
  std::printf(
      "{\"test\": \"rendered_pipeline_60s\", \"frames\": %d, \"keyframes\": %zu, "
      "\"exact_keyframes\": %zu, "
      "\"failed_keyframes\": %d, \"ate_rmse_m\": %.4f, \"exact_tracks_ate_rmse_m\": %.4f, "
      "\"noise_free_tracks_ate_rmse_m\": %.4f, "
      "\"ratio\": %.3f, \"features_per_frame_mean\": %.1f, \"features_per_frame_median\": %.1f, "
      "\"features_per_frame_min\": %.0f, \"tracks\": %zu, \"track_length_median\": %.1f, "
      "\"stereo_fraction\": %.3f, \"reprojection_next_median_px\": %.3f, "
      "\"render_ms_per_pair\": %.2f, \"frontend_ms_per_frame\": %.2f, "
      "\"backend_ms_per_frame\": %.2f, \"exact_run_s\": %.2f, \"wall_s\": %.2f}\n",
      run.frames, run.outputs.size(), exact.outputs.size(), run.failed_keyframes, run.ate_rmse_m,
      exact.ate_rmse_m, clean.ate_rmse_m, run.ate_rmse_m / exact.ate_rmse_m, mean_features,
      median(run.features_per_frame), min_features, lengths.size(), median(lengths),
      stereo_fraction, median(run.reprojection_next_px),
      1e3 * run.render_s / std::max(run.frames, 1), 1e3 * run.frontend_s / std::max(run.frames, 1),
      1e3 * run.backend_s / std::max(run.frames, 1), exact_s, secondsSince(t0));

  ASSERT_EQ(run.frames, 1200);
  // A keyframe every 0.2 s (BackendParams::keyframe_interval_s), or earlier when tracks are
  // lost.
  EXPECT_GE(exact.outputs.size(), 295u);
  EXPECT_GE(run.outputs.size(), 295u);
  EXPECT_EQ(run.failed_keyframes, 0);
  EXPECT_LT(exact.ate_rmse_m, 0.05);
  EXPECT_LE(run.ate_rmse_m, 2.0 * exact.ate_rmse_m);
  // ... and within 2x of noise-free, outlier-free tracks of the same landmarks too.
  EXPECT_EQ(clean.outputs.size(), exact.outputs.size());
  EXPECT_LE(run.ate_rmse_m, 2.0 * clean.ate_rmse_m);
  EXPECT_LT(run.ate_rmse_m, 0.1);
  // The front end itself: enough features, tracks that last, stereo matches, and pixels that
  // agree with the true motion.
  EXPECT_GE(median(run.features_per_frame), 100.0);
  EXPECT_GE(median(lengths), 5.0);
  EXPECT_GT(stereo_fraction, 0.6);
  EXPECT_GT(run.reprojection_next_px.size(), 50000u);
  EXPECT_LT(median(run.reprojection_next_px), 0.3);
}

// A fast pan (0.2 rad per frame, ~90 px of image motion: 4 rad/s at 20 Hz) in front of the
// rendered room: plain KLT (starting at the old positions) loses most tracks, KLT started at
// the gyro's prediction through K·R·K⁻¹ keeps them, at the right place.
TEST(RenderedPipeline, RotationPriorKeepsTracksThroughAFastPan) {
  datasets::SimulatorConfig config;
  config.T_b_c = Pose3();  // body = left camera
  const Eigen::Vector3d room_min(0, 0, 0), room_max(8, 8, 4);
  datasets::RoomRenderer renderer =
      datasets::RoomRenderer::create(room_min, room_max, datasets::renderCameraOf(config),
                                     datasets::RoomRendererConfig(), 5)
          .value();
  const datasets::CameraSensorInfo cam0 = datasets::renderedCameraInfo(config, 0);
  const datasets::CameraSensorInfo cam1 = datasets::renderedCameraInfo(config, 1);
  StereoFrontend plain = StereoFrontend::create(cam0, cam1).value();
  StereoFrontend primed = StereoFrontend::create(cam0, cam1).value();
  const datasets::StereoTracksCalibration calib = primed.tracksCalibration();
  const StereoCalibration K =
      StereoCalibration::create(calib.fx, calib.fy, 0.0, calib.cx, calib.cy, calib.baseline)
          .value();
  // Looking along world +x from the room centre (camera y down), panning about the vertical.
  Eigen::Matrix3d R0;
  R0.col(0) = Eigen::Vector3d(0, -1, 0);
  R0.col(1) = Eigen::Vector3d(0, 0, -1);
  R0.col(2) = Eigen::Vector3d(1, 0, 0);
  const Eigen::Vector3d centre(4.0, 4.0, 2.0);
  constexpr double kStep = 0.2;  // rad per frame
  constexpr int kFrames = 8;
  datasets::GrayImage left_img, right_img;
  datasets::StereoFrame plain_frame, primed_frame;
  std::unordered_map<std::int64_t, Eigen::Vector3d> prev_points;  // primed tracks, world
  int plain_kept = 0, primed_kept = 0, carried = 0;
  std::vector<double> errors;
  Pose3 prev_T_w_c;
  for (int k = 0; k < kFrames; ++k) {
    const Pose3 T_w_b(Rot3::fromApproximateMatrix(R0) * Rot3::exp(Eigen::Vector3d(0, kStep * k, 0)),
                      centre);
    ASSERT_TRUE(renderer.renderStereo(T_w_b, &left_img, &right_img).isOk());
    const cv::Mat left(left_img.height, left_img.width, CV_8UC1, left_img.pixels.data());
    const cv::Mat right(right_img.height, right_img.width, CV_8UC1, right_img.pixels.data());
    const std::int64_t t_ns = 1000000000LL + k * 50000000LL;
    const Pose3 T_w_c = T_w_b * calib.T_b_c;
    ASSERT_TRUE(plain.process(t_ns, left, right, &plain_frame).isOk());
    if (k == 0) {
      ASSERT_TRUE(primed.process(t_ns, left, right, &primed_frame).isOk());
    } else {
      const Eigen::Matrix3d R_cur_prev =
          T_w_c.rotation().matrix().transpose() * prev_T_w_c.rotation().matrix();
      cv::Matx33d R;
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) R(r, c) = R_cur_prev(r, c);
      }
      ASSERT_TRUE(primed.process(t_ns, left, right, R, &primed_frame).isOk());
      plain_kept += plain.tracker().stats().tracked;
      primed_kept += primed.tracker().stats().tracked;
    }
    // The primed tracks agree with the true motion: last frame's stereo points, reprojected.
    std::unordered_map<std::int64_t, Eigen::Vector3d> points;
    for (const datasets::StereoObservation& o : primed_frame.observations) {
      auto it = prev_points.find(o.track_id);
      if (it != prev_points.end()) {
        StereoMeasurement z;
        if (StereoCamera::projectCamera(K, T_w_c.inverse() * it->second, &z)) {
          errors.push_back(std::hypot(z[0] - o.u_left, z[2] - o.v_left));
        }
      }
      Eigen::Vector3d p_c;
      if (o.hasRight() && StereoCamera::backprojectCamera(
                              K, StereoMeasurement(o.u_left, o.u_right, o.v_left), &p_c)) {
        points[o.track_id] = T_w_c * p_c;
      }
    }
    if (k > 0) carried += static_cast<int>(primed_frame.observations.size());
    prev_points.swap(points);
    prev_T_w_c = T_w_c;
  }
  std::printf(
      "{\"test\": \"rotation_prior_fast_pan\", \"rad_per_frame\": %.2f, "
      "\"plain_tracked_per_frame\": %.1f, \"primed_tracked_per_frame\": %.1f, "
      "\"primed_reprojection_median_px\": %.3f}\n",
      kStep, plain_kept / (kFrames - 1.0), primed_kept / (kFrames - 1.0), median(errors));
  EXPECT_GT(carried, 0);
  EXPECT_LT(plain_kept, primed_kept / 3);
  EXPECT_GT(primed_kept / (kFrames - 1.0), 100.0);
  EXPECT_GT(errors.size(), 400u);
  EXPECT_LT(median(errors), 0.3);
}

}  // namespace
}  // namespace canopy::frontend
