// canopy_euroc_replay: runs the VIO back end on a sequence in the EuRoC ASL layout with
// Canopy's mav0/tracks0/ (from canopy_simulate or a front end; for a sequence with images but
// no tracks0, from canopy_track, which it runs first) and writes the trajectory, per-keyframe
// statistics, summary.json and the evaluation plots (vio/tools/replay.h).
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

#include "core/common/parse_number.h"
#include "vio/tools/replay.h"

namespace {

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: canopy_euroc_replay --dataset DIR --out DIR [--groundtruth FILE]\n"
               "                           [--config FILE] [--mode fixed-lag|batch]\n"
               "                           [--static-init] [--nees-every N] [--tracker FILE]\n"
               "                           [--realtime [--speed X]]\n"
               "  --dataset DIR      the mav0 folder (imu0/, tracks0/) or the folder holding it;\n"
               "                     with cam0/ and cam1/ but no tracks0/, canopy_track runs\n"
               "                     first and writes its tracks into <out>/tracks0/\n"
               "  --out DIR          trajectory.{csv,tum}, keyframes.csv, summary.json, eval/\n"
               "                     (not inside the dataset's cam0, cam1, imu0, tracks0 or\n"
               "                     state_groundtruth_estimate0)\n"
               "  --groundtruth FILE trajectory to evaluate against and to initialize from\n"
               "                     (EuRoC state csv, or poses only: TUM or EuRoC pose csv,\n"
               "                     velocity from the neighbouring poses, zero biases); default:\n"
               "                     the dataset's state_groundtruth_estimate0/data.csv if any,\n"
               "                     else a static start\n"
               "  --config FILE      back end yaml (default: the built-in values of\n"
               "                     config/backend/euroc.yaml)\n"
               "  --mode batch       also solve the same factors over all keyframes with the\n"
               "                     batch solver (trajectory_batch.*, eval_batch/)\n"
               "  --static-init      initialize from a static start even with ground truth\n"
               "  --nees-every N     pose covariance and NEES every N keyframes\n"
               "  --tracker FILE     the canopy_track to run (default: the one next to this\n"
               "                     program, else the first on PATH)\n"
               "  --realtime         pace the streams by their timestamps through the threaded\n"
               "                     pipeline (vio::Pipeline); summary.json gets\n"
               "                     end_to_end_ms_p50/p99 and dropped_frames\n"
               "  --speed X          with --realtime: X times real time (default 1, 0.01-1000)\n");
}

int fail(const std::string& message) {
  std::fprintf(stderr, "canopy_euroc_replay: %s\n", message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  canopy::vio::ReplayOptions options;
  options.progress = true;
  bool realtime = false;
  double speed = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return 0;
    }
    if (arg == "--static-init") {
      options.static_init = true;
      continue;
    }
    if (arg == "--realtime") {
      realtime = true;
      continue;
    }
    const bool takes_value = arg == "--dataset" || arg == "--out" || arg == "--groundtruth" ||
                             arg == "--config" || arg == "--mode" || arg == "--nees-every" ||
                             arg == "--tracker" || arg == "--speed";
    if (!takes_value) {
      usage(stderr);
      return fail("unknown option '" + arg + "'");
    }
    if (i + 1 >= argc) {
      usage(stderr);
      return fail("missing value after " + arg);
    }
    const std::string value = argv[++i];
    if (arg == "--dataset") {
      options.dataset = value;
    } else if (arg == "--out") {
      options.out_dir = value;
    } else if (arg == "--groundtruth") {
      options.groundtruth = value;
    } else if (arg == "--config") {
      options.config = value;
    } else if (arg == "--mode") {
      if (value != "batch" && value != "fixed-lag") return fail("--mode: fixed-lag or batch");
      options.batch = value == "batch";
    } else if (arg == "--nees-every") {
      const canopy::Expected<std::int64_t> n =
          canopy::parseInteger(value, arg, 0, std::numeric_limits<int>::max());
      if (!n.isOk()) return fail(n.status().message());
      options.nees_every_n = static_cast<int>(*n);
    } else if (arg == "--speed") {
      const canopy::Expected<double> x = canopy::parseDouble(value, arg, 0.01, 1000.0);
      if (!x.isOk()) return fail(x.status().message());
      speed = *x;
    } else {
      options.tracker = value;
    }
  }
  if (speed > 0.0 && !realtime) return fail("--speed needs --realtime");
  if (realtime) options.realtime_speed = speed > 0.0 ? speed : 1.0;
  if (options.dataset.empty() || options.out_dir.empty()) {
    usage(stderr);
    return fail("--dataset and --out are required");
  }
  canopy::Expected<canopy::vio::ReplaySummary> s = canopy::vio::runReplay(options);
  if (!s.isOk()) return fail(s.status().toString());
  std::printf("%s\n", s->json.c_str());
  return 0;
}
