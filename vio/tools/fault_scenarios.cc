#include "vio/tools/fault_scenarios.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <random>
#include <utility>

#include "datasets/evaluation/trajectory_metrics.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulator.h"

namespace canopy::vio {
namespace {

constexpr std::int64_t kNsPerS = 1000000000;

std::int64_t toNs(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

// How long each fault lasts [s].
double faultDuration(FaultScenario s) {
  switch (s) {
    case FaultScenario::kClean:
      return 0.0;
    case FaultScenario::kImuGapShort:
      return 0.5;
    case FaultScenario::kImuGapLong:
      return 3.0;
    case FaultScenario::kImuHalfRate:
      return 10.0;
    case FaultScenario::kFramesDropped:
      return 1.0;
    case FaultScenario::kCameraBlackout:
      return 3.0;
    case FaultScenario::kWrongAssociations:
      return 2.0;
    case FaultScenario::kImuTimeJump:
      return 0.2;
    case FaultScenario::kImuEndsEarly:
      return 1.0;
  }
  return 0.0;
}

struct Streams {
  std::vector<ImuSample> imu;
  std::vector<StereoFrame> frames;
  eval::Trajectory truth;
  NavState first_state;
  ImuBias first_bias;
  std::int64_t first_frame_ns = 0;
  std::optional<StereoCamera> camera;
};

// Applies `s` over [t0, t1) to the streams.
void inject(FaultScenario s, std::int64_t t0, std::int64_t t1, std::uint64_t seed, Streams* st) {
  auto inside = [&](std::int64_t t) { return t >= t0 && t < t1; };
  std::vector<ImuSample>& imu = st->imu;
  switch (s) {
    case FaultScenario::kClean:
      return;
    case FaultScenario::kImuGapShort:
    case FaultScenario::kImuGapLong:
    case FaultScenario::kImuTimeJump:
      imu.erase(std::remove_if(imu.begin(), imu.end(),
                               [&](const ImuSample& x) { return inside(x.t_ns); }),
                imu.end());
      return;
    case FaultScenario::kImuEndsEarly:
      imu.erase(std::remove_if(imu.begin(), imu.end(),
                               [&](const ImuSample& x) { return x.t_ns >= t0; }),
                imu.end());
      return;
    case FaultScenario::kImuHalfRate: {
      std::vector<ImuSample> kept;
      kept.reserve(imu.size());
      int n = 0;
      for (const ImuSample& x : imu) {
        if (!inside(x.t_ns) || (n++ % 2) == 0) kept.push_back(x);
      }
      imu = std::move(kept);
      return;
    }
    case FaultScenario::kFramesDropped:
      st->frames.erase(std::remove_if(st->frames.begin(), st->frames.end(),
                                      [&](const StereoFrame& f) { return inside(f.t_ns); }),
                       st->frames.end());
      return;
    case FaultScenario::kCameraBlackout:
      for (StereoFrame& f : st->frames) {
        if (inside(f.t_ns)) f.observations.clear();
      }
      return;
    case FaultScenario::kWrongAssociations: {
      // A wrong association: the track gets the pixels of another feature of the frame.
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      for (StereoFrame& f : st->frames) {
        if (!inside(f.t_ns) || f.observations.size() < 2) continue;
        const std::vector<TrackObservation> original = f.observations;
        std::uniform_int_distribution<std::size_t> pick(0, original.size() - 1);
        for (TrackObservation& o : f.observations) {
          if (u(rng) >= 0.3) continue;
          const TrackObservation& other = original[pick(rng)];
          o.u_left = other.u_left;
          o.v_left = other.v_left;
          o.u_right = other.u_right;
        }
      }
      return;
    }
  }
}

Expected<Streams> simulate(const FaultRunOptions& options, ImuParams* imu_params) {
  Expected<datasets::SplineTrajectory> traj = datasets::proceduralTrajectory(
      options.trajectory, options.duration_s + 1.0, kNsPerS / 10);
  if (!traj.isOk()) return traj.status();
  Expected<datasets::Simulator> created = datasets::Simulator::create(
      std::move(traj).value(), datasets::SimulatorConfig(), options.seed, options.duration_s);
  if (!created.isOk()) return created.status();
  datasets::Simulator sim = std::move(created).value();
  const datasets::ImuSensorInfo info = sim.imuSensorInfo();
  imu_params->gyro_noise_density = info.gyro_noise_density;
  imu_params->accel_noise_density = info.acc_noise_density;
  imu_params->gyro_random_walk = info.gyro_random_walk;
  imu_params->accel_random_walk = info.acc_random_walk;
  imu_params->gravity_w = Eigen::Vector3d(0.0, 0.0, -sim.config().gravity);
  const datasets::StereoTracksCalibration c = sim.tracksCalibration();
  Expected<StereoCalibration> calib =
      StereoCalibration::create(c.fx, c.fy, 0.0, c.cx, c.cy, c.baseline);
  if (!calib.isOk()) return calib.status();
  Streams st;
  st.camera.emplace(calib.value(), c.T_b_c);
  datasets::SimulationStep step;
  bool first = true;
  while (sim.next(&step)) {
    st.imu.push_back({step.imu.t_ns, step.imu.acc, step.imu.gyro});
    st.truth.add(step.state.t_ns, step.state.T_w_b);
    if (!step.has_frame) continue;
    if (first) {
      st.first_state = NavState(step.state.T_w_b, step.state.v_w);
      st.first_bias = ImuBias(step.state.bias_acc, step.state.bias_gyro);
      st.first_frame_ns = step.frame.t_ns;
      first = false;
    }
    StereoFrame f;
    f.t_ns = step.frame.t_ns;
    for (const datasets::StereoObservation& o : step.frame.observations) {
      f.observations.push_back(
          {o.track_id, o.u_left, o.v_left, o.hasRight() ? o.u_right : std::nan("")});
    }
    st.frames.push_back(std::move(f));
  }
  if (first) return Status(StatusCode::kFailedPrecondition, "the simulation has no frame");
  return st;
}

bool normal(KeyframeStatus s) {
  return s == KeyframeStatus::kTracking || s == KeyframeStatus::kZeroMotion;
}

}  // namespace

const char* toString(FaultScenario scenario) {
  switch (scenario) {
    case FaultScenario::kClean:
      return "clean";
    case FaultScenario::kImuGapShort:
      return "imu_gap_0.5s";
    case FaultScenario::kImuGapLong:
      return "imu_gap_3s";
    case FaultScenario::kImuHalfRate:
      return "imu_half_rate_10s";
    case FaultScenario::kFramesDropped:
      return "frames_dropped_1s";
    case FaultScenario::kCameraBlackout:
      return "camera_blackout_3s";
    case FaultScenario::kWrongAssociations:
      return "wrong_associations_30pct_2s";
    case FaultScenario::kImuTimeJump:
      return "imu_time_jump_200ms";
    case FaultScenario::kImuEndsEarly:
      return "imu_ends_1s_early";
  }
  return "unknown";
}

std::vector<FaultScenario> allFaultScenarios() {
  return {FaultScenario::kClean,          FaultScenario::kImuGapShort,
          FaultScenario::kImuGapLong,     FaultScenario::kImuHalfRate,
          FaultScenario::kFramesDropped,  FaultScenario::kCameraBlackout,
          FaultScenario::kWrongAssociations, FaultScenario::kImuTimeJump,
          FaultScenario::kImuEndsEarly};
}

Expected<FaultRunResult> runFaultScenario(FaultScenario scenario, const FaultRunOptions& options) {
  ImuParams imu;
  Expected<Streams> simulated = simulate(options, &imu);
  if (!simulated.isOk()) return simulated.status();
  Streams st = std::move(simulated).value();

  FaultRunResult r;
  r.scenario = scenario;
  const std::int64_t start = st.first_frame_ns;
  const bool at_end = scenario == FaultScenario::kImuEndsEarly;
  r.fault_start_s = at_end ? options.duration_s - faultDuration(scenario) : options.fault_start_s;
  r.fault_end_s = r.fault_start_s + faultDuration(scenario);
  inject(scenario, start + toNs(r.fault_start_s), start + toNs(r.fault_end_s), options.seed, &st);

  Expected<std::unique_ptr<Backend>> created = Backend::create(options.params, imu, *st.camera);
  if (!created.isOk()) return created.status();
  Backend& backend = **created;
  CANOPY_RETURN_IF_ERROR(backend.initialize(start, st.first_state, st.first_bias));

  // Both streams in time order, an IMU sample before a frame of the same time.
  std::vector<KeyframeOutput> outputs;
  auto drain = [&] {
    KeyframeOutput out;
    while (backend.popOutput(&out)) outputs.push_back(std::move(out));
  };
  std::size_t i = 0;
  for (const StereoFrame& f : st.frames) {
    for (; i < st.imu.size() && st.imu[i].t_ns <= f.t_ns; ++i) {
      r.imu_refused += backend.addImu(st.imu[i]).isOk() ? 0 : 1;
    }
    r.frames_refused += backend.addFrame(f).isOk() ? 0 : 1;
    drain();
  }
  for (; i < st.imu.size(); ++i) r.imu_refused += backend.addImu(st.imu[i]).isOk() ? 0 : 1;
  backend.finish();
  drain();
  if (outputs.empty()) return Status(StatusCode::kFailedPrecondition, "the back end output no keyframe");

  eval::Trajectory est;
  const std::int64_t fault_end_ns = start + toNs(r.fault_end_s);
  std::int64_t last_abnormal = -1;
  for (const KeyframeOutput& o : outputs) {
    ++r.keyframes;
    const bool failed = o.keyframe_status == KeyframeStatus::kFailed;
    r.failed += failed ? 1 : 0;
    r.failed_after_fault += failed && o.t_ns >= fault_end_ns ? 1 : 0;
    r.reinitialized += o.keyframe_status == KeyframeStatus::kReinitialized ? 1 : 0;
    r.imu_gap_keyframes += o.keyframe_status == KeyframeStatus::kImuGap ? 1 : 0;
    if (!normal(o.keyframe_status)) last_abnormal = o.t_ns;
    if (!failed) est.add(o.t_ns, o.T_w_b);
  }
  if (last_abnormal < fault_end_ns) {
    r.seconds_to_recover = 0.0;
  } else if (last_abnormal == outputs.back().t_ns) {
    r.seconds_to_recover = std::nan("");
  } else {
    r.seconds_to_recover = static_cast<double>(last_abnormal - fault_end_ns) * 1e-9;
  }
  r.faults = backend.faults();
  Expected<eval::EvaluationResult> e = eval::evaluateTrajectory(st.truth, est);
  if (!e.isOk()) return e.status();
  r.ate_rmse_m = e->ate.translation.rmse;
  return r;
}

}  // namespace canopy::vio
