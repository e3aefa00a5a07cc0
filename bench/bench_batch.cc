// canopy_bench_batch: batch Levenberg-Marquardt on standard 3D pose-graph benchmarks.
// Prints one JSON object per line and per dataset:
//   {"bench":"batch_lm","dataset":...,"poses":...,"edges":...,"iterations":...,
//    "initial_error":...,"final_error":...,"seconds":...}
// `seconds` is the median wall time over --repeat runs (default 5), each from the same
// initial values, and `cpu_seconds` the median process CPU time of a run (on a shared host
// the steadier of the two);
// the information matrices are the files' own (g2o order translation, rotation) and the
// error is ½·Σ‖r‖²_Σ. Datasets come from CANOPY_DATA_DIR (or --data DIR); a synthetic sphere
// that needs no data is always run.
//
//   canopy_bench_batch [--data DIR] [--repeat N]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <string>
#include <vector>

#include "core/batch/batch_solver.h"
#include "core/common/parse_number.h"
#include "datasets/g2o/g2o_reader.h"
#include "datasets/synthetic/sphere_pose_graph.h"

namespace {

using namespace canopy;

void run(const std::string& name, const PoseGraph3d& pg, int repeat) {
  FactorGraph graph;
  Values initial;
  if (Status st = buildPoseGraphProblem(pg, PoseGraphBuildOptions(), &graph, &initial);
      !st.isOk()) {
    std::printf("{\"bench\":\"batch_lm\",\"dataset\":\"%s\",\"error\":\"%s\"}\n", name.c_str(),
                st.toString().c_str());
    return;
  }
  std::vector<double> seconds, cpu_seconds;
  BatchSummary s;
  for (int r = 0; r < repeat; ++r) {
    Values values = initial;
    const std::clock_t c0 = std::clock();
    s = optimizeBatch(graph, BatchOptions(), &values);
    cpu_seconds.push_back(static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC);
    seconds.push_back(s.seconds);
  }
  std::sort(seconds.begin(), seconds.end());
  std::sort(cpu_seconds.begin(), cpu_seconds.end());
  std::printf(
      "{\"bench\":\"batch_lm\",\"dataset\":\"%s\",\"poses\":%zu,\"edges\":%zu,\"iterations\":%d,"
      "\"linear_solves\":%d,\"initial_error\":%.10g,\"final_error\":%.10g,\"gradient_max\":%.3g,"
      "\"converged\":%s,\"seconds\":%.6f,\"seconds_min\":%.6f,\"seconds_linearize\":%.6f,"
      "\"seconds_factorize\":%.6f,\"cpu_seconds\":%.6f,\"symbolic_analyses\":%d,"
      "\"factor_nonzeros\":%.0f,\"repeat\":%d}\n",
      name.c_str(), pg.vertices.size(), pg.edges.size(), s.iterations, s.linear_solves,
      s.initial_error, s.final_error, s.final_gradient_max, s.converged() ? "true" : "false",
      seconds[seconds.size() / 2], seconds.front(), s.seconds_linearize, s.seconds_factorize,
      cpu_seconds[cpu_seconds.size() / 2], s.symbolic_analyses, s.factor_nonzeros, repeat);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = CANOPY_DATA_DIR;
  int repeat = 5;
  for (int a = 1; a < argc; ++a) {
    if (std::strcmp(argv[a], "--data") == 0 && a + 1 < argc) {
      data = argv[++a];
    } else if (std::strcmp(argv[a], "--repeat") == 0 && a + 1 < argc) {
      const Expected<std::int64_t> n = parseInteger(argv[++a], "--repeat", 1, 1000000);
      if (!n.isOk()) {
        std::fprintf(stderr, "%s\n", n.status().message().c_str());
        return 2;
      }
      repeat = static_cast<int>(*n);
    } else {
      std::fprintf(stderr,
                   "unknown option or missing value: '%s'\nusage: %s [--data DIR] [--repeat N]\n",
                   argv[a], argv[0]);
      return 2;
    }
  }
  for (const char* file :
       {"sesync_pose_graphs/sphere2500.g2o", "sesync_pose_graphs/smallGrid3D.g2o",
        "gtsam_examples_data/pose3example.txt"}) {
    const std::string path = data + "/" + file;
    if (!std::filesystem::exists(path)) {
      std::fprintf(stderr, "skipping %s: not found (set --data or CANOPY_DATA_DIR)\n",
                   path.c_str());
      continue;
    }
    Expected<PoseGraph3d> pg = readG2o3d(path);
    if (!pg.isOk()) {
      std::fprintf(stderr, "%s\n", pg.status().toString().c_str());
      return 1;
    }
    run(std::filesystem::path(file).stem().string(), *pg, repeat);
  }
  run("synthetic_sphere2500", makeSpherePoseGraph(SpherePoseGraphOptions()).graph, repeat);
  return 0;
}
