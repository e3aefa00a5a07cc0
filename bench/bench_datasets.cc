// canopy_bench_datasets: seconds to simulate 100 s of EuRoC-like data (200 Hz IMU, 20 Hz
// stereo tracks), in memory and written to the EuRoC layout, on the built-in trajectory and
// (when the data folder is there) on the EuRoC V1_02 ground truth. One JSON object per line;
// the best of 3 runs.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"

namespace {

using namespace canopy::datasets;  // NOLINT: a benchmark's main
using Clock = std::chrono::steady_clock;

constexpr double kDuration = 100.0;
constexpr std::int64_t kSpacingNs = 100000000;

double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Best of 3: in memory (steps consumed and dropped) and written to disk.
template <class Make>
void bench(const char* source, Make make) {
  double best_memory = 1e30, best_write = 1e30;
  SimulationStats stats;
  const std::string out =
      (std::filesystem::temp_directory_path() / "canopy_bench_datasets").string();
  for (int round = 0; round < 3; ++round) {
    auto t0 = Clock::now();
    canopy::Expected<Simulator> sim = make();
    if (!sim.isOk()) {
      std::fprintf(stderr, "%s: %s\n", source, sim.status().toString().c_str());
      return;
    }
    Simulator s = std::move(sim).value();
    SimulationStep step;
    while (s.next(&step)) {
    }
    best_memory = std::min(best_memory, seconds(t0, Clock::now()));
    stats = s.stats();

    t0 = Clock::now();
    Simulator w = std::move(make()).value();
    canopy::Expected<SimulationStats> written = writeSimulationEuroc(&w, out);
    if (!written.isOk()) {
      std::fprintf(stderr, "%s: %s\n", source, written.status().toString().c_str());
      return;
    }
    best_write = std::min(best_write, seconds(t0, Clock::now()));
  }
  std::filesystem::remove_all(out);
  std::printf(
      "{\"bench\": \"simulate\", \"source\": \"%s\", \"simulated_s\": %.1f, \"imu_samples\": %lld, "
      "\"frames\": %lld, \"landmarks\": %d, \"mean_features_per_frame\": %.1f, "
      "\"mean_track_length_frames\": %.1f, \"seconds_in_memory\": %.4f, "
      "\"seconds_with_euroc_write\": %.4f}\n",
      source, static_cast<double>(stats.imu_samples) * 0.005,
      static_cast<long long>(stats.imu_samples), static_cast<long long>(stats.frames),
      stats.landmarks, stats.meanObservationsPerFrame(), stats.meanEndedTrackLength(), best_memory,
      best_write);
}

}  // namespace

// Seconds to evaluate a 30 000-pose trajectory (evaluation_part.cc).
int benchEvaluation();

int main() {
  const SimulatorConfig config;
  bench("procedural:lissajous", [&]() -> canopy::Expected<Simulator> {
    canopy::Expected<SplineTrajectory> t =
        proceduralTrajectory("lissajous", kDuration + 1, kSpacingNs);
    if (!t.isOk()) return t.status();
    return Simulator::create(std::move(t).value(), config, 1, kDuration);
  });
  const std::string v102 = std::string(CANOPY_DATA_DIR) + "/openvins_euroc_mav/V1_02_medium.csv";
  if (std::filesystem::exists(v102)) {
    bench("euroc:V1_02_medium (83.3 s)", [&]() -> canopy::Expected<Simulator> {
      canopy::Expected<std::vector<StampedPose>> poses = readTrajectoryFile(v102);
      if (!poses.isOk()) return poses.status();
      canopy::Expected<SplineTrajectory> t = SplineTrajectory::fit(*poses, kSpacingNs, 1000000000);
      if (!t.isOk()) return t.status();
      return Simulator::create(std::move(t).value(), config, 1, kDuration);
    });
  }
  return benchEvaluation();
}
