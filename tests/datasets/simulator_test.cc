// Simulator self-consistency on the built-in trajectories: the noise-free IMU integrates back
// to the ground truth, the noise has the configured statistics, the observations reproject
// from the true poses and landmarks, tracks follow the rules, output is deterministic.
#include "datasets/simulator/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <set>

#include "datasets/euroc/euroc_reader.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulation_writer.h"
#include "tests/datasets/sim_test_util.h"

namespace canopy::datasets {
namespace {

using test::integrateAndCompare;
using test::noiseFreeConfig;
using test::runSimulation;
using test::SimulationRun;

constexpr std::int64_t kSpacingNs = 100000000;  // 0.1 s knots

Simulator makeSim(const std::string& name, const SimulatorConfig& config, double duration,
                  std::uint64_t seed = 7) {
  Expected<SplineTrajectory> traj = proceduralTrajectory(name, duration + 1.0, kSpacingNs);
  EXPECT_TRUE(traj.isOk()) << traj.status().toString();
  Expected<Simulator> sim = Simulator::create(std::move(traj).value(), config, seed, duration);
  EXPECT_TRUE(sim.isOk()) << sim.status().toString();
  return std::move(sim).value();
}

double sampleStd(const std::vector<double>& x) {
  double mean = 0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double var = 0;
  for (double v : x) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(x.size() - 1));
}

TEST(Simulator, SampleCountsAndTimestamps) {
  const SimulationRun run = runSimulation(makeSim("lissajous", SimulatorConfig(), 10.0));
  ASSERT_EQ(run.steps.size(), 2000u);  // 10 s at 200 Hz
  int frames = 0;
  for (std::size_t k = 0; k < run.steps.size(); ++k) {
    EXPECT_EQ(run.steps[k].imu.t_ns, kProceduralStartNs + static_cast<std::int64_t>(k) * 5000000);
    EXPECT_EQ(run.steps[k].state.t_ns, run.steps[k].imu.t_ns);
    EXPECT_EQ(run.steps[k].has_frame, k % 10 == 0);
    if (run.steps[k].has_frame) {
      ++frames;
      EXPECT_EQ(run.steps[k].frame.t_ns, run.steps[k].imu.t_ns);
    }
  }
  EXPECT_EQ(frames, 200);
  EXPECT_EQ(run.stats.frames, 200);
}

// Integrating the noise-free IMU (minus the true biases) from the first true state with the
// exact zero-order-hold integrator reproduces the ground truth: < 1 mm after 10 s.
TEST(Simulator, NoiseFreeImuIntegratesToGroundTruth) {
  for (const std::string& name : proceduralTrajectoryNames()) {
    SCOPED_TRACE(name);
    const SimulatorConfig config = noiseFreeConfig();
    const SimulationRun run = runSimulation(makeSim(name, config, 10.0));
    const test::DriftResult zoh =
        integrateAndCompare(run.steps, 0.005, config.gravity, test::integrateZeroOrderHold);
    EXPECT_LT(zoh.max_position_error, 1e-3);
    EXPECT_LT(zoh.max_velocity_error, 2e-4);
    EXPECT_LT(zoh.max_rotation_error, 1e-5);
    // For the record: the first-order (start-attitude) update of typical preintegration code.
    const test::DriftResult euler =
        integrateAndCompare(run.steps, 0.005, config.gravity, test::integrateEuler);
    std::printf("[ %s ] 10 s drift: zero-order-hold exact %.3g m, %.3g rad; first-order %.3g m\n",
                name.c_str(), zoh.max_position_error, zoh.max_rotation_error,
                euler.max_position_error);
  }
}

// The biases are constant when the random walks are zero, and equal the configured values.
TEST(Simulator, BiasesStartFromTheConfiguredValues) {
  SimulatorConfig config;
  config.initial_gyro_bias = Eigen::Vector3d(0.01, -0.02, 0.03);
  config.initial_acc_bias = Eigen::Vector3d(-0.1, 0.2, -0.3);
  const SimulationRun run = runSimulation(makeSim("circle", config, 1.0));
  EXPECT_TRUE(run.steps.front().state.bias_gyro.isApprox(config.initial_gyro_bias, 1e-15));
  EXPECT_TRUE(run.steps.front().state.bias_acc.isApprox(config.initial_acc_bias, 1e-15));
  // They evolve: after 1 s of acc random walk 3e-3 m/s³/√Hz they moved (but only by ~mm/s²).
  const Eigen::Vector3d drift = run.steps.back().state.bias_acc - config.initial_acc_bias;
  EXPECT_GT(drift.norm(), 0.0);
  EXPECT_LT(drift.norm(), 0.05);
}

// White noise std = density/√Δt and bias increment std = random walk·√Δt, each axis within 5%
// (10000 samples: the std estimate has a relative standard error of 0.7%).
TEST(Simulator, NoiseStatisticsMatchTheDensities) {
  const SimulatorConfig config;  // EuRoC values
  const SimulationRun run = runSimulation(makeSim("lissajous", config, 50.0, 11));
  ASSERT_EQ(run.steps.size(), 10000u);
  const double dt = 0.005;
  for (int axis = 0; axis < 3; ++axis) {
    std::vector<double> ng, na, wg, wa;
    for (std::size_t k = 0; k < run.steps.size(); ++k) {
      const SimulationStep& s = run.steps[k];
      ng.push_back(s.imu.gyro[axis] - s.imu_true.gyro[axis] - s.state.bias_gyro[axis]);
      na.push_back(s.imu.acc[axis] - s.imu_true.acc[axis] - s.state.bias_acc[axis]);
      if (k + 1 < run.steps.size()) {
        wg.push_back(run.steps[k + 1].state.bias_gyro[axis] - s.state.bias_gyro[axis]);
        wa.push_back(run.steps[k + 1].state.bias_acc[axis] - s.state.bias_acc[axis]);
      }
    }
    const auto within5 = [](double measured, double expected) {
      return std::abs(measured / expected - 1.0) < 0.05;
    };
    EXPECT_PRED2(within5, sampleStd(ng), config.gyro_noise_density / std::sqrt(dt)) << axis;
    EXPECT_PRED2(within5, sampleStd(na), config.acc_noise_density / std::sqrt(dt)) << axis;
    EXPECT_PRED2(within5, sampleStd(wg), config.gyro_random_walk * std::sqrt(dt)) << axis;
    EXPECT_PRED2(within5, sampleStd(wa), config.acc_random_walk * std::sqrt(dt)) << axis;
  }
}

struct Reprojection {
  double u_left, v, u_right;
  double depth;
};

Reprojection reproject(const SimulatorConfig& c, const Pose3& T_w_b, const Eigen::Vector3d& p_w) {
  const Eigen::Vector3d p = (T_w_b * c.T_b_c).inverse() * p_w;
  return {c.fx * p.x() / p.z() + c.cx, c.fy * p.y() / p.z() + c.cy,
          c.fx * (p.x() - c.baseline) / p.z() + c.cx, p.z()};
}

// Without noise the observations are the exact projections of the landmarks from the true
// camera poses, inside the image and the depth limits.
TEST(Simulator, NoiseFreeObservationsAreExactProjections) {
  const SimulatorConfig config = noiseFreeConfig();
  const SimulationRun run = runSimulation(makeSim("lissajous", config, 10.0));
  int checked = 0;
  for (const SimulationStep& s : run.steps) {
    if (!s.has_frame) continue;
    ASSERT_EQ(s.truth.size(), s.frame.observations.size());
    for (std::size_t i = 0; i < s.truth.size(); ++i) {
      const StereoObservation& o = s.frame.observations[i];
      const Reprojection r = reproject(config, s.state.T_w_b, run.landmarks[s.truth[i].landmark]);
      EXPECT_NEAR(o.u_left, r.u_left, 1e-9);
      EXPECT_NEAR(o.v_left, r.v, 1e-9);
      EXPECT_GE(r.depth, config.min_depth_m);
      EXPECT_LE(r.depth, config.max_depth_m);
      EXPECT_GE(o.u_left, 0);
      EXPECT_LT(o.u_left, config.width);
      EXPECT_GE(o.v_left, 0);
      EXPECT_LT(o.v_left, config.height);
      if (o.hasRight()) {
        EXPECT_NEAR(o.u_right, r.u_right, 1e-9);
        EXPECT_EQ(o.v_right, o.v_left);
      } else {
        EXPECT_TRUE(r.u_right < 0 || r.u_right >= config.width);
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 5000);
}

// With noise, the inlier residuals have the configured std (within 5%) and stay within 6σ;
// the outliers are the configured fraction and are displaced by at least outlier_min_px.
TEST(Simulator, ObservationsReprojectWithinTheConfiguredNoise) {
  SimulatorConfig config;
  config.pixel_noise_sigma = 0.8;
  config.outlier_fraction = 0.05;
  const SimulationRun run = runSimulation(makeSim("circle", config, 30.0, 3));
  std::vector<double> residuals;
  double max_abs = 0;
  std::int64_t outliers = 0, total = 0;
  for (const SimulationStep& s : run.steps) {
    if (!s.has_frame) continue;
    for (std::size_t i = 0; i < s.truth.size(); ++i) {
      const StereoObservation& o = s.frame.observations[i];
      const Reprojection r = reproject(config, s.state.T_w_b, run.landmarks[s.truth[i].landmark]);
      ++total;
      const double du = o.u_left - r.u_left, dv = o.v_left - r.v;
      if (s.truth[i].outlier) {
        ++outliers;
        // Displaced by ≥ outlier_min_px minus a few σ of noise.
        EXPECT_GT(std::hypot(du, dv), config.outlier_min_px - 6 * config.pixel_noise_sigma);
        continue;
      }
      residuals.push_back(du);
      residuals.push_back(dv);
      max_abs = std::max({max_abs, std::abs(du), std::abs(dv)});
      if (o.hasRight()) {
        residuals.push_back(o.u_right - r.u_right);
        max_abs = std::max(max_abs, std::abs(o.u_right - r.u_right));
      }
    }
  }
  ASSERT_GT(residuals.size(), 10000u);
  EXPECT_NEAR(sampleStd(residuals) / config.pixel_noise_sigma, 1.0, 0.05);
  EXPECT_LT(max_abs, 6.0 * config.pixel_noise_sigma);
  const double fraction = static_cast<double>(outliers) / static_cast<double>(total);
  EXPECT_NEAR(fraction, config.outlier_fraction, 0.01);
}

// Track ids are handed out in increasing order, never reused; a track's observations are in
// consecutive frames of one landmark; the per-frame cap and the length cap hold.
TEST(Simulator, TracksArePersistentAndNeverReused) {
  SimulatorConfig config;
  config.max_features_per_frame = 60;
  config.max_track_length_frames = 25;
  const SimulationRun run = runSimulation(makeSim("lissajous", config, 30.0));
  std::map<std::int64_t, int> landmark_of;
  std::map<std::int64_t, std::int64_t> last_frame, length;
  std::set<std::int64_t> ended;
  std::int64_t frame = 0;
  std::int64_t next_new_id = 0;
  for (const SimulationStep& s : run.steps) {
    if (!s.has_frame) continue;
    EXPECT_LE(s.frame.observations.size(), 60u);
    for (const auto& [id, lm] : s.new_tracks) {
      EXPECT_EQ(id, next_new_id++);
      EXPECT_TRUE(landmark_of.emplace(id, lm).second) << "track id " << id << " reused";
    }
    std::set<std::int64_t> here;
    for (std::size_t i = 0; i < s.frame.observations.size(); ++i) {
      const std::int64_t id = s.frame.observations[i].track_id;
      EXPECT_TRUE(here.insert(id).second);
      ASSERT_TRUE(landmark_of.count(id));
      EXPECT_EQ(landmark_of[id], s.truth[i].landmark);
      EXPECT_FALSE(ended.count(id)) << "track " << id << " observed after it ended";
      if (last_frame.count(id)) {
        EXPECT_EQ(last_frame[id], frame - 1) << "gap in track " << id;
      }
      last_frame[id] = frame;
      EXPECT_LE(++length[id], 25);
    }
    for (const auto& [id, f] : last_frame) {
      if (f == frame - 1 && !here.count(id)) ended.insert(id);
    }
    ++frame;
  }
  EXPECT_GT(landmark_of.size(), 100u);
  EXPECT_EQ(static_cast<std::int64_t>(landmark_of.size()), run.stats.tracks);
}

TEST(Simulator, DeterministicForASeed) {
  const SimulationRun a = runSimulation(makeSim("lissajous", SimulatorConfig(), 5.0, 42));
  const SimulationRun b = runSimulation(makeSim("lissajous", SimulatorConfig(), 5.0, 42));
  const SimulationRun c = runSimulation(makeSim("lissajous", SimulatorConfig(), 5.0, 43));
  ASSERT_EQ(a.steps.size(), b.steps.size());
  bool c_differs = false;
  for (std::size_t k = 0; k < a.steps.size(); ++k) {
    EXPECT_EQ(a.steps[k].imu.gyro, b.steps[k].imu.gyro);
    EXPECT_EQ(a.steps[k].imu.acc, b.steps[k].imu.acc);
    ASSERT_EQ(a.steps[k].frame.observations.size(), b.steps[k].frame.observations.size());
    for (std::size_t i = 0; i < a.steps[k].frame.observations.size(); ++i) {
      EXPECT_EQ(a.steps[k].frame.observations[i].track_id,
                b.steps[k].frame.observations[i].track_id);
      EXPECT_EQ(a.steps[k].frame.observations[i].u_left, b.steps[k].frame.observations[i].u_left);
    }
    c_differs = c_differs || a.steps[k].imu.acc != c.steps[k].imu.acc;
  }
  EXPECT_EQ(a.landmarks, b.landmarks);
  EXPECT_TRUE(c_differs);
}

// Landmarks lie on the faces of the room, which contains the trajectory with the margin.
TEST(Simulator, LandmarksOnTheRoomFaces) {
  SimulatorConfig config;
  config.landmark_density_per_m2 = 2.0;
  Simulator sim = makeSim("circle", config, 20.0);
  const Eigen::Vector3d lo = sim.roomMin(), hi = sim.roomMax();
  double area = 0;
  for (int a = 0; a < 3; ++a) area += 2 * (hi - lo)[(a + 1) % 3] * (hi - lo)[(a + 2) % 3];
  EXPECT_NEAR(static_cast<double>(sim.landmarks().size()), 2.0 * area, 6.0);
  for (const Eigen::Vector3d& p : sim.landmarks()) {
    int on_face = 0;
    for (int a = 0; a < 3; ++a) {
      EXPECT_GE(p[a], lo[a] - 1e-12);
      EXPECT_LE(p[a], hi[a] + 1e-12);
      on_face += (p[a] == lo[a] || p[a] == hi[a]) ? 1 : 0;
    }
    EXPECT_GE(on_face, 1);
  }
  // The circle has radius 2 m: the room spans at least 2·(2 + margin) horizontally.
  EXPECT_GE(hi.x() - lo.x(), 2 * (2.0 + config.room_margin_m) - 0.05);
}

// The files written are the in-memory simulation, read back exactly through the readers.
TEST(Simulator, WritesTheEurocLayout) {
  const std::string dir = ::testing::TempDir() + "/canopy_sim_layout";
  std::filesystem::remove_all(dir);
  Simulator sim = makeSim("circle", SimulatorConfig(), 3.0, 5);
  const SimulationRun run = runSimulation(makeSim("circle", SimulatorConfig(), 3.0, 5));
  Expected<SimulationStats> stats = writeSimulationEuroc(&sim, dir);
  ASSERT_TRUE(stats.isOk()) << stats.status().toString();
  EXPECT_EQ(stats->observations, run.stats.observations);

  Expected<EurocSequence> seq = EurocSequence::open(dir);
  ASSERT_TRUE(seq.isOk()) << seq.status().toString();
  Expected<ImuCsvReader> imu = seq->openImu();
  Expected<GroundTruthCsvReader> gt = seq->openGroundTruth();
  Expected<TracksCsvReader> tracks = seq->openTracks();
  ASSERT_TRUE(imu.isOk() && gt.isOk() && tracks.isOk());
  std::size_t frame_count = 0;
  for (const SimulationStep& s : run.steps) {
    ImuSample sample;
    GroundTruthState state;
    ASSERT_TRUE(*imu.value().next(&sample));
    ASSERT_TRUE(*gt.value().next(&state));
    EXPECT_EQ(sample.t_ns, s.imu.t_ns);
    EXPECT_EQ(sample.gyro, s.imu.gyro);
    EXPECT_EQ(sample.acc, s.imu.acc);
    EXPECT_EQ(state.t_ns, s.state.t_ns);
    EXPECT_TRUE(state.T_w_b.isApprox(s.state.T_w_b, 1e-15));
    EXPECT_EQ(state.v_w, s.state.v_w);
    EXPECT_EQ(state.bias_gyro, s.state.bias_gyro);
    EXPECT_EQ(state.bias_acc, s.state.bias_acc);
    if (!s.has_frame) continue;
    StereoFrame frame;
    ASSERT_TRUE(*tracks.value().next(&frame));
    ++frame_count;
    EXPECT_EQ(frame.t_ns, s.frame.t_ns);
    ASSERT_EQ(frame.observations.size(), s.frame.observations.size());
    for (std::size_t i = 0; i < frame.observations.size(); ++i) {
      const StereoObservation& a = frame.observations[i];
      const StereoObservation& b = s.frame.observations[i];
      EXPECT_EQ(a.track_id, b.track_id);
      EXPECT_EQ(a.u_left, b.u_left);
      EXPECT_EQ(a.v_left, b.v_left);
      EXPECT_EQ(a.hasRight(), b.hasRight());
      if (b.hasRight()) {
        EXPECT_EQ(a.u_right, b.u_right);
      }
    }
  }
  ImuSample extra;
  EXPECT_FALSE(*imu.value().next(&extra));
  EXPECT_EQ(frame_count, 60u);

  Expected<StereoTracksCalibration> calib = seq->tracksCalibration();
  ASSERT_TRUE(calib.isOk()) << calib.status().toString();
  EXPECT_EQ(calib->width, 752);
  EXPECT_EQ(calib->height, 480);
  EXPECT_EQ(calib->baseline, 0.11);
  EXPECT_EQ(calib->fx, 458.654);
  EXPECT_EQ(calib->rate_hz, 20.0);
  EXPECT_TRUE(calib->T_b_c.isApprox(eurocCam0TBs(), 1e-15));
  Expected<ImuSensorInfo> imu_info = seq->imuInfo();
  ASSERT_TRUE(imu_info.isOk()) << imu_info.status().toString();
  EXPECT_EQ(imu_info->gyro_noise_density, 1.6968e-4);
  EXPECT_EQ(imu_info->acc_random_walk, 3.0e-3);
  EXPECT_EQ(imu_info->rate_hz, 200.0);
  EXPECT_TRUE(std::filesystem::exists(dir + "/mav0/simulation0/landmarks.csv"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/mav0/state_groundtruth_estimate0/sensor.yaml"));
  std::filesystem::remove_all(dir);
}

TEST(Simulator, RejectsAnInvalidConfig) {
  Expected<SplineTrajectory> traj = proceduralTrajectory("circle", 5.0, kSpacingNs);
  ASSERT_TRUE(traj.isOk());
  SimulatorConfig config;
  config.camera_rate_hz = 30;  // does not divide 200 Hz
  Expected<Simulator> sim = Simulator::create(*traj, config, 1, 1.0);
  ASSERT_FALSE(sim.isOk());
  EXPECT_NE(sim.status().message().find("camera/rate_hz"), std::string::npos);
  config = SimulatorConfig();
  config.max_depth_m = 0.1;
  EXPECT_FALSE(Simulator::create(*traj, config, 1, 1.0).isOk());
  EXPECT_EQ(proceduralTrajectory("zigzag", 5.0, kSpacingNs).status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace canopy::datasets
