// canopy_track --dataset DIR [--output DIR] [--max-features N] [--max-frames N] [--threads N]
//              [--quiet]
//
// Runs the stereo front end over the EuRoC folder DIR (the mav0 folder or its parent) and
// writes mav0/tracks0/data.csv and sensor.yaml (or into --output). A progress bar goes to
// stderr when it is a terminal. Exit code 0 on success (warnings about bad images included),
// 1 when the run could not be done, 2 on bad arguments. --threads sets OpenCV's thread count
// (default 1: on small images its thread pool costs more than it gains on a shared 2-core CPU).
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <iostream>
#include <opencv2/core.hpp>
#include <string>

#include "core/common/parse_number.h"
#include "vio/frontend/euroc_tracking.h"

namespace {

constexpr int kMaxCount = 1000000;  // --max-features, --max-frames

void usage() {
  std::cerr << "usage: canopy_track --dataset DIR [--output DIR] [--max-features N] "
               "[--max-frames N] [--threads N] [--quiet]\n"
               "  Tracks stereo features in the EuRoC folder DIR (mav0 or its parent) and\n"
               "  writes mav0/tracks0/{data.csv,sensor.yaml} (or into --output DIR, which must\n"
               "  not be inside cam0, cam1, imu0 or state_groundtruth_estimate0).\n"
               "  --max-features N in [1, 1000000], --max-frames N in [-1, 1000000] (-1: all),\n"
               "  --threads N in [0, 256].\n";
}

// `text` as an integer in [lo, hi] into *out; false after printing why not.
bool parseInt(const std::string& flag, const std::string& text, int lo, int hi, int* out) {
  const canopy::Expected<std::int64_t> v = canopy::parseInteger(text, flag, lo, hi);
  if (!v.isOk()) {
    std::cerr << "canopy_track: " << v.status().message() << "\n";
    return false;
  }
  *out = static_cast<int>(*v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset;
  canopy::frontend::TrackingRunOptions options;
  bool quiet = false;
  int threads = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--quiet") {
      quiet = true;
      continue;
    }
    if (arg == "--help" || arg == "-h") {
      usage();
      return 0;
    }
    if (arg != "--dataset" && arg != "--output" && arg != "--max-features" &&
        arg != "--max-frames" && arg != "--threads") {
      std::cerr << "canopy_track: unknown option '" << arg << "'\n";
      usage();
      return 2;
    }
    if (i + 1 >= argc) {
      std::cerr << "canopy_track: missing value after " << arg << "\n";
      usage();
      return 2;
    }
    const std::string v = argv[++i];
    bool ok = true;
    if (arg == "--dataset") {
      dataset = v;
    } else if (arg == "--output") {
      options.output_dir = v;
    } else if (arg == "--max-features") {
      ok = parseInt(arg, v, 1, kMaxCount, &options.frontend.tracker.max_features);
    } else if (arg == "--max-frames") {
      ok = parseInt(arg, v, -1, kMaxCount, &options.max_frames);
    } else {
      ok = parseInt(arg, v, 0, 256, &threads);
    }
    if (!ok) {
      usage();
      return 2;
    }
  }
  if (dataset.empty()) {
    usage();
    return 2;
  }

  cv::setNumThreads(threads);
  const bool bar = !quiet && isatty(fileno(stderr));
  canopy::frontend::ProgressCallback progress;
  if (bar) {
    progress = [](int done, int total) {
      const int width = 40;
      const int filled = total > 0 ? done * width / total : width;
      std::fprintf(stderr, "\r[%s%s] %d/%d",
                   std::string(static_cast<std::size_t>(filled), '#').c_str(),
                   std::string(static_cast<std::size_t>(width - filled), ' ').c_str(), done, total);
      if (done == total) std::fprintf(stderr, "\n");
      std::fflush(stderr);
    };
  }
  canopy::Expected<canopy::frontend::TrackingRunSummary> run =
      canopy::frontend::runEurocTracking(dataset, options, progress);
  if (!run.isOk()) {
    std::cerr << "canopy_track: " << run.status().toString() << "\n";
    return 1;
  }
  const canopy::frontend::TrackingRunSummary& s = *run;
  for (const std::string& w : s.warnings) std::cerr << "canopy_track: warning: " << w << "\n";
  if (!quiet) {
    std::printf(
        "{\"output\": \"%s\", \"cam0_entries\": %d, \"frames\": %d, \"stereo_frames\": %d, "
        "\"mono_frames\": %d, \"skipped_frames\": %d, \"cam1_unpaired\": %d, \"tracks\": %lld, "
        "\"observations\": %lld, \"stereo_observations\": %lld, \"warnings\": %zu, "
        "\"ms_per_frame\": {\"rectify\": %.3f, \"track\": %.3f, \"detect\": %.3f, "
        "\"stereo\": %.3f, \"total\": %.3f}}\n",
        s.output_dir.c_str(), s.cam0_entries, s.frames_written, s.stereo_frames, s.mono_frames,
        s.skipped_frames, s.cam1_unpaired, static_cast<long long>(s.tracks),
        static_cast<long long>(s.observations), static_cast<long long>(s.stereo_observations),
        s.warnings.size(), s.mean_timings.rectify_ms, s.mean_timings.track_ms,
        s.mean_timings.detect_ms, s.mean_timings.stereo_ms, s.mean_timings.total_ms);
  }
  return 0;
}
