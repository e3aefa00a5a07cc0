// canopy_bench_vio: the VIO back end at the default config on a 100 s simulated sequence (the
// built-in "lissajous" trajectory, EuRoC-like sensors), replayed from its EuRoC-layout files.
// Prints one JSON object per line:
//   vio_replay: the per-keyframe update time (median, p95, p99, max), keyframes per second of
//     update time (keyframes_per_s) and of data (keyframes_per_data_s, with the keyframe rule
//     that made each: keyframe_reasons),
//     peak and start resident memory, the heap in use after the warm-up and at the end, ATE;
//   vio_phases_ms_p50, vio_phases_ms_p99: the median and p99 time of each phase;
//   vio_allocations: heap allocations (operator new calls, and their bytes) per steady-state
//     keyframe: only while the back end processes the keyframes after the first
//     ReplayOptions::warmup_keyframes, with the inputs read into memory beforehand
//     (ReplayOptions::preload), so neither file reading nor the replay's own bookkeeping is
//     counted; beside them all malloc calls in the same span (operator new's and Eigen's); and,
//     for comparison, the operator new calls of the whole replay (reading the files and the
//     evaluation included: the figure this bench printed before). Counted by
//     tests/support/allocation_counter.h (glibc only, never under a sanitizer: else all 0).
//
//   canopy_bench_vio [--duration S] [--seed N] [--trajectory NAME] [--config FILE]
//                    [--max-track-length N] [--groundtruth FILE [--imu FILE]]
//                    [--mode fixed-lag|batch] [--nees-every N] [--window config|full]
// --max-track-length sets the simulator's SimulatorConfig::max_track_length_frames (0: tracks
// live until lost or out of view, as real front-end tracks do; default 40).
// --groundtruth simulates along a recorded trajectory (EuRoC state csv or TUM) instead of the
// procedural one, --imu with the recorded IMU of that recording (Simulator::createRecorded)
// instead of a simulated one; --mode batch also solves the batch optimum of the same factors
// (batch_ate_rmse_m), --nees-every the pose NEES and the bias check (vio/tools/replay.h).
// --window full keeps every keyframe in the window (no marginalization: iSAM2 on all factors
// so far), so that the per-keyframe estimate is the causal optimum that the fixed-lag one
// approximates, and its final (smoothed) estimate the batch optimum.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/common/parse_number.h"
#include "datasets/euroc/euroc_types.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"
#include "tests/support/allocation_counter.h"
#include "vio/tools/replay.h"

namespace {

using namespace canopy;  // NOLINT: a tool's main

int fail(const Status& st) {
  std::fprintf(stderr, "canopy_bench_vio: %s\n", st.toString().c_str());
  return 1;
}

int badUsage(const Status& st) {
  std::fprintf(stderr, "canopy_bench_vio: %s\n", st.message().c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  double duration = 100.0;
  std::uint64_t seed = 7;
  std::string name = "lissajous";
  std::string config_file, truth_file, imu_file;
  bool batch = false;
  // A recorded IMU along a poses-only ground truth (TUM, e.g. MH_03): the simulator's biases
  // are zero, not the recording's, so there is no bias reference to check against.
  bool poses_only = false;
  int nees_every = 0;
  bool full_window = false;
  datasets::SimulatorConfig config;
  for (int a = 1; a < argc; a += 2) {
    if (a + 1 >= argc) {
      std::fprintf(stderr, "missing value after %s\n", argv[a]);
      return 2;
    }
    if (std::strcmp(argv[a], "--duration") == 0) {
      const Expected<double> d =
          parseDouble(argv[a + 1], argv[a], 1.0, datasets::Simulator::kMaxDurationS);
      if (!d.isOk()) return badUsage(d.status());
      duration = *d;
    } else if (std::strcmp(argv[a], "--seed") == 0) {
      const Expected<std::int64_t> n = parseInteger(argv[a + 1], argv[a], 0);
      if (!n.isOk()) return badUsage(n.status());
      seed = static_cast<std::uint64_t>(*n);
    } else if (std::strcmp(argv[a], "--trajectory") == 0) {
      name = argv[a + 1];
    } else if (std::strcmp(argv[a], "--config") == 0) {
      config_file = argv[a + 1];
    } else if (std::strcmp(argv[a], "--groundtruth") == 0) {
      truth_file = argv[a + 1];
    } else if (std::strcmp(argv[a], "--imu") == 0) {
      imu_file = argv[a + 1];
    } else if (std::strcmp(argv[a], "--mode") == 0) {
      if (std::strcmp(argv[a + 1], "batch") != 0 && std::strcmp(argv[a + 1], "fixed-lag") != 0) {
        return badUsage(Status(StatusCode::kInvalidArgument, "--mode: fixed-lag or batch"));
      }
      batch = std::strcmp(argv[a + 1], "batch") == 0;
    } else if (std::strcmp(argv[a], "--nees-every") == 0) {
      const Expected<std::int64_t> n = parseInteger(argv[a + 1], argv[a], 0, 1000000);
      if (!n.isOk()) return badUsage(n.status());
      nees_every = static_cast<int>(*n);
    } else if (std::strcmp(argv[a], "--window") == 0) {
      if (std::strcmp(argv[a + 1], "full") != 0 && std::strcmp(argv[a + 1], "config") != 0) {
        return badUsage(Status(StatusCode::kInvalidArgument, "--window: config or full"));
      }
      full_window = std::strcmp(argv[a + 1], "full") == 0;
    } else if (std::strcmp(argv[a], "--max-track-length") == 0) {
      const Expected<std::int64_t> n = parseInteger(argv[a + 1], argv[a], 0, 1000000);
      if (!n.isOk()) return badUsage(n.status());
      config.max_track_length_frames = static_cast<int>(*n);
    } else {
      std::fprintf(stderr, "unknown option '%s'\n", argv[a]);
      return 2;
    }
  }
  const std::string dir =
      (std::filesystem::temp_directory_path() /
       ("canopy_bench_vio_" + std::to_string(seed) + "_" + std::to_string(getpid())))
          .string();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  if (!imu_file.empty() && truth_file.empty()) {
    return badUsage(Status(StatusCode::kInvalidArgument, "--imu needs --groundtruth"));
  }
  Expected<datasets::Simulator> sim = Status(StatusCode::kNotFound, "");
  if (truth_file.empty()) {
    Expected<datasets::SplineTrajectory> traj = datasets::proceduralTrajectory(
        name, duration + 1.0, static_cast<std::int64_t>(config.knot_spacing_s * 1e9));
    if (!traj.isOk()) return fail(traj.status());
    sim = datasets::Simulator::create(std::move(traj).value(), config, seed, duration);
  } else {
    name = std::filesystem::path(truth_file).stem().string();
    if (imu_file.empty()) {
      Expected<std::vector<datasets::StampedPose>> poses = datasets::readTrajectoryFile(truth_file);
      if (!poses.isOk()) return fail(poses.status());
      Expected<datasets::SplineTrajectory> traj = datasets::SplineTrajectory::fit(
          *poses, static_cast<std::int64_t>(config.knot_spacing_s * 1e9),
          static_cast<std::int64_t>(config.max_gap_s * 1e9));
      if (!traj.isOk()) return fail(traj.status());
      sim = datasets::Simulator::create(std::move(traj).value(), config, seed, duration);
    } else {
      sim = datasets::simulateRecording(truth_file, imu_file, config, seed, duration,
                                        &poses_only);
    }
  }
  if (!sim.isOk()) return fail(sim.status());
  datasets::Simulator simulator = std::move(sim).value();
  Expected<datasets::SimulationStats> stats = datasets::writeSimulationEuroc(&simulator, dir);
  if (!stats.isOk()) return fail(stats.status());

  vio::ReplayOptions options;
  options.dataset = dir;
  options.config = config_file;
  vio::BackendParams params;
  if (full_window) {
    if (!config_file.empty()) {
      Expected<vio::BackendParams> loaded = vio::loadBackendParams(config_file);
      if (!loaded.isOk()) return fail(loaded.status());
      params = *loaded;
    }
    // Longer than the sequence (not infinite: the smart factors reserve views for a window).
    params.lag_s = duration + 1.0;
    params.lag_keyframes = 0;
    options.params = &params;
  }
  options.preload = true;
  options.batch = batch;
  options.nees_every_n = nees_every;
  const int warmup = options.warmup_keyframes;
  // The span counts only inside the back end, from the first steady keyframe on.
  bool steady = false;
  options.before_backend = [warmup, &steady](int keyframes_out) {
    if (keyframes_out < warmup) return;
    if (!steady) {
      test::beginSpan();
    } else {
      test::resumeSpan();
    }
    steady = true;
  };
  options.after_backend = [] { test::endSpan(); };
  const long long allocations_before = test::operatorNewCalls();
  Expected<vio::ReplaySummary> s = vio::runReplay(options);
  const long long allocations = test::operatorNewCalls() - allocations_before;
  std::filesystem::remove_all(dir, ec);
  if (!s.isOk()) return fail(s.status());

  const bool biases = s->bias_samples > 0 && !poses_only;
  std::string reasons;
  for (std::size_t r = 1; r < s->keyframe_reasons.size(); ++r) {
    reasons += std::string(r > 1 ? ", \"" : "\"") +
               vio::toString(static_cast<vio::KeyframeReason>(r)) +
               "\": " + std::to_string(s->keyframe_reasons[r]);
  }
  std::printf(
      "{\"bench\": \"vio_replay\", \"trajectory\": \"%s\", \"duration_s\": %.0f, \"seed\": %llu, "
      "\"max_track_length\": %d, \"keyframes\": %d, \"mean_smart_factors\": %.1f, "
      "\"mean_landmarks\": %.1f, \"mean_features_per_frame\": %.1f, \"keyframe_ms_p50\": %.3f, "
      "\"keyframe_ms_p95\": %.3f, \"keyframe_ms_p99\": %.3f, \"keyframe_ms_max\": %.3f, "
      "\"keyframes_per_s\": %.1f, \"peak_rss_mb\": %.1f, \"start_rss_mb\": %.1f, "
      "\"heap_mb_after_warmup\": %.2f, \"heap_mb_end\": %.2f, \"ate_rmse_m\": %.4f, "
      "\"smoothed_ate_rmse_m\": %.4f, "
      "\"rot_rmse_deg\": %.3f, \"imu\": \"%s\", \"batch_ate_rmse_m\": %.4f, "
      "\"pose_nees_per_dof\": %.3f, \"nees_samples\": %d, \"bias_acc_within_2sigma\": %.3f, "
      "\"bias_gyro_within_2sigma\": %.3f, \"keyframes_per_data_s\": %.3f, "
      "\"keyframe_reasons\": {%s}}\n",
      name.c_str(), duration, static_cast<unsigned long long>(seed), config.max_track_length_frames,
      s->keyframes, s->mean_smart_factors, s->mean_landmarks, stats->meanObservationsPerFrame(),
      s->latency_ms_p50, s->latency_ms_p95, s->latency_ms_p99, s->latency_ms_max,
      1e3 / s->latency_ms_mean, s->peak_rss_mb, s->start_rss_mb, s->heap_mb_after_warmup,
      s->heap_mb_end, s->ate_rmse_m, s->smoothed_ate_rmse_m, s->rot_rmse_deg, imu_file.empty() ? "simulated" : "recorded",
      s->has_batch ? s->batch_ate_rmse_m : -1.0, s->nees_samples > 0 ? s->nees_mean / 6.0 : -1.0,
      s->nees_samples, biases ? s->bias_acc_within_2sigma : -1.0,
      biases ? s->bias_gyro_within_2sigma : -1.0, s->keyframes / duration,
      reasons.c_str());
  std::printf("{\"bench\": \"vio_phases_ms_p50\", %s}\n",
              vio::phaseJsonFields(s->phase_ms_p50).c_str());
  std::printf("{\"bench\": \"vio_phases_ms_p99\", %s}\n",
              vio::phaseJsonFields(s->phase_ms_p99).c_str());
  const int outputs = s->keyframes + s->failed_keyframes;
  const int steady_keyframes = std::max(1, outputs - warmup);
  const test::AllocationSpan counted = test::span();
  std::printf(
      "{\"bench\": \"vio_allocations\", \"warmup_keyframes\": %d, \"steady_keyframes\": %d, "
      "\"per_keyframe_steady\": %.1f, \"bytes_per_keyframe_steady\": %.0f, "
      "\"malloc_calls_per_keyframe_steady\": %.1f, \"allocations_whole_replay\": %lld, "
      "\"per_keyframe_whole_replay\": %.0f}\n",
      warmup, outputs - warmup,
      static_cast<double>(counted.operator_new_calls) / steady_keyframes,
      static_cast<double>(counted.operator_new_bytes) / steady_keyframes,
      static_cast<double>(counted.malloc_calls) / steady_keyframes, allocations,
      static_cast<double>(allocations) / std::max(1, s->keyframes));
  return 0;
}
