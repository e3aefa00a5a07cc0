// canopy_bench_pipeline: the call time of vio::Pipeline::addImu / addFrame (the caller's side
// of the threaded back end, issue 17) while the worker runs the keyframe updates, on a
// simulated sequence (the built-in "lissajous" trajectory, EuRoC-like sensors) held in memory.
// One JSON object per line, per mode:
//   paced:     the streams paced by their timestamps at --speed (default 2x real time): the
//              worker is busy for the keyframe updates and idle in between;
//   saturated: no pacing (every input as fast as the caller can give it): the worker is busy
//              all the time and falls behind (frames dropped by the overload policy, counted).
// Figures: p50, p99, max call time [µs] of each call, the frames dropped, the IMU samples
// refused (queue full) and the high-water marks of the queues.
//
//   canopy_bench_pipeline [--duration S] [--speed X]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "core/common/parse_number.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulator.h"
#include "vio/backend/pipeline.h"

namespace {

using namespace canopy;
using namespace canopy::vio;
using Clock = std::chrono::steady_clock;

struct Input {
  std::vector<ImuSample> imu;
  std::vector<StereoFrame> frames;
  std::vector<std::size_t> frame_after_imu;  // frames[i] comes after imu[frame_after_imu[i]]
  std::int64_t init_t_ns = 0;
  NavState init_state;
  ImuBias init_bias;
  ImuParams imu_params;
  std::optional<StereoCamera> camera;
};

Expected<Input> simulate(double duration_s) {
  Expected<datasets::SplineTrajectory> traj = datasets::proceduralTrajectory(
      "lissajous", duration_s + 1.0, 100'000'000);
  if (!traj.isOk()) return traj.status();
  Expected<datasets::Simulator> created =
      datasets::Simulator::create(std::move(traj).value(), datasets::SimulatorConfig(), 1,
                                  duration_s);
  if (!created.isOk()) return created.status();
  datasets::Simulator sim = std::move(created).value();
  Input in;
  const datasets::ImuSensorInfo info = sim.imuSensorInfo();
  in.imu_params.gyro_noise_density = info.gyro_noise_density;
  in.imu_params.accel_noise_density = info.acc_noise_density;
  in.imu_params.gyro_random_walk = info.gyro_random_walk;
  in.imu_params.accel_random_walk = info.acc_random_walk;
  in.imu_params.gravity_w = Eigen::Vector3d(0.0, 0.0, -sim.config().gravity);
  const datasets::StereoTracksCalibration c = sim.tracksCalibration();
  Expected<StereoCalibration> calib =
      StereoCalibration::create(c.fx, c.fy, 0.0, c.cx, c.cy, c.baseline);
  if (!calib.isOk()) return calib.status();
  in.camera.emplace(calib.value(), c.T_b_c);
  datasets::SimulationStep step;
  while (sim.next(&step)) {
    in.imu.push_back({step.imu.t_ns, step.imu.acc, step.imu.gyro});
    if (!step.has_frame) continue;
    if (in.frames.empty()) {
      in.init_t_ns = step.state.t_ns;
      in.init_state = NavState(step.state.T_w_b, step.state.v_w);
      in.init_bias = ImuBias(step.state.bias_acc, step.state.bias_gyro);
    }
    StereoFrame f;
    f.t_ns = step.frame.t_ns;
    for (const datasets::StereoObservation& o : step.frame.observations) {
      f.observations.push_back(
          {o.track_id, o.u_left, o.v_left, o.hasRight() ? o.u_right : std::nan("")});
    }
    in.frames.push_back(std::move(f));
    in.frame_after_imu.push_back(in.imu.size() - 1);
  }
  return in;
}

struct Percentiles {
  double p50 = 0.0, p99 = 0.0, max = 0.0;
};

Percentiles percentiles(std::vector<double> us) {
  Percentiles p;
  if (us.empty()) return p;
  std::sort(us.begin(), us.end());
  p.p50 = us[us.size() / 2];
  p.p99 = us[std::min(us.size() - 1, static_cast<std::size_t>(0.99 * us.size()))];
  p.max = us.back();
  return p;
}

// Feeds `in` through a Pipeline, paced at `speed` (0: not paced); prints one line.
int run(const Input& in, double speed, const char* mode) {
  Expected<std::unique_ptr<Backend>> backend =
      Backend::create(BackendParams(), in.imu_params, *in.camera);
  if (!backend.isOk()) return 1;
  if (!(*backend)->initialize(in.init_t_ns, in.init_state, in.init_bias).isOk()) return 1;
  Expected<std::unique_ptr<Pipeline>> created =
      Pipeline::create(std::move(backend).value(), PipelineParams());
  if (!created.isOk()) return 1;
  Pipeline& p = **created;
  std::vector<double> imu_us, frame_us;
  imu_us.reserve(in.imu.size());
  frame_us.reserve(in.frames.size());
  const auto start = Clock::now();
  auto due = [&](std::int64_t t_ns) {
    return start + std::chrono::nanoseconds(
                       static_cast<std::int64_t>((t_ns - in.imu.front().t_ns) / speed));
  };
  std::size_t f = 0;
  for (std::size_t i = 0; i < in.imu.size(); ++i) {
    if (speed > 0.0) std::this_thread::sleep_until(due(in.imu[i].t_ns));
    auto t0 = Clock::now();
    const Status st = p.addImu(in.imu[i]);  // a refusal (queue full) is counted in stats
    imu_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    (void)st;
    for (; f < in.frames.size() && in.frame_after_imu[f] == i; ++f) {
      t0 = Clock::now();
      if (!p.addFrame(in.frames[f]).isOk()) return 1;
      frame_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
  }
  if (!p.flush().isOk()) return 1;
  const PipelineStats s = p.stats();
  const Percentiles pi = percentiles(imu_us), pf = percentiles(frame_us);
  std::printf(
      "{\"bench\": \"pipeline_call_latency\", \"mode\": \"%s\", \"speed\": %.3g, "
      "\"imu_calls\": %zu, \"add_imu_us_p50\": %.2f, \"add_imu_us_p99\": %.2f, "
      "\"add_imu_us_max\": %.1f, \"frame_calls\": %zu, \"add_frame_us_p50\": %.2f, "
      "\"add_frame_us_p99\": %.2f, \"add_frame_us_max\": %.1f, \"keyframes\": %llu, "
      "\"dropped_frames\": %llu, \"imu_refused\": %llu, \"max_imu_queued\": %zu, "
      "\"max_frames_queued\": %zu}\n",
      mode, speed, imu_us.size(), pi.p50, pi.p99, pi.max, frame_us.size(), pf.p50, pf.p99,
      pf.max, static_cast<unsigned long long>(s.outputs),
      static_cast<unsigned long long>(s.frames_dropped_non_keyframe + s.frames_dropped_oldest),
      static_cast<unsigned long long>(s.imu_refused_full), s.max_imu_queued,
      s.max_frames_queued);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 10.0, speed = 2.0;
  for (int i = 1; i < argc; ++i) {
    const bool known = std::strcmp(argv[i], "--duration") == 0 ||
                       std::strcmp(argv[i], "--speed") == 0;
    if (!known || i + 1 >= argc) {
      std::fprintf(stderr, "usage: canopy_bench_pipeline [--duration S] [--speed X]\n");
      return 2;
    }
    const bool is_duration = std::strcmp(argv[i], "--duration") == 0;
    const Expected<double> v =
        is_duration ? parseDouble(argv[i + 1], argv[i], 2.0, datasets::Simulator::kMaxDurationS)
                    : parseDouble(argv[i + 1], argv[i], 0.01, 1000.0);
    if (!v.isOk()) {
      std::fprintf(stderr, "canopy_bench_pipeline: %s\n", v.status().toString().c_str());
      return 2;
    }
    (is_duration ? duration : speed) = *v;
    ++i;
  }
  Expected<Input> in = simulate(duration);
  if (!in.isOk()) {
    std::fprintf(stderr, "canopy_bench_pipeline: %s\n", in.status().toString().c_str());
    return 1;
  }
  if (run(*in, speed, "paced") != 0) return 1;
  return run(*in, 0.0, "saturated");
}
