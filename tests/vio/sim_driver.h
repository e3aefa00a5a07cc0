// Drives vio::Backend with the simulator in memory (no files) and measures the result:
// given-state or static initialization, optional stretches without features, and the ATE
// (position+yaw alignment) of the keyframe outputs against the simulator's truth.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "datasets/evaluation/trajectory_metrics.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulator.h"
#include "vio/backend/backend.h"

namespace canopy::vio::test {

constexpr std::int64_t kNsPerS = 1000000000;

struct SimRun {
  std::vector<KeyframeOutput> outputs;
  std::vector<datasets::GroundTruthState> truth;  // at each output time
  double ate_rmse_m = std::nan("");
  double max_position_error_m = 0.0;  // unaligned, against the truth
  int frames_refused = 0;
  int rejected_tracks = 0;     // summed over the keyframes
  int gated_observations = 0;  // summed over the keyframes
};

struct SimRunOptions {
  bool static_init = false;
  // Frames inside [start, start + duration) (seconds from the sequence start) are given
  // without observations.
  double blackout_start_s = -1.0;
  double blackout_duration_s = 0.0;
  int covariance_every = 0;  // request the covariance every n keyframes
  // Every track whose id is a multiple of this (0: none) is an outlier track: all its
  // observations displaced by the same 20 px in a direction that depends on the id (a
  // front end's wrong association that persists).
  int outlier_track_every = 0;
  // Called with the back end after each keyframe's output (e.g. to look into its smoother).
  std::function<void(const Backend&, const KeyframeOutput&)> on_output;
};

inline ImuParams imuParamsOf(const datasets::Simulator& sim) {
  const datasets::ImuSensorInfo info = sim.imuSensorInfo();
  ImuParams imu;
  imu.gyro_noise_density = info.gyro_noise_density;
  imu.accel_noise_density = info.acc_noise_density;
  imu.gyro_random_walk = info.gyro_random_walk;
  imu.accel_random_walk = info.acc_random_walk;
  imu.gravity_w = Eigen::Vector3d(0.0, 0.0, -sim.config().gravity);
  return imu;
}

inline StereoCamera cameraOf(const datasets::Simulator& sim) {
  const datasets::StereoTracksCalibration c = sim.tracksCalibration();
  return StereoCamera(StereoCalibration::create(c.fx, c.fy, 0.0, c.cx, c.cy, c.baseline).value(),
                      c.T_b_c);
}

inline StereoFrame toBackendFrame(const datasets::StereoFrame& f, bool blank,
                                  int outlier_track_every = 0) {
  StereoFrame out;
  out.t_ns = f.t_ns;
  if (blank) return out;
  for (const datasets::StereoObservation& o : f.observations) {
    TrackObservation t{o.track_id, o.u_left, o.v_left, o.hasRight() ? o.u_right : std::nan("")};
    if (outlier_track_every > 0 && o.track_id % outlier_track_every == 0) {
      const double angle = static_cast<double>(o.track_id) * 0.7;
      t.u_left += 20.0 * std::cos(angle);
      t.u_right += 20.0 * std::cos(angle);
      t.v_left += 20.0 * std::sin(angle);
    }
    out.observations.push_back(t);
  }
  return out;
}

// Feeds one simulator step to `backend`: its IMU sample, and on a frame step the frame (the
// first one initializes the back end from the true state). False on a step without a frame.
inline bool feedStep(Backend* backend, const datasets::SimulationStep& step, bool* started) {
  EXPECT_TRUE(backend->addImu({step.imu.t_ns, step.imu.acc, step.imu.gyro}).isOk());
  if (!step.has_frame) return false;
  if (!*started) {
    EXPECT_TRUE(backend
                    ->initialize(step.state.t_ns, NavState(step.state.T_w_b, step.state.v_w),
                                 ImuBias(step.state.bias_acc, step.state.bias_gyro))
                    .isOk());
    *started = true;
  }
  const Status st = backend->addFrame(toBackendFrame(step.frame, false));
  EXPECT_TRUE(st.isOk()) << st.toString();
  return true;
}

// Runs `sim` to its end through a backend made with `params`.
inline SimRun runSimulation(datasets::Simulator* sim, const BackendParams& params,
                            const SimRunOptions& options = {}) {
  SimRun run;
  std::unique_ptr<Backend> backend =
      Backend::create(params, imuParamsOf(*sim), cameraOf(*sim)).value();
  const std::int64_t t0 = sim->startNs();
  datasets::SimulationStep step;
  std::vector<datasets::GroundTruthState> truth;
  bool started = false;
  while (sim->next(&step)) {
    truth.push_back(step.state);
    ImuSample s;
    s.t_ns = step.imu.t_ns;
    s.acc = step.imu.acc;
    s.gyro = step.imu.gyro;
    EXPECT_TRUE(backend->addImu(s).isOk());
    if (!step.has_frame) continue;
    if (!started) {
      if (options.static_init) {
        EXPECT_TRUE(backend->initializeStatic().isOk());
      } else {
        EXPECT_TRUE(backend
                        ->initialize(step.state.t_ns, NavState(step.state.T_w_b, step.state.v_w),
                                     ImuBias(step.state.bias_acc, step.state.bias_gyro))
                        .isOk());
      }
      started = true;
    }
    const double t_s = static_cast<double>(step.frame.t_ns - t0) * 1e-9;
    const bool blank = t_s >= options.blackout_start_s &&
                       t_s < options.blackout_start_s + options.blackout_duration_s;
    if (options.covariance_every > 0 &&
        backend->numKeyframes() % static_cast<std::uint64_t>(options.covariance_every) == 0) {
      backend->requestCovariance();
    }
    const Status st =
        backend->addFrame(toBackendFrame(step.frame, blank, options.outlier_track_every));
    EXPECT_TRUE(st.isOk()) << st.toString();
    KeyframeOutput out;
    while (backend->popOutput(&out)) {
      EXPECT_TRUE(out.status.isOk()) << out.status.toString();
      run.truth.push_back(step.state);
      run.rejected_tracks += out.stats.rejected_tracks;
      run.gated_observations += out.stats.gated_observations;
      if (options.on_output) options.on_output(*backend, out);
      run.outputs.push_back(out);
    }
  }
  run.frames_refused = backend->framesBeforeInit();
  eval::Trajectory gt, est;
  for (const datasets::GroundTruthState& g : truth) gt.add(g.t_ns, g.T_w_b);
  for (std::size_t i = 0; i < run.outputs.size(); ++i) {
    est.add(run.outputs[i].t_ns, run.outputs[i].T_w_b);
    run.max_position_error_m =
        std::max(run.max_position_error_m,
                 (run.outputs[i].T_w_b.translation() - run.truth[i].T_w_b.translation()).norm());
  }
  if (est.size() >= 2) {
    Expected<eval::EvaluationResult> e = eval::evaluateTrajectory(gt, est);
    if (e.isOk()) run.ate_rmse_m = e->ate.translation.rmse;
  }
  return run;
}

// The named procedural trajectory, `duration_s` long, optionally held still for `still_s`
// first (a smooth start: the time is warped by a quadratic ramp over 2 s).
inline datasets::SplineTrajectory proceduralWithStill(const std::string& name, double duration_s,
                                                      double still_s) {
  const std::int64_t spacing = kNsPerS / 10;
  if (still_s <= 0.0) {
    return datasets::proceduralTrajectory(name, duration_s + 1.0, spacing).value();
  }
  constexpr double kRamp = 2.0;
  std::vector<datasets::StampedPose> poses;
  for (double t = 0.0; t <= duration_s + 1.0; t += 0.01) {
    double tau = 0.0;
    if (t > still_s + kRamp) {
      tau = t - still_s - 0.5 * kRamp;
    } else if (t > still_s) {
      tau = (t - still_s) * (t - still_s) / (2.0 * kRamp);
    }
    datasets::StampedPose p;
    p.t_ns = datasets::kProceduralStartNs + static_cast<std::int64_t>(std::llround(t * 1e9));
    p.T_w_b = datasets::proceduralPose(name, tau).value();
    poses.push_back(p);
  }
  return datasets::SplineTrajectory::fit(poses, spacing, kNsPerS).value();
}

inline datasets::Simulator makeSimulator(const datasets::SplineTrajectory& trajectory,
                                         double duration_s, std::uint64_t seed,
                                         double outlier_fraction = 0.01) {
  datasets::SimulatorConfig config;
  config.outlier_fraction = outlier_fraction;
  return datasets::Simulator::create(trajectory, config, seed, duration_s).value();
}

}  // namespace canopy::vio::test
