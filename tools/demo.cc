// canopy_demo: the main job of `./toolchains/canopy demo`. Simulates a stereo-inertial
// sequence from the built-in "lissajous" trajectory (EuRoC-like IMU and camera; nothing to
// download), replays it through the fixed-lag VIO back end, refines the same factors with the
// batch solver, and prints the accuracy and the per-keyframe latency.
//
//   canopy_demo [--out DIR] [--duration SECONDS] [--seed N] [--trajectory lissajous|circle]
//
// Default output folder: <build dir>/demo (next to bin/), holding sequence/ (the simulated
// EuRoC-layout data) and replay/ (trajectory, keyframes.csv, summary.json, eval/ plots).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/common/parse_number.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"
#include "vio/tools/replay.h"

namespace {

using namespace canopy;  // NOLINT: a tool's main

std::string defaultOut() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::canonical("/proc/self/exe", ec);
  if (ec) return (std::filesystem::temp_directory_path() / "canopy_demo").string();
  return (exe.parent_path().parent_path() / "demo").string();
}

int usage(const char* argv0) {
  std::fprintf(
      stderr, "usage: %s [--out DIR] [--duration SECONDS] [--seed N] [--trajectory NAME]\n", argv0);
  return 2;
}

constexpr double kMinDurationS = 5.0;

int badValue(const Status& st) {
  std::fprintf(stderr, "canopy_demo: %s\n", st.message().c_str());
  return 2;
}

int fail(const Status& st) {
  std::fprintf(stderr, "canopy_demo: %s\n", st.toString().c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out = defaultOut();
  std::string name = "lissajous";
  double duration = 60.0;
  std::uint64_t seed = 1;
  for (int a = 1; a < argc; ++a) {
    const std::string flag = argv[a];
    if (flag != "--out" && flag != "--duration" && flag != "--seed" && flag != "--trajectory") {
      std::fprintf(stderr, "canopy_demo: unknown option '%s'\n", flag.c_str());
      return usage(argv[0]);
    }
    if (a + 1 >= argc) {
      std::fprintf(stderr, "canopy_demo: missing value after %s\n", flag.c_str());
      return usage(argv[0]);
    }
    const std::string value = argv[++a];
    if (flag == "--out") {
      out = value;
    } else if (flag == "--duration") {
      const Expected<double> d =
          parseDouble(value, flag, kMinDurationS, datasets::Simulator::kMaxDurationS);
      if (!d.isOk()) return badValue(d.status());
      duration = *d;
    } else if (flag == "--seed") {
      const Expected<std::int64_t> n = parseInteger(value, flag, 0);
      if (!n.isOk()) return badValue(n.status());
      seed = static_cast<std::uint64_t>(*n);
    } else {
      name = value;
    }
  }

  std::printf("Canopy demo: stereo-inertial fixed-lag smoothing on a simulated sequence\n");
  const std::string seq_dir = out + "/sequence";
  const std::string replay_dir = out + "/replay";
  std::error_code ec;
  std::filesystem::remove_all(seq_dir, ec);
  const datasets::SimulatorConfig config;  // EuRoC-like: ADIS16448 IMU, 752x480 stereo, 1 px
  Expected<datasets::SplineTrajectory> trajectory = datasets::proceduralTrajectory(
      name, duration + 1.0, static_cast<std::int64_t>(config.knot_spacing_s * 1e9));
  if (!trajectory.isOk()) return fail(trajectory.status());
  Expected<datasets::Simulator> sim =
      datasets::Simulator::create(std::move(trajectory).value(), config, seed, duration);
  if (!sim.isOk()) return fail(sim.status());
  datasets::Simulator simulator = std::move(sim).value();
  Expected<datasets::SimulationStats> stats = datasets::writeSimulationEuroc(&simulator, seq_dir);
  if (!stats.isOk()) return fail(stats.status());
  std::printf(
      "  simulated  %.0f s of the '%s' trajectory: IMU 200 Hz, stereo 20 Hz, %.0f features per "
      "frame, %lld outlier observations\n             -> %s\n",
      duration, name.c_str(), stats->meanObservationsPerFrame(),
      static_cast<long long>(stats->outliers), seq_dir.c_str());

  vio::ReplayOptions options;
  options.dataset = seq_dir;
  options.out_dir = replay_dir;
  options.batch = true;
  options.nees_every_n = 5;
  options.progress = isatty(fileno(stderr)) != 0;
  Expected<vio::ReplaySummary> s = vio::runReplay(options);
  if (!s.isOk()) return fail(s.status());
  std::printf(
      "  back end   %d keyframes (every 0.2 s), 5 s window, %.0f smart factors on average\n",
      s->keyframes, s->mean_smart_factors);
  std::printf(
      "  latency    per keyframe: median %.2f ms, p95 %.2f ms, p99 %.2f ms, max %.2f ms "
      "(%.0f keyframes/s)\n",
      s->latency_ms_p50, s->latency_ms_p95, s->latency_ms_p99, s->latency_ms_max,
      1e3 / s->latency_ms_mean);
  std::printf(
      "  accuracy   ATE %.4f m, rotation %.3f deg (position+yaw alignment); "
      "RPE %.3f %%\n",
      s->ate_rmse_m, s->rot_rmse_deg, s->rpe_trans_mean_pct);
  std::printf("  smoothed   each keyframe's estimate when it left the window: ATE %.4f m\n",
              s->smoothed_ate_rmse_m);
  std::printf(
      "  batch      same factors, all keyframes, no marginalization: ATE %.4f m "
      "(%d iterations, %.2f s)\n",
      s->batch_ate_rmse_m, s->batch_iterations, s->batch_seconds);
  std::printf("  consistency mean pose NEES %.2f (6 dof, %d samples)\n", s->nees_mean,
              s->nees_samples);
  std::printf("  memory     peak RSS %.0f MB (%.0f MB of it code and libraries at the start)\n",
              s->peak_rss_mb, s->start_rss_mb);
  std::printf("  outputs    %s/{trajectory.csv, trajectory.tum, keyframes.csv, summary.json}\n",
              replay_dir.c_str());
  std::printf("  plots      %s/eval/trajectory_top.svg, %s/eval/error_over_time.svg\n",
              replay_dir.c_str(), replay_dir.c_str());
  return 0;
}
