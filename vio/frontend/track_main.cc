// canopy_track --dataset DIR [--output DIR] [--max-features N] [--max-frames N] [--threads N]
//              [--quiet]
//
// Runs the stereo front end over the EuRoC folder DIR (the mav0 folder or its parent) and
// writes mav0/tracks0/data.csv and sensor.yaml (or into --output). A progress bar goes to
// stderr when it is a terminal. Exit code 0 on success (warnings about bad images included),
// 1 when the run could not be done, 2 on bad arguments. --threads sets OpenCV's thread count
// (default 1: on small images its thread pool costs more than it gains on a shared 2-core CPU).
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <opencv2/core.hpp>
#include <string>

#include "vio/frontend/euroc_tracking.h"

namespace {

void usage() {
  std::cerr << "usage: canopy_track --dataset DIR [--output DIR] [--max-features N] "
               "[--max-frames N] [--threads N] [--quiet]\n"
               "  Tracks stereo features in the EuRoC folder DIR (mav0 or its parent) and\n"
               "  writes mav0/tracks0/{data.csv,sensor.yaml} (or into --output DIR).\n";
}

bool parseInt(const std::string& s, int* out) {
  char* end = nullptr;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (end == s.c_str() || *end != '\0' || v < -1 || v > 1000000) return false;
  *out = static_cast<int>(v);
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
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string v;
    if (arg == "--dataset" && value(&dataset)) {
    } else if (arg == "--output" && value(&options.output_dir)) {
    } else if (arg == "--max-features" && value(&v) &&
               parseInt(v, &options.frontend.tracker.max_features) &&
               options.frontend.tracker.max_features > 0) {
    } else if (arg == "--max-frames" && value(&v) && parseInt(v, &options.max_frames)) {
    } else if (arg == "--threads" && value(&v) && parseInt(v, &threads) && threads >= 0) {
    } else if (arg == "--quiet") {
      quiet = true;
    } else if (arg == "--help" || arg == "-h") {
      usage();
      return 0;
    } else {
      std::cerr << "canopy_track: bad argument '" << arg << "'\n";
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
