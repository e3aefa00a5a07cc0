// canopy_bench_vio: the VIO back end at the default config on a 100 s simulated sequence (the
// built-in "lissajous" trajectory, EuRoC-like sensors), replayed from its EuRoC-layout files.
// Prints one JSON object per line: the per-keyframe update time (median, p95, p99, max),
// keyframes per second, peak resident memory and ATE, then the median time of each phase,
// then the heap allocations per keyframe (operator new calls during the replay, reading the
// dataset files included, divided by the keyframes).
//
//   canopy_bench_vio [--duration S] [--seed N] [--trajectory NAME] [--config FILE]
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <new>
#include <string>

#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"
#include "vio/tools/replay.h"

namespace {
std::atomic<long long> g_allocations{0};
}  // namespace

// Counts every allocation of this program (the replaceable global forms; aligned and array
// forms forward here).
void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

int main(int argc, char** argv) {
  using namespace canopy;  // NOLINT: a tool's main
  double duration = 100.0;
  std::uint64_t seed = 7;
  std::string name = "lissajous";
  std::string config_file;
  for (int a = 1; a + 1 < argc; a += 2) {
    if (std::strcmp(argv[a], "--duration") == 0) {
      duration = std::atof(argv[a + 1]);
    } else if (std::strcmp(argv[a], "--seed") == 0) {
      seed = std::strtoull(argv[a + 1], nullptr, 10);
    } else if (std::strcmp(argv[a], "--trajectory") == 0) {
      name = argv[a + 1];
    } else if (std::strcmp(argv[a], "--config") == 0) {
      config_file = argv[a + 1];
    } else {
      std::fprintf(stderr, "unknown option %s\n", argv[a]);
      return 2;
    }
  }
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("canopy_bench_vio_" + std::to_string(seed)))
          .string();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  const datasets::SimulatorConfig config;
  Expected<datasets::SplineTrajectory> traj = datasets::proceduralTrajectory(
      name, duration + 1.0, static_cast<std::int64_t>(config.knot_spacing_s * 1e9));
  if (!traj.isOk()) {
    std::fprintf(stderr, "%s\n", traj.status().toString().c_str());
    return 1;
  }
  Expected<datasets::Simulator> sim =
      datasets::Simulator::create(std::move(traj).value(), config, seed, duration);
  if (!sim.isOk()) {
    std::fprintf(stderr, "%s\n", sim.status().toString().c_str());
    return 1;
  }
  datasets::Simulator simulator = std::move(sim).value();
  Expected<datasets::SimulationStats> stats = datasets::writeSimulationEuroc(&simulator, dir);
  if (!stats.isOk()) {
    std::fprintf(stderr, "%s\n", stats.status().toString().c_str());
    return 1;
  }
  vio::ReplayOptions options;
  options.dataset = dir;
  options.config = config_file;
  const long long allocations_before = g_allocations.load();
  Expected<vio::ReplaySummary> s = vio::runReplay(options);
  const long long allocations = g_allocations.load() - allocations_before;
  std::filesystem::remove_all(dir, ec);
  if (!s.isOk()) {
    std::fprintf(stderr, "%s\n", s.status().toString().c_str());
    return 1;
  }
  std::printf(
      "{\"bench\": \"vio_replay\", \"trajectory\": \"%s\", \"duration_s\": %.0f, \"seed\": %llu, "
      "\"keyframes\": %d, \"mean_smart_factors\": %.1f, \"mean_landmarks\": %.1f, "
      "\"mean_features_per_frame\": %.1f, \"keyframe_ms_p50\": %.3f, \"keyframe_ms_p95\": %.3f, "
      "\"keyframe_ms_p99\": %.3f, \"keyframe_ms_max\": %.3f, \"keyframes_per_s\": %.1f, "
      "\"peak_rss_mb\": %.1f, \"start_rss_mb\": %.1f, \"ate_rmse_m\": %.4f, \"rot_rmse_deg\": "
      "%.3f}\n",
      name.c_str(), duration, static_cast<unsigned long long>(seed), s->keyframes,
      s->mean_smart_factors, s->mean_landmarks, stats->meanObservationsPerFrame(),
      s->latency_ms_p50, s->latency_ms_p95, s->latency_ms_p99, s->latency_ms_max,
      1e3 / s->latency_ms_mean, s->peak_rss_mb, s->start_rss_mb, s->ate_rmse_m, s->rot_rmse_deg);
  std::printf(
      "{\"bench\": \"vio_phases_ms_p50\", \"preintegrate\": %.3f, \"tracks\": %.3f, "
      "\"update\": %.3f, \"isam2_relinearize\": %.3f, \"isam2_ordering\": %.3f, "
      "\"isam2_eliminate\": %.3f, \"isam2_backsubstitute\": %.3f, \"marginalize\": %.3f, "
      "\"output\": %.3f}\n",
      s->preintegrate_ms_p50, s->tracks_ms_p50, s->update_ms_p50, s->isam2_relinearize_ms_p50,
      s->isam2_ordering_ms_p50, s->isam2_eliminate_ms_p50, s->isam2_backsubstitute_ms_p50,
      s->marginalize_ms_p50, s->output_ms_p50);
  std::printf("{\"bench\": \"vio_allocations\", \"allocations\": %lld, \"per_keyframe\": %.0f}\n",
              allocations, static_cast<double>(allocations) / std::max(1, s->keyframes));
  return 0;
}
