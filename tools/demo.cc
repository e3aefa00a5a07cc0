// canopy_demo: the main job of `./toolchains/canopy demo` until the VIO pipeline exists.
// Generates a 3D pose graph with known ground truth (no external data needed), writes it as
// g2o, reads it back, solves it with the batch Levenberg-Marquardt solver and prints
// iterations, errors, time and the accuracy against the truth.
//
//   canopy_demo [--rings N] [--poses-per-ring N] [--seed N] [--out FILE.g2o]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "core/batch/batch_solver.h"
#include "datasets/g2o/g2o_reader.h"
#include "datasets/synthetic/sphere_pose_graph.h"

namespace {

using namespace canopy;

double positionRmse(const Values& values, const std::vector<Pose3>& truth) {
  double sum = 0.0;
  for (std::size_t k = 0; k < truth.size(); ++k) {
    sum += (values.at<Pose3>(X(k)).translation() - truth[k].translation()).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(truth.size()));
}

int usage(const char* argv0) {
  std::fprintf(stderr, "usage: %s [--rings N] [--poses-per-ring N] [--seed N] [--out FILE.g2o]\n",
               argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  SpherePoseGraphOptions gen;
  std::string out = (std::filesystem::temp_directory_path() / "canopy_demo_sphere.g2o").string();
  for (int a = 1; a < argc; ++a) {
    const bool has_value = a + 1 < argc;
    if (std::strcmp(argv[a], "--rings") == 0 && has_value) {
      gen.rings = std::atoi(argv[++a]);
    } else if (std::strcmp(argv[a], "--poses-per-ring") == 0 && has_value) {
      gen.poses_per_ring = std::atoi(argv[++a]);
    } else if (std::strcmp(argv[a], "--seed") == 0 && has_value) {
      gen.seed = static_cast<std::uint32_t>(std::atoi(argv[++a]));
    } else if (std::strcmp(argv[a], "--out") == 0 && has_value) {
      out = argv[++a];
    } else {
      return usage(argv[0]);
    }
  }
  if (gen.rings < 2 || gen.poses_per_ring < 3) {
    std::fprintf(stderr, "need at least 2 rings of 3 poses\n");
    return 2;
  }

  std::printf("Canopy demo: batch Levenberg-Marquardt on a generated 3D pose graph\n");
  const SpherePoseGraph sphere = makeSpherePoseGraph(gen);
  if (Status st = writeG2o3d(sphere.graph, out); !st.isOk()) {
    std::fprintf(stderr, "%s\n", st.toString().c_str());
    return 1;
  }
  Expected<PoseGraph3d> loaded = readG2o3d(out);
  if (!loaded.isOk()) {
    std::fprintf(stderr, "%s\n", loaded.status().toString().c_str());
    return 1;
  }
  FactorGraph graph;
  Values values;
  if (Status st = buildPoseGraphProblem(*loaded, PoseGraphBuildOptions(), &graph, &values);
      !st.isOk()) {
    std::fprintf(stderr, "%s\n", st.toString().c_str());
    return 1;
  }
  std::printf(
      "  graph     %zu poses, %zu edges (sphere of %d rings), written to and read from %s\n",
      loaded->vertices.size(), loaded->edges.size(), gen.rings, out.c_str());
  const double rmse_before = positionRmse(values, sphere.truth);

  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  if (!s.status.isOk()) {
    std::fprintf(stderr, "solver failed: %s\n", s.status.toString().c_str());
    return 1;
  }
  std::printf("  solver    Levenberg-Marquardt, CHOLMOD supernodal, COLAMD ordering\n");
  std::printf("  iterations %d (%d linear solves), %s\n", s.iterations, s.linear_solves,
              toString(s.termination));
  std::printf("  error     initial %.6g, final %.10g\n", s.initial_error, s.final_error);
  std::printf("  time      %.3f s (linearize %.3f s, factorize+solve %.3f s)\n", s.seconds,
              s.seconds_linearize, s.seconds_factorize);
  std::printf("  accuracy  position RMSE vs truth: %.3f m initial, %.3f m solved\n", rmse_before,
              positionRmse(values, sphere.truth));
  return 0;
}
