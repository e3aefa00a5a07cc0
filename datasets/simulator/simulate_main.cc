// canopy_simulate: makes a stereo-inertial sequence in the EuRoC ASL layout (with Canopy's
// tracks0/) from a recorded trajectory or a built-in one. See datasets/simulator/simulator.h.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#ifdef CANOPY_SIMULATE_PNG
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#endif

#include "core/common/parse_number.h"
#include "datasets/euroc/csv.h"
#include "datasets/euroc/euroc_types.h"
#include "datasets/euroc/sensor_yaml.h"
#include "datasets/simulator/procedural_trajectory.h"
#include "datasets/simulator/room_renderer.h"
#include "datasets/simulator/simulation_writer.h"
#include "datasets/simulator/simulator.h"
#include "datasets/simulator/simulator_config.h"

namespace {

using namespace canopy::datasets;  // NOLINT: a tool's main

constexpr double kDefaultProceduralDuration = 60.0;
constexpr double kMinDuration = 0.001;  // s

// Whether `file` lies in <out_dir>/mav0, which the simulation writes (resolved through
// symlinks and "..").
bool insideWrittenFolders(const std::string& file, const std::string& out_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path f = fs::weakly_canonical(fs::absolute(file, ec), ec);
  const fs::path written = fs::weakly_canonical(fs::absolute(fs::path(out_dir) / "mav0", ec), ec);
  auto a = f.begin();
  auto b = written.begin();
  while (b != written.end() && a != f.end() && *a == *b) {
    ++a;
    ++b;
  }
  return b == written.end();
}

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: canopy_simulate (--trajectory FILE | --procedural NAME) --out DIR\n"
               "                       [--config FILE] [--seed N] [--duration SECONDS] [--render]\n"
               "                       [--imu RECORDED_IMU_CSV]\n"
               "  --trajectory FILE  EuRoC state csv (.csv) or TUM text (t tx ty tz qx qy qz qw)\n"
               "  --procedural NAME  built-in trajectory:");
  for (const std::string& n : proceduralTrajectoryNames()) std::fprintf(out, " %s", n.c_str());
  std::fprintf(out,
               "\n  --out DIR          writes DIR/mav0/{imu0,tracks0,state_groundtruth_estimate0,"
               "simulation0}\n"
               "  --config FILE      simulator yaml (default: the EuRoC-like values of\n"
               "                     config/simulator/euroc_like.yaml)\n"
               "  --seed N           random seed (default 1)\n"
               "  --imu FILE         a recorded IMU (ASL imu0/data.csv) on the trajectory's\n"
               "                     clock, written as recorded; frames at its timestamps\n"
               "                     (samples outside the trajectory clipped, and counted);\n"
               "                     imu0/sensor.yaml gets the ADIS16448 datasheet values, the\n"
               "                     ground truth the biases of a state csv; spline knots at\n"
               "                     most 0.02 s apart\n"
               "  --duration S       seconds to simulate, in [0.001, 3600] (default: the whole\n"
               "                     trajectory file, at most 3600 s, or %.0f s procedural)\n"
               "  limits: at most 3600 s, 2e6 landmarks (density x room surface), a room of 10 km\n"
               "          along each axis; config values finite and within\n"
               "          datasets/simulator/simulator_config.h (e.g. IMU rate <= 10 kHz)\n"
               "  --render           also render the textured room: DIR/mav0/cam0 and cam1 (EuRoC\n"
               "                     layout: data.csv, data/<t>.png, sensor.yaml; undistorted\n"
               "                     rectified pinhole pair, the frames of tracks0)%s\n",
               kDefaultProceduralDuration,
#ifdef CANOPY_SIMULATE_PNG
               "");
#else
               "\n                     (not available: built without OpenCV, "
               "CANOPY_WITH_OPENCV=OFF)");
#endif
}

int fail(const std::string& message) {
  std::fprintf(stderr, "canopy_simulate: %s\n", message.c_str());
  return 1;
}

#ifdef CANOPY_SIMULATE_PNG
// Renders every frame of `sim` (a copy of the simulator that wrote the other files, so the
// frame times and poses are the same) into <out>/mav0/cam0 and cam1. Returns the frame count.
canopy::Expected<long long> renderCameras(Simulator sim, const std::string& out_dir) {
  canopy::Expected<RoomRenderer> made = RoomRenderer::create(sim, RoomRendererConfig(), sim.seed());
  if (!made.isOk()) return made.status();
  RoomRenderer renderer = std::move(made).value();
  const std::string cam_dir[2] = {out_dir + "/mav0/cam0", out_dir + "/mav0/cam1"};
  std::optional<detail::TextFileWriter> lists[2];
  for (int c = 0; c < 2; ++c) {
    CANOPY_RETURN_IF_ERROR(
        writeCameraSensorYaml(renderedCameraInfo(sim.config(), c), cam_dir[c] + "/sensor.yaml"));
    canopy::Expected<detail::TextFileWriter> list =
        detail::TextFileWriter::create(cam_dir[c] + "/data.csv");
    if (!list.isOk()) return list.status();
    lists[c].emplace(std::move(list).value());
    lists[c]->buffer() = "#timestamp [ns],filename\n";
    std::error_code ec;
    std::filesystem::create_directories(cam_dir[c] + "/data", ec);
    if (ec) {
      return canopy::Status(canopy::StatusCode::kIoError,
                            "cannot create " + cam_dir[c] + "/data: " + ec.message());
    }
  }
  GrayImage images[2];
  SimulationStep step;
  long long frames = 0;
  const std::vector<int> png_params = {cv::IMWRITE_PNG_COMPRESSION, 1};
  while (sim.next(&step)) {
    if (!step.has_frame) continue;
    CANOPY_RETURN_IF_ERROR(renderer.renderStereo(step.state.T_w_b, &images[0], &images[1]));
    const std::string name = std::to_string(step.frame.t_ns) + ".png";
    for (int c = 0; c < 2; ++c) {
      const cv::Mat view(images[c].height, images[c].width, CV_8UC1, images[c].pixels.data());
      const std::string path = cam_dir[c] + "/data/" + name;
      if (!cv::imwrite(path, view, png_params)) {
        return canopy::Status(canopy::StatusCode::kIoError, "cannot write " + path);
      }
      lists[c]->buffer() += std::to_string(step.frame.t_ns) + "," + name + "\n";
      CANOPY_RETURN_IF_ERROR(lists[c]->maybeFlush());
    }
    ++frames;
  }
  for (int c = 0; c < 2; ++c) CANOPY_RETURN_IF_ERROR(lists[c]->close());
  return frames;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  std::string trajectory_file, procedural, out_dir, config_file, imu_file;
  std::uint64_t seed = 1;
  double duration = 0.0;
  bool render = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return 0;
    }
    if (arg == "--render") {
      render = true;
      continue;
    }
    if (arg != "--trajectory" && arg != "--procedural" && arg != "--out" && arg != "--config" &&
        arg != "--seed" && arg != "--duration" && arg != "--imu") {
      usage(stderr);
      return fail("unknown option '" + arg + "'");
    }
    if (i + 1 >= argc) {
      usage(stderr);
      return fail("missing value after " + arg);
    }
    const std::string value = argv[++i];
    if (arg == "--trajectory") {
      trajectory_file = value;
    } else if (arg == "--procedural") {
      procedural = value;
    } else if (arg == "--out") {
      out_dir = value;
    } else if (arg == "--config") {
      config_file = value;
    } else if (arg == "--imu") {
      imu_file = value;
    } else if (arg == "--seed") {
      const canopy::Expected<std::int64_t> n = canopy::parseInteger(value, arg, 0);
      if (!n.isOk()) return fail(n.status().message());
      seed = static_cast<std::uint64_t>(*n);
    } else {
      const canopy::Expected<double> d =
          canopy::parseDouble(value, arg, kMinDuration, Simulator::kMaxDurationS);
      if (!d.isOk()) return fail(d.status().message());
      duration = *d;
    }
  }
  if (trajectory_file.empty() == procedural.empty()) {
    usage(stderr);
    return fail("give exactly one of --trajectory and --procedural");
  }
  if (out_dir.empty()) {
    usage(stderr);
    return fail("--out is required");
  }
  if (!imu_file.empty() && trajectory_file.empty()) {
    usage(stderr);
    return fail("--imu needs --trajectory (the recording's ground truth, on the IMU's clock)");
  }
  if (!imu_file.empty() && insideWrittenFolders(imu_file, out_dir)) {
    return fail("--imu " + imu_file + " is inside " + out_dir +
                "/mav0, which --out overwrites; copy it elsewhere or choose another --out");
  }
#ifndef CANOPY_SIMULATE_PNG
  if (render) {
    return fail(
        "--render writes PNG images through OpenCV, and this canopy_simulate was built without "
        "it (CANOPY_WITH_OPENCV=OFF)");
  }
#endif

  const auto t0 = std::chrono::steady_clock::now();
  SimulatorConfig config;
  if (!config_file.empty()) {
    canopy::Expected<SimulatorConfig> loaded = loadSimulatorConfig(config_file);
    if (!loaded.isOk()) return fail(loaded.status().toString());
    config = *loaded;
  }
  const auto spacing_ns = static_cast<std::int64_t>(config.knot_spacing_s * 1e9 + 0.5);
  if (!trajectory_file.empty() && insideWrittenFolders(trajectory_file, out_dir)) {
    return fail("--trajectory " + trajectory_file + " is inside " + out_dir +
                "/mav0, which --out overwrites; copy it elsewhere or choose another --out");
  }
  canopy::Expected<Simulator> sim = canopy::Status(canopy::StatusCode::kNotFound, "");
  if (!imu_file.empty()) {
    bool poses_only = false;
    sim = simulateRecording(trajectory_file, imu_file, config, seed, duration, &poses_only);
    if (sim.isOk() && poses_only) {
      std::fprintf(stderr,
                   "canopy_simulate: %s has poses only: the ground truth's biases are zero\n",
                   trajectory_file.c_str());
    }
  } else {
    canopy::Expected<SplineTrajectory> trajectory =
        canopy::Status(canopy::StatusCode::kNotFound, "");
    if (!procedural.empty()) {
      if (duration <= 0) duration = kDefaultProceduralDuration;
      // A little beyond the duration: the last IMU interval needs the spline past its start.
      trajectory = proceduralTrajectory(procedural, duration + 1.0, spacing_ns);
    } else {
      canopy::Expected<std::vector<StampedPose>> poses = readTrajectoryFile(trajectory_file);
      if (!poses.isOk()) return fail(poses.status().toString());
      trajectory = SplineTrajectory::fit(*poses, spacing_ns,
                                         static_cast<std::int64_t>(config.max_gap_s * 1e9));
    }
    if (!trajectory.isOk()) return fail(trajectory.status().toString());
    sim = Simulator::create(std::move(trajectory).value(), config, seed, duration);
  }
  if (!sim.isOk()) return fail(sim.status().toString());
  Simulator simulator = std::move(sim).value();
  if (simulator.stats().imu_clipped_before + simulator.stats().imu_clipped_after > 0) {
    std::fprintf(stderr,
                 "canopy_simulate: %s: %lld samples before the trajectory's start and %lld after "
                 "its end (or the duration) left out\n",
                 imu_file.c_str(), static_cast<long long>(simulator.stats().imu_clipped_before),
                 static_cast<long long>(simulator.stats().imu_clipped_after));
  }
#ifdef CANOPY_SIMULATE_PNG
  // The renderer replays a copy from the start: same frames, same poses.
  const Simulator replay = simulator;
#endif
  canopy::Expected<SimulationStats> stats = writeSimulationEuroc(&simulator, out_dir);
  if (!stats.isOk()) return fail(stats.status().toString());
  long long rendered_frames = 0;
#ifdef CANOPY_SIMULATE_PNG
  if (render) {
    canopy::Expected<long long> rendered = renderCameras(replay, out_dir);
    if (!rendered.isOk()) return fail(rendered.status().toString());
    rendered_frames = *rendered;
  }
#endif
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const SimulationStats& s = *stats;
  std::printf(
      "{\"out\": \"%s\", \"seed\": %llu, \"simulated_s\": %.3f, \"imu_samples\": %lld, "
      "\"frames\": %lld, \"empty_frames\": %lld, \"landmarks\": %d, \"observations\": %lld, "
      "\"mean_features_per_frame\": %.2f, \"max_features_per_frame\": %d, "
      "\"mono_observations\": %lld, \"outliers\": %lld, \"tracks\": %lld, "
      "\"mean_track_length_frames\": %.2f, \"rendered_frames\": %lld, \"imu\": \"%s\", "
      "\"imu_clipped_before\": %lld, \"imu_clipped_after\": %lld, \"wall_s\": %.3f}\n",
      out_dir.c_str(), static_cast<unsigned long long>(seed),
      static_cast<double>(s.imu_samples * simulator.imuPeriodNs()) * 1e-9,
      static_cast<long long>(s.imu_samples), static_cast<long long>(s.frames),
      static_cast<long long>(s.empty_frames), s.landmarks, static_cast<long long>(s.observations),
      s.meanObservationsPerFrame(), s.max_observations_in_frame,
      static_cast<long long>(s.mono_observations), static_cast<long long>(s.outliers),
      static_cast<long long>(s.tracks), s.meanEndedTrackLength(), rendered_frames,
      imu_file.empty() ? "simulated" : "recorded", static_cast<long long>(s.imu_clipped_before),
      static_cast<long long>(s.imu_clipped_after), seconds);
  return 0;
}
