// canopy_evaluate: scores an estimated trajectory against ground truth (ATE after alignment,
// RPE over distance segments) and prints a JSON summary on stdout. See usage() below.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "core/common/parse_number.h"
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
      "  --strict-timestamps           a pose whose timestamp repeats the previous one is an\n"
      "                                error (default: it is dropped with a warning, as evo\n"
      "                                does; the TUM RGB-D ground truth has such rows)\n"
      "  --out DIR                     also write summary.json, errors.csv (per pose),\n"
      "                                trajectory_top.svg, error_over_time.svg and\n"
      "                                aligned_estimate.txt into DIR (refused when one of\n"
      "                                them is an input file)\n"
      "  --help                        this text\n"
      "\n"
      "exit status: 0 ok, 1 evaluation failed (unreadable file, no overlap), 2 bad usage\n");
}

int badUsage(const std::string& what) {
  std::fprintf(stderr, "canopy_evaluate: %s\n(run with --help for usage)\n", what.c_str());
  return 2;
}

// The files writeReport puts into --out DIR.
constexpr const char* kReportFiles[] = {"summary.json", "errors.csv", "trajectory_top.svg",
                                        "error_over_time.svg", "aligned_estimate.txt"};

// Whether writing the report into `out_dir` would overwrite `input`.
bool reportOverwrites(const std::string& out_dir, const std::string& input) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path in = fs::weakly_canonical(fs::absolute(input, ec), ec);
  for (const char* name : kReportFiles) {
    if (fs::weakly_canonical(fs::absolute(fs::path(out_dir) / name, ec), ec) == in) return true;
  }
  return false;
}

// Prints the dropped repeated timestamps of a read, if any.
void warnDuplicates(const char* what, const std::string& path, const eval::ReadInfo& info) {
  if (info.dropped_duplicates == 0) return;
  std::fprintf(stderr,
               "canopy_evaluate: warning: %s %s: %zu repeated timestamps dropped (first at "
               "line %d)\n",
               what, path.c_str(), info.dropped_duplicates, info.first_duplicate_line);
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
    if (arg == "--strict-timestamps") {
      read_options.drop_duplicate_timestamps = false;
      continue;
    }
    if (i + 1 >= argc)
      return badUsage(arg == "--groundtruth" || arg == "--estimate" || arg == "--align" ||
                              arg == "--out" || arg == "--align-frames" || arg == "--max-dt-ms" ||
                              arg == "--offset-ms" || arg == "--rpe-lengths"
                          ? "option " + arg + " needs a value"
                          : "unknown option '" + arg + "'");
    const std::string value = argv[++i];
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
      const Expected<std::int64_t> n =
          canopy::parseInteger(value, arg, -1, std::numeric_limits<int>::max());
      if (!n.isOk() || *n == 0) {
        return badUsage(n.isOk() ? "--align-frames: -1 (all) or a positive count, not 0"
                                 : n.status().message());
      }
      options.align_frames = static_cast<int>(*n);
    } else if (arg == "--max-dt-ms") {
      // Bounded so that the tolerance in ns fits an int64 with room: 1e9 ms is 11.6 days.
      const Expected<double> ms = canopy::parseDouble(value, arg, 0.0, 1e9);
      if (!ms.isOk()) return badUsage(ms.status().message());
      options.association.max_dt_ns = static_cast<std::int64_t>(*ms * 1e6);
    } else if (arg == "--offset-ms") {
      const Expected<double> ms = canopy::parseDouble(value, arg, -1e9, 1e9);
      if (!ms.isOk()) return badUsage(ms.status().message());
      options.association.estimate_offset_ns = static_cast<std::int64_t>(*ms * 1e6);
    } else if (arg == "--rpe-lengths") {
      std::stringstream ss(value);
      std::string item;
      while (std::getline(ss, item, ',')) {
        const Expected<double> m = canopy::parseDouble(item, arg, 1e-6);
        if (!m.isOk()) return badUsage(m.status().message() + " (lengths in m, > 0)");
        options.rpe.lengths_m.push_back(*m);
      }
    } else {
      return badUsage("unknown option '" + arg + "'");
    }
  }
  if (gt_path.empty() || est_path.empty()) {
    return badUsage("both --groundtruth FILE and --estimate FILE are required");
  }

  if (!out_dir.empty() &&
      (reportOverwrites(out_dir, gt_path) || reportOverwrites(out_dir, est_path))) {
    return badUsage("--out " + out_dir + " would overwrite an input file (" + gt_path + " or " +
                    est_path + ")");
  }
  eval::ReadInfo gt_info, est_info;
  const Expected<eval::Trajectory> gt = eval::readTrajectory(gt_path, read_options, &gt_info);
  if (!gt.isOk()) {
    std::fprintf(stderr, "canopy_evaluate: ground truth: %s\n", gt.status().toString().c_str());
    return 1;
  }
  warnDuplicates("ground truth", gt_path, gt_info);
  const Expected<eval::Trajectory> est = eval::readTrajectory(est_path, read_options, &est_info);
  if (!est.isOk()) {
    std::fprintf(stderr, "canopy_evaluate: estimate: %s\n", est.status().toString().c_str());
    return 1;
  }
  warnDuplicates("estimate", est_path, est_info);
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
