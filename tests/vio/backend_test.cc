// vio::Backend on short simulated sequences (in memory): inputs that must be refused with the
// state unchanged, given-state and static initialization, the sliding window with freezing,
// covariance output, zero motion, a stretch without features, and the batch problem.
#include "vio/backend/backend.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <unordered_map>
#include <unordered_set>

#include "core/batch/batch_solver.h"
#include "smart_factors/stereo_projection_factor.h"
#include "tests/vio/sim_driver.h"

namespace canopy::vio {
namespace {

using test::kNsPerS;

BackendParams shortWindow() {
  BackendParams p;
  p.lag_s = 2.0;
  return p;
}

std::unique_ptr<Backend> makeBackend(const BackendParams& params = BackendParams()) {
  const StereoCamera camera(StereoCalibration::create(458, 457, 0, 367, 248, 0.11).value());
  return Backend::create(params, ImuParams::euroc(), camera).value();
}

ImuSample still(std::int64_t t) {
  ImuSample s;
  s.t_ns = t;
  s.acc = Eigen::Vector3d(0, 0, 9.81);
  return s;
}

TEST(Backend, CreateRefusesBadParameters) {
  BackendParams p;
  p.pixel_sigma = -1.0;
  const StereoCamera camera(StereoCalibration::create(458, 457, 0, 367, 248, 0.11).value());
  Expected<std::unique_ptr<Backend>> b = Backend::create(p, ImuParams::euroc(), camera);
  ASSERT_FALSE(b.isOk());
  EXPECT_EQ(b.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(b.status().message().find("pixel_sigma"), std::string::npos);
  ImuParams imu = ImuParams::euroc();
  imu.gyro_noise_density = std::nan("");
  EXPECT_FALSE(Backend::create(BackendParams(), imu, camera).isOk());
}

TEST(Backend, RefusesBadImuWithoutChange) {
  std::unique_ptr<Backend> b = makeBackend();
  ASSERT_TRUE(b->addImu(still(100)).isOk());
  ImuSample nan_sample = still(200);
  nan_sample.gyro.x() = std::nan("");
  EXPECT_EQ(b->addImu(nan_sample).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(b->addImu(still(100)).code(), StatusCode::kAlreadyExists);
  const Status back = b->addImu(still(50));
  EXPECT_EQ(back.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(back.message().find("50 ns"), std::string::npos) << back.message();
  // Finite but not a measurement: beyond any IMU's range (it would overflow the
  // preintegration to infinity and fail every keyframe from then on).
  ImuSample absurd = still(200);
  absurd.acc.x() = 1e300;
  const Status huge = b->addImu(absurd);
  EXPECT_EQ(huge.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(huge.message().find("200 ns"), std::string::npos) << huge.message();
  absurd = still(200);
  absurd.gyro.z() = -1e5;
  EXPECT_EQ(b->addImu(absurd).code(), StatusCode::kInvalidArgument);
  // The refused samples left nothing behind: the next one in order is accepted.
  EXPECT_TRUE(b->addImu(still(200)).isOk());
}

TEST(Backend, KeyframesContinueAfterARefusedImuSpike) {
  // A stationary run with one garbage IMU sample in the middle: it is refused, and every
  // keyframe, including those whose interval it falls in, is solved.
  std::unique_ptr<Backend> b = makeBackend();
  ASSERT_TRUE(b->initialize(0, NavState(), ImuBias()).isOk());
  std::int64_t t = 0;
  int keyframes = 0;
  KeyframeOutput out;
  for (int k = 0; k < 30; ++k) {
    for (int i = 0; i < 40; ++i, t += 5000000) {
      ImuSample s = still(t);
      if (k == 15 && i == 3) {
        s.acc.x() = 1e300;
        EXPECT_EQ(b->addImu(s).code(), StatusCode::kInvalidArgument);
        continue;
      }
      ASSERT_TRUE(b->addImu(s).isOk());
    }
    StereoFrame f;
    f.t_ns = t - 5000000;
    for (int j = 0; j < 30; ++j) {
      f.observations.push_back({j, 100.0 + 17.0 * j, 100.0 + 9.0 * j, 90.0 + 17.0 * j});
    }
    ASSERT_TRUE(b->addFrame(f).isOk());
    while (b->popOutput(&out)) {
      ++keyframes;
      EXPECT_TRUE(out.status.isOk()) << out.status.toString();
      EXPECT_NE(out.keyframe_status, KeyframeStatus::kFailed);
      EXPECT_LT(out.T_w_b.translation().norm(), 0.05) << "keyframe " << out.index;
    }
  }
  EXPECT_GE(keyframes, 25);
}

TEST(Backend, RefusesFramesBeforeInitializationAndBadFrames) {
  std::unique_ptr<Backend> b = makeBackend();
  StereoFrame f;
  f.t_ns = 1000;
  f.observations = {{1, 100, 100, 90}};
  EXPECT_EQ(b->addFrame(f).code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(b->initialize(500, NavState(), ImuBias()).isOk());
  EXPECT_EQ(b->initialize(500, NavState(), ImuBias()).code(), StatusCode::kFailedPrecondition);
  StereoFrame early = f;
  early.t_ns = 400;
  EXPECT_EQ(b->addFrame(early).code(), StatusCode::kFailedPrecondition);
  StereoFrame nan_frame = f;
  nan_frame.observations.push_back({2, std::nan(""), 5, 3});
  const Status st = b->addFrame(nan_frame);
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("track 2"), std::string::npos) << st.message();
  StereoFrame twice = f;
  twice.observations.push_back({1, 120, 100, 110});
  EXPECT_EQ(b->addFrame(twice).code(), StatusCode::kInvalidArgument);
  // A valid frame waits for the IMU, then becomes keyframe 0.
  ASSERT_TRUE(b->addFrame(f).isOk());
  EXPECT_EQ(b->addFrame(f).code(), StatusCode::kAlreadyExists);
  StereoFrame older = f;
  older.t_ns = 900;
  EXPECT_EQ(b->addFrame(older).code(), StatusCode::kInvalidArgument);
  KeyframeOutput out;
  EXPECT_FALSE(b->popOutput(&out));
  EXPECT_EQ(b->numKeyframes(), 0u);
  ASSERT_TRUE(b->addImu(still(500)).isOk());
  EXPECT_FALSE(b->popOutput(&out));  // the IMU does not reach the frame yet
  ASSERT_TRUE(b->addImu(still(1000)).isOk());
  ASSERT_TRUE(b->popOutput(&out));
  EXPECT_TRUE(out.status.isOk()) << out.status.toString();
  EXPECT_EQ(out.index, 0u);
  EXPECT_EQ(out.t_ns, 1000);
  EXPECT_EQ(b->numKeyframes(), 1u);
}

TEST(Backend, TracksTheSimulatedTrajectoryWithMarginalization) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 8.0, 0.0), 8.0, 3);
  const test::SimRun run = test::runSimulation(&sim, shortWindow());
  ASSERT_GE(run.outputs.size(), 39u);
  int tracking = 0;
  for (const KeyframeOutput& o : run.outputs) {
    tracking += o.keyframe_status == KeyframeStatus::kTracking ? 1 : 0;
  }
  EXPECT_GE(tracking, static_cast<int>(run.outputs.size()) - 2);
  const BackendStats& last = run.outputs.back().stats;
  EXPECT_GT(last.smart_factors, 50);
  EXPECT_GT(last.landmarks, 50);
  EXPECT_GT(last.extended_tracks, 20);
  int marginalized = 0, frozen = 0;
  for (const KeyframeOutput& o : run.outputs) {
    marginalized += o.stats.marginalized;
    frozen += o.stats.frozen_tracks;
  }
  // 2 s window at 5 Hz: every keyframe beyond the 11th pushes one (x, v, b) out.
  EXPECT_EQ(marginalized, 3 * (static_cast<int>(run.outputs.size()) - 11));
  EXPECT_GT(frozen, 100);
  EXPECT_LT(run.max_position_error_m, 0.1);
  EXPECT_LT(run.ate_rmse_m, 0.03);
  std::printf(
      "{\"test\": \"backend_short\", \"keyframes\": %zu, \"ate_rmse_m\": %.4f, "
      "\"max_error_m\": %.4f}\n",
      run.outputs.size(), run.ate_rmse_m, run.max_position_error_m);
}

TEST(Backend, WindowHoldsNoSmartFactorOnMarginalizedPoses) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("circle", 5.0, 0.0), 5.0, 4);
  BackendParams p = shortWindow();
  p.lag_keyframes = 6;
  std::unique_ptr<Backend> b =
      Backend::create(p, test::imuParamsOf(sim), test::cameraOf(sim)).value();
  datasets::SimulationStep step;
  bool started = false;
  while (sim.next(&step)) {
    if (!test::feedStep(b.get(), step, &started)) continue;
    KeyframeOutput out;
    while (b->popOutput(&out)) ASSERT_TRUE(out.status.isOk()) << out.status.toString();
    // Every factor's keys are live; the window holds lag_keyframes poses.
    const Values estimate = b->smoother().calculateEstimate();
    const FactorGraph& g = b->smoother().factors();
    for (FactorSlot s = 0; s < g.numSlots(); ++s) {
      const NonlinearFactor* f = g.at(s);
      if (f == nullptr) continue;
      for (Key k : f->keys()) ASSERT_TRUE(estimate.exists(k)) << "slot " << s << " uses " << k;
    }
    int poses = 0;
    for (const auto& kv : estimate) poses += kv.first.chr() == 'x' ? 1 : 0;
    ASSERT_LE(poses, 6);
  }
  EXPECT_GT(b->numKeyframes(), 20u);
}

// Tracks that outlive the window (no track length limit: a track lives 5 s on average, the
// window is 2 s) with landmark_continuity on and off, on the same simulated sequence. On:
// smart factors reaching the window edge become landmarks L(track), which are observed,
// stamped with the time of their oldest observing pose in the window (re-stamped as those
// leave), and marginalized with their newest observation; no observed track restarts as a
// new smart factor; the state stays finite and the ATE is no worse than off. Off: the
// tracks restart at the edge and no landmark exists.
TEST(Backend, LandmarkContinuityKeepsOneLandmarkPerLongTrack) {
  struct Totals {
    int new_landmarks = 0, observations = 0, marginalized = 0, restarted = 0, max_live = 0;
    int restamps = 0;
    std::unordered_map<Key, std::int64_t> stamps;
  };
  auto run = [](bool continuity, Totals* totals) {
    datasets::SimulatorConfig config;
    config.max_track_length_frames = 0;
    datasets::Simulator sim =
        datasets::Simulator::create(test::proceduralWithStill("lissajous", 12.0, 0.0), config, 21,
                                    12.0)
            .value();
    BackendParams p = shortWindow();
    p.landmark_continuity = continuity;
    test::SimRunOptions o;
    o.on_output = [totals](const Backend& b, const KeyframeOutput& out) {
      const BackendStats& s = out.stats;
      totals->new_landmarks += s.new_landmarks;
      totals->observations += s.landmark_observations;
      totals->marginalized += s.marginalized_landmarks;
      totals->restarted += s.restarted_tracks;
      totals->max_live = std::max(totals->max_live, s.explicit_landmarks);
      const FixedLagSmoother& sm = b.smoother();
      int landmarks = 0;
      for (const auto& [key, t] : sm.timestamps()) {
        if (key.chr() != L(0).chr()) continue;
        ++landmarks;
        EXPECT_TRUE(sm.estimate().at<Eigen::Vector3d>(key).allFinite()) << key;
        // The stamp is that of the oldest pose with a projection factor on the landmark.
        std::int64_t oldest = std::numeric_limits<std::int64_t>::max();
        for (FactorSlot slot : sm.isam2().factorsOf(key)) {
          const auto* f = dynamic_cast<const StereoProjectionFactor*>(sm.factors().at(slot));
          if (f != nullptr) oldest = std::min(oldest, sm.timestamps().at(f->keys()[0]));
        }
        EXPECT_EQ(t, oldest) << key << " at keyframe " << out.index;
        auto [it, is_new] = totals->stamps.try_emplace(key, t);
        if (!is_new && it->second != t) ++totals->restamps;
        it->second = t;
      }
      EXPECT_EQ(landmarks, s.explicit_landmarks) << "keyframe " << out.index;
      EXPECT_TRUE(out.T_w_b.translation().allFinite() && out.v_w.allFinite());
    };
    return test::runSimulation(&sim, p, o);
  };
  Totals on, off;
  const test::SimRun with = run(true, &on);
  const test::SimRun without = run(false, &off);
  ASSERT_GE(with.outputs.size(), 59u);
  EXPECT_EQ(with.outputs.size(), without.outputs.size());
  for (const KeyframeOutput& o : with.outputs) {
    EXPECT_NE(o.keyframe_status, KeyframeStatus::kFailed) << o.index;
  }
  EXPECT_GT(on.new_landmarks, 50);
  EXPECT_GT(on.observations, 5 * on.new_landmarks);
  EXPECT_GT(on.restamps, on.new_landmarks);
  EXPECT_GT(on.marginalized, 20);
  EXPECT_GT(on.max_live, 20);
  EXPECT_EQ(on.restarted, 0);
  EXPECT_GT(off.restarted, 50);
  EXPECT_EQ(off.new_landmarks + off.observations + off.max_live, 0);
  EXPECT_LE(with.ate_rmse_m, without.ate_rmse_m);
  EXPECT_LT(with.max_position_error_m, 0.1);
  std::printf(
      "{\"test\": \"landmark_continuity\", \"keyframes\": %zu, \"ate_on_m\": %.4f, "
      "\"ate_off_m\": %.4f, \"new_landmarks\": %d, \"landmark_observations\": %d, "
      "\"restamps\": %d, \"marginalized_landmarks\": %d, \"max_live_landmarks\": %d, "
      "\"restarted_off\": %d}\n",
      with.outputs.size(), with.ate_rmse_m, without.ate_rmse_m, on.new_landmarks,
      on.observations, on.restamps, on.marginalized, on.max_live, off.restarted);
}

TEST(Backend, CovarianceOnRequestIsConsistent) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 8.0, 0.0), 8.0, 5);
  test::SimRunOptions o;
  o.covariance_every = 3;
  const test::SimRun run = test::runSimulation(&sim, shortWindow(), o);
  int with = 0;
  double nees = 0.0;
  for (std::size_t i = 0; i < run.outputs.size(); ++i) {
    const KeyframeOutput& out = run.outputs[i];
    if (!out.covariance) continue;
    ++with;
    const Matrix15d& P = *out.covariance;
    EXPECT_TRUE(P.isApprox(P.transpose(), 1e-9));
    EXPECT_EQ(Eigen::LLT<Matrix15d>(P).info(), Eigen::Success);  // positive definite
    const Eigen::Matrix<double, 6, 1> e = run.truth[i].T_w_b.boxminus(out.T_w_b);
    nees += e.dot(P.topLeftCorner<6, 6>().ldlt().solve(e));
  }
  EXPECT_EQ(with, static_cast<int>((run.outputs.size() + 2) / 3));
  nees /= with;
  // One short run. Over simulator seeds 1-12 this run's mean NEES is 2.2-5.0 for the 6 pose
  // degrees of freedom (0.37-0.83 per dof: the estimate is on the cautious side); the band
  // fails an estimate over-confident by 1.3x or cautious by 4x against that (the e2e tests
  // check the average over long runs per dof).
  EXPECT_GT(nees, 1.5);
  EXPECT_LT(nees, 8.0);
}

TEST(Backend, StaticStartInitializesAndDetectsZeroMotion) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 9.0, 3.0), 9.0, 6);
  test::SimRunOptions o;
  o.static_init = true;
  const test::SimRun run = test::runSimulation(&sim, shortWindow(), o);
  ASSERT_GE(run.outputs.size(), 25u);
  // Initialized at the first frame with 1 s of still IMU before it (the 21st frame).
  EXPECT_EQ(run.frames_refused, 20);
  int zero = 0;
  for (std::size_t i = 0; i < run.outputs.size(); ++i) {
    const double t = static_cast<double>(run.outputs[i].t_ns - sim.startNs()) * 1e-9;
    const bool is_zero = run.outputs[i].keyframe_status == KeyframeStatus::kZeroMotion;
    if (t > 5.0) {
      EXPECT_FALSE(is_zero) << "moving at " << t << " s";
    }
    zero += is_zero ? 1 : 0;
  }
  EXPECT_GE(zero, 8);  // 1 s .. 3 s at 5 Hz, less the first keyframe
  // Gravity direction right: the aligned trajectory (position + yaw) is accurate.
  EXPECT_LT(run.ate_rmse_m, 0.05);
  std::printf("{\"test\": \"static_start\", \"zero_motion_keyframes\": %d, \"ate_rmse_m\": %.4f}\n",
              zero, run.ate_rmse_m);
}

// A platform standing with its rotors running: the samples vibrate far beyond the static
// spreads (here ±3 m/s² and ±0.3 rad/s, alternating sample to sample; EuRoC V1_01's first
// second has 7.7 m/s² and 0.58 rad/s peak to peak) but their 0.1 s means do not, and the
// static start takes it. A slow turn (0.1 rad/s over the last 0.7 s of the window) moves the
// means and is refused.
bool staticStartWith(double turn_rate) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("circle", 3.0, 0.0), 3.0, 1);
  std::unique_ptr<Backend> b =
      Backend::create(shortWindow(), test::imuParamsOf(sim), test::cameraOf(sim)).value();
  EXPECT_TRUE(b->initializeStatic().isOk());
  constexpr std::int64_t kDt = 5'000'000;  // 200 Hz
  for (int i = 0; i <= 250; ++i) {
    const double sign = i % 2 == 0 ? 1.0 : -1.0;
    ImuSample s;
    s.t_ns = i * kDt;
    s.acc = Eigen::Vector3d(0.0, 0.0, 9.81) + sign * Eigen::Vector3d(3.0, -3.0, 3.0);
    s.gyro = sign * Eigen::Vector3d(0.3, 0.3, -0.3);
    if (i >= 100) s.gyro.z() += turn_rate;
    EXPECT_TRUE(b->addImu(s).isOk());
  }
  StereoFrame frame;
  frame.t_ns = 240 * kDt;  // 1.2 s: the second before it is the static window
  frame.observations.push_back({0, 300.0, 200.0, 290.0});
  const Status st = b->addFrame(frame);
  return st.isOk() && b->initialized() && b->framesBeforeInit() == 0;
}

TEST(Backend, StaticStartThroughVibrationButNotThroughATurn) {
  EXPECT_TRUE(staticStartWith(0.0));
  EXPECT_FALSE(staticStartWith(0.1));
}

TEST(Backend, NoFeaturesForTwoSecondsContinuesOnTheImu) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 8.0, 0.0), 8.0, 7);
  test::SimRunOptions o;
  o.blackout_start_s = 3.0;
  o.blackout_duration_s = 2.0;
  const test::SimRun run = test::runSimulation(&sim, shortWindow(), o);
  int imu_only = 0;
  for (const KeyframeOutput& o2 : run.outputs) {
    EXPECT_TRUE(o2.status.isOk());
    imu_only += o2.keyframe_status == KeyframeStatus::kImuOnly ? 1 : 0;
  }
  EXPECT_GE(imu_only, 9);
  EXPECT_LT(run.max_position_error_m, 0.3);
}

TEST(Backend, KeyframeSelectionByTimeAndByTrackCount) {
  const datasets::SplineTrajectory traj = test::proceduralWithStill("circle", 3.0, 0.0);
  BackendParams p = shortWindow();
  p.keyframe_interval_s = 0.1;  // every 2nd frame at 20 Hz
  datasets::Simulator a = test::makeSimulator(traj, 3.0, 9);
  EXPECT_EQ(test::runSimulation(&a, p).outputs.size(), 30u);
  // More tracks required than the simulator has: every frame becomes a keyframe early.
  p.keyframe_interval_s = 0.2;
  p.min_tracked_features = 1000;
  datasets::Simulator b = test::makeSimulator(traj, 3.0, 9);
  EXPECT_EQ(test::runSimulation(&b, p).outputs.size(), 60u);
}

// The keyframe rules in the back end (KeyframePolicy): each output says which one made it.
TEST(Backend, KeyframeReasonsOfTheTimeAndParallaxRules) {
  const datasets::SplineTrajectory traj = test::proceduralWithStill("circle", 3.0, 0.0);
  BackendParams p = shortWindow();
  datasets::Simulator a = test::makeSimulator(traj, 3.0, 9);
  const test::SimRun fixed = test::runSimulation(&a, p);
  ASSERT_EQ(fixed.outputs.size(), 15u);
  EXPECT_EQ(fixed.outputs[0].keyframe_decision.reason, KeyframeReason::kWindowStart);
  for (std::size_t i = 1; i < fixed.outputs.size(); ++i) {
    EXPECT_EQ(fixed.outputs[i].keyframe_decision.reason, KeyframeReason::kInterval) << i;
  }
  // A parallax threshold every moving frame passes: a keyframe at each min_interval_s (every
  // 2nd frame at 20 Hz), made by the parallax rule, its median above the threshold.
  p.keyframe_interval_s = 0.5;
  p.keyframe_min_interval_s = 0.1;
  p.max_parallax_px = 0.5;
  datasets::Simulator b = test::makeSimulator(traj, 3.0, 9);
  const test::SimRun adaptive = test::runSimulation(&b, p);
  EXPECT_EQ(adaptive.outputs.size(), 30u);
  int parallax = 0;
  for (const KeyframeOutput& o : adaptive.outputs) {
    if (o.keyframe_decision.reason != KeyframeReason::kParallax) continue;
    ++parallax;
    EXPECT_GT(o.keyframe_decision.parallax_px, 0.5);
    EXPECT_GT(o.keyframe_decision.tracked, 0);
  }
  EXPECT_GE(parallax, 28);
}

TEST(Backend, BatchProblemOfTheSameFactors) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("circle", 6.0, 0.0), 6.0, 8);
  BackendParams p = shortWindow();
  p.keep_history = true;
  std::unique_ptr<Backend> b =
      Backend::create(p, test::imuParamsOf(sim), test::cameraOf(sim)).value();
  FactorGraph graph;
  Values values;
  EXPECT_EQ(b->buildBatchProblem(&graph, &values).code(), StatusCode::kFailedPrecondition);
  datasets::SimulationStep step;
  bool started = false;
  std::vector<std::pair<std::uint64_t, Pose3>> truth;
  while (sim.next(&step)) {
    if (!test::feedStep(b.get(), step, &started)) continue;
    KeyframeOutput out;
    while (b->popOutput(&out)) truth.emplace_back(out.index, step.state.T_w_b);
  }
  ASSERT_TRUE(b->buildBatchProblem(&graph, &values).isOk());
  const std::size_t n = truth.size();
  // Three priors, n - 1 IMU factors, smart factors.
  EXPECT_GT(graph.size(), 3 + (n - 1) + 100);
  double before = 0.0, after = 0.0;
  for (const auto& [k, T] : truth) {
    before += (values.at<Pose3>(X(k)).translation() - T.translation()).squaredNorm();
  }
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  ASSERT_TRUE(s.status.isOk()) << s.toString();
  EXPECT_LE(s.final_error, s.initial_error);
  for (const auto& [k, T] : truth) {
    after += (values.at<Pose3>(X(k)).translation() - T.translation()).squaredNorm();
  }
  // The smoothed batch optimum is at least as close to the truth as the filter outputs.
  EXPECT_LT(std::sqrt(after / n), 1.1 * std::sqrt(before / n));
  EXPECT_LT(std::sqrt(after / n), 0.03);
}

}  // namespace
}  // namespace canopy::vio

namespace canopy::vio {
namespace {

// Feeds `sim` to a back end made with `params`; `between(backend, outputs so far)` runs
// after each frame. All outputs, with the true state at each output's frame in *truth.
std::vector<KeyframeOutput> feedAll(
    datasets::Simulator* sim, const BackendParams& params,
    const std::function<void(Backend*, const std::vector<KeyframeOutput>&)>& between,
    std::vector<datasets::GroundTruthState>* truth, std::unique_ptr<Backend>* made = nullptr) {
  std::unique_ptr<Backend> backend =
      Backend::create(params, test::imuParamsOf(*sim), test::cameraOf(*sim)).value();
  std::vector<KeyframeOutput> outputs;
  datasets::SimulationStep step;
  bool started = false;
  while (sim->next(&step)) {
    if (!test::feedStep(backend.get(), step, &started)) continue;
    KeyframeOutput out;
    while (backend->popOutput(&out)) {
      outputs.push_back(out);
      truth->push_back(step.state);
    }
    between(backend.get(), outputs);
  }
  if (made != nullptr) *made = std::move(backend);
  return outputs;
}

TEST(BackendRecovery, ReinitializesAfterConsecutiveFailures) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 8.0, 0.0), 8.0, 11);
  BackendParams p = shortWindow();
  p.max_consecutive_failures = 3;
  std::vector<datasets::GroundTruthState> truth;
  bool injected = false;
  std::unique_ptr<Backend> backend;
  const std::vector<KeyframeOutput> out = feedAll(
      &sim, p,
      [&](Backend* b, const std::vector<KeyframeOutput>& so_far) {
        if (!injected && so_far.size() == 10) {
          b->injectUpdateFailures(3);
          injected = true;
        }
      },
      &truth, &backend);
  ASSERT_GE(out.size(), 30u);
  for (std::size_t i = 10; i < 13; ++i) {
    EXPECT_EQ(out[i].keyframe_status, KeyframeStatus::kFailed) << i;
    EXPECT_NE(out[i].status.message().find("injected"), std::string::npos) << i;
  }
  EXPECT_EQ(out[13].keyframe_status, KeyframeStatus::kReinitialized);
  EXPECT_NE(out[13].reason.find("3 consecutive failed keyframes"), std::string::npos)
      << out[13].reason;
  for (std::size_t i = 14; i < out.size(); ++i) {
    EXPECT_NE(out[i].keyframe_status, KeyframeStatus::kFailed) << i;
    EXPECT_NE(out[i].keyframe_status, KeyframeStatus::kReinitialized) << i;
  }
  EXPECT_EQ(backend->faults().failed_keyframes, 3);
  EXPECT_EQ(backend->faults().reinitializations, 1);
  // The new window starts from the last good state propagated on the IMU: still on track.
  for (std::size_t i = 13; i < out.size(); ++i) {
    EXPECT_LT((out[i].T_w_b.translation() - truth[i].T_w_b.translation()).norm(), 0.3) << i;
  }
}

TEST(BackendRecovery, FewerFailuresThanTheLimitKeepTheWindow) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 6.0, 0.0), 6.0, 12);
  BackendParams p = shortWindow();
  p.max_consecutive_failures = 3;
  std::vector<datasets::GroundTruthState> truth;
  bool injected = false;
  const std::vector<KeyframeOutput> out = feedAll(
      &sim, p,
      [&](Backend* b, const std::vector<KeyframeOutput>& so_far) {
        if (!injected && so_far.size() == 10) {
          b->injectUpdateFailures(2);
          injected = true;
        }
      },
      &truth);
  ASSERT_GE(out.size(), 20u);
  EXPECT_EQ(out[10].keyframe_status, KeyframeStatus::kFailed);
  EXPECT_EQ(out[11].keyframe_status, KeyframeStatus::kFailed);
  for (std::size_t i = 12; i < out.size(); ++i) {
    EXPECT_NE(out[i].keyframe_status, KeyframeStatus::kFailed) << i;
    EXPECT_NE(out[i].keyframe_status, KeyframeStatus::kReinitialized) << i;
    // A failed keyframe changed nothing: the next one continues the window (index 10 again).
    EXPECT_EQ(out[i].index, i - 2) << i;
    EXPECT_LT((out[i].T_w_b.translation() - truth[i].T_w_b.translation()).norm(), 0.1) << i;
  }
}

// Landmarks through failures, a re-initialization and still stretches (landmark_continuity
// with tracks longer than the window): a failed keyframe leaves the landmarks as they were
// (the same keys, timestamps and estimates); the restarted window drops them with the old
// smoother (the tracks start again on smart factors, and make new landmarks at the new
// window's edge); keyframes without motion (the first 5 s are still) make and extend
// landmarks like any other.
TEST(BackendRecovery, LandmarksThroughFailuresRestartsAndStillness) {
  datasets::SimulatorConfig config;
  config.max_track_length_frames = 0;
  datasets::Simulator sim =
      datasets::Simulator::create(test::proceduralWithStill("circle", 14.0, 5.0), config, 23, 14.0)
          .value();
  BackendParams p = shortWindow();
  p.landmark_continuity = true;
  p.max_consecutive_failures = 3;
  std::vector<datasets::GroundTruthState> truth;
  constexpr std::size_t kFailAt = 40;
  std::string before_failures;
  auto landmarkState = [](const Backend& b) {
    std::ostringstream out;
    std::map<Key, std::int64_t> stamps;
    for (const auto& [key, t] : b.smoother().timestamps()) {
      if (key.chr() == L(0).chr()) stamps[key] = t;
    }
    for (const auto& [key, t] : stamps) {
      out << key << " " << t << " " << b.smoother().estimate().at<Eigen::Vector3d>(key).transpose()
          << "\n";
    }
    return out.str();
  };
  const std::vector<KeyframeOutput> out = feedAll(
      &sim, p,
      [&](Backend* b, const std::vector<KeyframeOutput>& so_far) {
        if (so_far.size() == kFailAt && before_failures.empty()) {
          before_failures = landmarkState(*b);
          b->injectUpdateFailures(3);
        } else if (so_far.size() == kFailAt + 2) {
          // Two keyframes failed: nothing changed.
          EXPECT_EQ(landmarkState(*b), before_failures);
        }
      },
      &truth);
  ASSERT_GE(out.size(), 69u);
  EXPECT_FALSE(before_failures.empty());  // there were landmarks to keep
  int still_with_landmarks = 0, made_after_restart = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const KeyframeOutput& o = out[i];
    if (i >= kFailAt && i < kFailAt + 3) {
      EXPECT_EQ(o.keyframe_status, KeyframeStatus::kFailed) << i;
      continue;
    }
    EXPECT_NE(o.keyframe_status, KeyframeStatus::kFailed) << i;
    if (o.keyframe_status == KeyframeStatus::kZeroMotion) {
      still_with_landmarks += o.stats.new_landmarks + o.stats.landmark_observations > 0;
    }
    if (i == kFailAt + 3) {
      EXPECT_EQ(o.keyframe_status, KeyframeStatus::kReinitialized);
      EXPECT_EQ(o.stats.explicit_landmarks, 0);
    }
    if (i > kFailAt + 3) made_after_restart += o.stats.new_landmarks;
    EXPECT_LT((o.T_w_b.translation() - truth[i].T_w_b.translation()).norm(), 0.3) << i;
  }
  EXPECT_GT(still_with_landmarks, 5);
  EXPECT_GT(made_after_restart, 10);
}

TEST(BackendRecovery, ResetReturnsToAFreshBackend) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 3.0, 0.0), 3.0, 13);
  std::vector<datasets::GroundTruthState> truth;
  std::unique_ptr<Backend> backend;
  const std::vector<KeyframeOutput> out =
      feedAll(&sim, shortWindow(), [](Backend*, const std::vector<KeyframeOutput>&) {}, &truth,
              &backend);
  ASSERT_GE(out.size(), 10u);
  backend->reset();
  EXPECT_FALSE(backend->initialized());
  EXPECT_EQ(backend->numKeyframes(), 0u);
  EXPECT_EQ(backend->smoother().factors().size(), 0u);
  StereoFrame f;
  f.t_ns = out.back().t_ns + kNsPerS;
  EXPECT_EQ(backend->addFrame(f).code(), StatusCode::kFailedPrecondition);
  // And it starts again like a new one.
  const datasets::GroundTruthState& g = truth.back();
  ASSERT_TRUE(
      backend->initialize(g.t_ns, NavState(g.T_w_b, g.v_w), ImuBias(g.bias_acc, g.bias_gyro))
          .isOk());
}

TEST(BackendRecovery, OutputQueueIsBounded) {
  datasets::Simulator sim =
      test::makeSimulator(test::proceduralWithStill("lissajous", 3.0, 0.0), 3.0, 14);
  BackendParams p = shortWindow();
  p.max_outputs = 4;
  std::unique_ptr<Backend> backend =
      Backend::create(p, test::imuParamsOf(sim), test::cameraOf(sim)).value();
  datasets::SimulationStep step;
  bool started = false;
  while (sim.next(&step)) test::feedStep(backend.get(), step, &started);  // never popped
  const std::uint64_t keyframes = backend->numKeyframes();
  ASSERT_GE(keyframes, 14u);
  std::vector<KeyframeOutput> out;
  KeyframeOutput o;
  while (backend->popOutput(&o)) out.push_back(o);
  ASSERT_EQ(out.size(), 4u);
  EXPECT_EQ(out.back().index, keyframes - 1);  // the newest are kept
  EXPECT_EQ(backend->faults().outputs_dropped, static_cast<int>(keyframes) - 4);
}

}  // namespace
}  // namespace canopy::vio
