// canopy_evaluate: scores an estimated trajectory against ground truth (ATE after alignment,
// RPE over distance segments) and prints a JSON summary on stdout. See usage() below.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/evaluation/evaluation_report.h"
#include "datasets/evaluation/trajectory_io.h"
#include "datasets/evaluation/trajectory_metrics.h"

namespace {

using canopy::Expected;
using canopy::Status;
namespace eval = canopy::eval;

void usage(std::FILE* to) {
  std::fprintf(
      to,
      "usage: canopy_evaluate --groundtruth FILE --estimate FILE [options]\n"
      "\n"
      "Associates the estimate with the ground truth by timestamp, aligns it, and prints a JSON\n"
      "summary (ATE, orientation error, RPE) on stdout. Either file may be EuRoC csv\n"
      "(t[ns],px,py,pz,qw,qx,qy,qz,...) or TUM text (t[s] tx ty tz qx qy qz qw); the format\n"
      "and the time unit are detected.\n"
      "\n"
      "options:\n"
      "  --align se3|posyaw|sim3|none  alignment before the ATE (default posyaw: position +\n"
      "                                yaw, the 4 unobservable degrees of freedom of VIO)\n"
      "  --align-frames N              align on the first N pairs only (default -1: all)\n"
      "  --max-dt-ms MS                association tolerance (default 10)\n"
      "  --offset-ms MS                added to the estimate timestamps (default 0)\n"
      "  --rpe-lengths L1,L2,...       RPE segment lengths in m (default 10,20,30,40,50 %%\n"
      "                                of the ground-truth path length)\n"
      "  --drop-duplicates             drop a pose whose timestamp repeats the previous one\n"
      "                                (default: such a file is an error)\n"
      "  --out DIR                     also write summary.json, errors.csv (per pose),\n"
      "                                trajectory_top.svg, error_over_time.svg and\n"
      "                                aligned_estimate.txt into DIR\n"
      "  --help                        this text\n"
      "\n"
      "exit status: 0 ok, 1 evaluation failed (unreadable file, no overlap), 2 bad usage\n");
}

int badUsage(const std::string& what) {
  std::fprintf(stderr, "canopy_evaluate: %s\n(run with --help for usage)\n", what.c_str());
  return 2;
}

bool parseNumber(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && end == text.c_str() + text.size();
}

}  // namespace

int main(int argc, char** argv) {
  std::string gt_path, est_path, out_dir;
  eval::EvaluationOptions options;
  eval::ReadOptions read_options;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage(stdout);
      return 0;
    }
    if (arg == "--drop-duplicates") {
      read_options.drop_duplicate_timestamps = true;
      continue;
    }
    if (i + 1 >= argc)
      return badUsage(arg == "--groundtruth" || arg == "--estimate" || arg == "--align" ||
                              arg == "--out" || arg == "--align-frames" || arg == "--max-dt-ms" ||
                              arg == "--offset-ms" || arg == "--rpe-lengths"
                          ? "option " + arg + " needs a value"
                          : "unknown option '" + arg + "'");
    const std::string value = argv[++i];
    double number = 0.0;
    if (arg == "--groundtruth") {
      gt_path = value;
    } else if (arg == "--estimate") {
      est_path = value;
    } else if (arg == "--out") {
      out_dir = value;
    } else if (arg == "--align") {
      if (!eval::parseAlignmentType(value, &options.align)) {
        return badUsage("--align must be se3, posyaw, sim3 or none, not '" + value + "'");
      }
    } else if (arg == "--align-frames") {
      if (!parseNumber(value, &number) || number != static_cast<int>(number) ||
          (number < 1 && number != -1)) {
        return badUsage("--align-frames must be -1 or a positive integer, not '" + value + "'");
      }
      options.align_frames = static_cast<int>(number);
    } else if (arg == "--max-dt-ms") {
      if (!parseNumber(value, &number) || !(number >= 0)) {
        return badUsage("--max-dt-ms must be a non-negative number, not '" + value + "'");
      }
      options.association.max_dt_ns = static_cast<std::int64_t>(number * 1e6);
    } else if (arg == "--offset-ms") {
      if (!parseNumber(value, &number)) {
        return badUsage("--offset-ms must be a number, not '" + value + "'");
      }
      options.association.estimate_offset_ns = static_cast<std::int64_t>(number * 1e6);
    } else if (arg == "--rpe-lengths") {
      std::stringstream ss(value);
      std::string item;
      while (std::getline(ss, item, ',')) {
        if (!parseNumber(item, &number) || !(number > 0)) {
          return badUsage("--rpe-lengths needs positive lengths in m, not '" + item + "'");
        }
        options.rpe.lengths_m.push_back(number);
      }
    } else {
      return badUsage("unknown option '" + arg + "'");
    }
  }
  if (gt_path.empty() || est_path.empty()) {
    return badUsage("both --groundtruth FILE and --estimate FILE are required");
  }

  const Expected<eval::Trajectory> gt = eval::readTrajectory(gt_path, read_options);
  if (!gt.isOk()) {
    std::fprintf(stderr, "canopy_evaluate: ground truth: %s\n", gt.status().toString().c_str());
    return 1;
  }
  const Expected<eval::Trajectory> est = eval::readTrajectory(est_path, read_options);
  if (!est.isOk()) {
    std::fprintf(stderr, "canopy_evaluate: estimate: %s\n", est.status().toString().c_str());
    return 1;
  }
  const Expected<eval::EvaluationResult> result =
      eval::evaluateTrajectory(gt.value(), est.value(), options);
  if (!result.isOk()) {
    std::fprintf(stderr, "canopy_evaluate: %s vs %s: %s\n", est_path.c_str(), gt_path.c_str(),
                 result.status().toString().c_str());
    return 1;
  }
  const eval::ReportContext context{gt_path, est_path, options.association};
  std::cout << eval::summaryJson(result.value(), context) << std::endl;
  if (!out_dir.empty()) {
    const Status s = eval::writeReport(result.value(), context, out_dir);
    if (!s.isOk()) {
      std::fprintf(stderr, "canopy_evaluate: %s\n", s.toString().c_str());
      return 1;
    }
  }
  return 0;
}
