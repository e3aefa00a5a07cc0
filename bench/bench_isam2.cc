// canopy_bench_isam2: iSAM2 on 3D pose graphs processed edge by edge, as in the iSAM2 paper
// (Kaess et al. 2012, §7). Prints one JSON object per line and per dataset, and writes a CSV
// with one row per update (--csv-dir, default the working directory):
//   total and per-update seconds (median, p99, max), cliques re-eliminated per update and
//   the fitted c of "affected cliques ≈ c·√N", the final error against batch LM on the full
//   graph, and the ratio of iSAM2's total time to re-solving with batch LM every 100 updates.
// Datasets: sphere2500 from CANOPY_DATA_DIR (or --data DIR) and a synthetic 10k-pose lattice
// walk with local loop closures (no data needed).
//
//   canopy_bench_isam2 [--data DIR] [--csv-dir DIR] [--poses N] [--no-batch]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/batch/batch_solver.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/isam2/isam2.h"
#include "datasets/g2o/g2o_reader.h"
#include "datasets/synthetic/lattice_pose_graph.h"

namespace {

using namespace canopy;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

NoiseModel edgeNoise(const PoseGraph3d::Edge& e) {
  return NoiseModel::fromInformation(e.information).value();
}

void run(const std::string& name, const PoseGraph3d& pg, const std::string& csv_dir,
         bool with_batch) {
  Isam2Options options;  // GTSAM's defaults: threshold 0.1, skip 10, wildfire 0.001
  Isam2 isam(options);
  std::unordered_map<std::uint64_t, Pose3> given;
  for (const auto& v : pg.vertices) given[v.id] = v.pose;
  FactorGraph reference;  // the same factors, for the batch comparisons
  Values reference_initial;

  const std::uint64_t first = pg.vertices.empty() ? pg.edges.front().i : pg.vertices.front().id;
  const NoiseModel prior_noise = NoiseModel::isotropic(6, 1e-3).value();
  std::vector<double> seconds;
  std::vector<int> affected;
  std::vector<std::size_t> poses_at;
  std::ofstream csv(csv_dir + "/isam2_" + name + ".csv");
  csv << "update,poses,cliques_reeliminated,variables_reeliminated,variables_relinearized,cliques,"
         "seconds\n";
  double batch_seconds = 0.0;
  std::size_t poses = 0;
  auto step = [&](FactorGraph&& g, const Values& v) {
    const auto t0 = Clock::now();
    const Isam2Result r = isam.update(std::move(g), v);
    const double dt = secondsSince(t0);
    if (!r.status.isOk()) {
      std::fprintf(stderr, "%s: update %zu failed: %s\n", name.c_str(), seconds.size(),
                   r.status.toString().c_str());
      std::exit(1);
    }
    poses += v.size();
    seconds.push_back(dt);
    affected.push_back(r.cliques_reeliminated);
    poses_at.push_back(poses);
    csv << seconds.size() - 1 << ',' << poses << ',' << r.cliques_reeliminated << ','
        << r.variables_reeliminated << ',' << r.variables_relinearized << ',' << r.cliques << ','
        << dt << '\n';
  };
  {
    FactorGraph g;
    g.emplace<PriorFactor<Pose3>>(X(first), given.at(first), prior_noise);
    reference.emplace<PriorFactor<Pose3>>(X(first), given.at(first), prior_noise);
    Values v;
    (void)v.insert(X(first), given.at(first));
    reference_initial.insertOrAssign(X(first), given.at(first));
    step(std::move(g), v);
  }
  std::unordered_map<std::uint64_t, bool> known = {{first, true}};
  for (std::size_t e = 0; e < pg.edges.size(); ++e) {
    const auto& edge = pg.edges[e];
    FactorGraph g;
    g.emplace<BetweenFactor<Pose3>>(X(edge.i), X(edge.j), edge.T_i_j, edgeNoise(edge));
    reference.emplace<BetweenFactor<Pose3>>(X(edge.i), X(edge.j), edge.T_i_j, edgeNoise(edge));
    Values v;
    // A new vertex starts at the composition of the edge with the current estimate.
    for (const bool is_j : {false, true}) {
      const std::uint64_t id = is_j ? edge.j : edge.i;
      if (known[id]) continue;
      Value other;
      (void)isam.calculateEstimate(X(is_j ? edge.i : edge.j), &other);
      const Pose3& o = std::get<Pose3>(other);
      const Pose3 p = is_j ? o * edge.T_i_j : o * edge.T_i_j.inverse();
      (void)v.insert(X(id), p);
      reference_initial.insertOrAssign(X(id), p);
      known[id] = true;
    }
    step(std::move(g), v);
    if (with_batch && (e + 1) % 100 == 0) {
      Values values = reference_initial;
      batch_seconds += optimizeBatch(reference, BatchOptions(), &values).seconds;
    }
  }
  double total = 0.0;
  for (double s : seconds) total += s;
  // Least-squares fit of affected ≈ c·√N.
  double num = 0.0, den = 0.0;
  for (std::size_t u = 0; u < affected.size(); ++u) {
    num += affected[u] * std::sqrt(static_cast<double>(poses_at[u]));
    den += static_cast<double>(poses_at[u]);
  }
  double final_error = 0.0;
  (void)reference.error(isam.calculateBestEstimate(), &final_error);
  Values batch_values = reference_initial;
  const BatchSummary batch = optimizeBatch(reference, BatchOptions(), &batch_values);
  const BayesTreeStats stats = isam.bayesTree().stats();
  std::vector<double> affected_d(affected.begin(), affected.end());
  std::printf(
      "{\"bench\":\"isam2\",\"dataset\":\"%s\",\"poses\":%zu,\"edges\":%zu,\"updates\":%zu,"
      "\"total_seconds\":%.4f,\"median_update_seconds\":%.6f,\"p99_update_seconds\":%.6f,"
      "\"max_update_seconds\":%.6f,\"median_affected_cliques\":%.1f,\"mean_affected_cliques\":%.2f,"
      "\"c_sqrt_n\":%.3f,\"final_error\":%.6f,\"batch_lm_error\":%.6f,\"error_ratio\":%.6f,"
      "\"batch_every_100_seconds\":%.3f,\"ratio_vs_batch_every_100\":%.4f,\"cliques\":%d,"
      "\"max_clique_dim\":%d,\"tree_height\":%d}\n",
      name.c_str(), poses, pg.edges.size(), seconds.size(), total, percentile(seconds, 0.5),
      percentile(seconds, 0.99), percentile(seconds, 1.0), percentile(affected_d, 0.5),
      std::accumulate(affected_d.begin(), affected_d.end(), 0.0) / affected_d.size(), num / den,
      final_error, batch.final_error, final_error / batch.final_error, batch_seconds,
      with_batch && batch_seconds > 0 ? total / batch_seconds : 0.0, stats.cliques,
      stats.max_clique_dim, stats.height);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = CANOPY_DATA_DIR;
  std::string csv_dir = ".";
  int lattice_poses = 10000;
  bool with_batch = true;
  for (int a = 1; a < argc; ++a) {
    if (std::strcmp(argv[a], "--data") == 0 && a + 1 < argc) {
      data = argv[++a];
    } else if (std::strcmp(argv[a], "--csv-dir") == 0 && a + 1 < argc) {
      csv_dir = argv[++a];
    } else if (std::strcmp(argv[a], "--poses") == 0 && a + 1 < argc) {
      lattice_poses = std::max(10, std::atoi(argv[++a]));
    } else if (std::strcmp(argv[a], "--no-batch") == 0) {
      with_batch = false;
    } else {
      std::fprintf(stderr, "usage: %s [--data DIR] [--csv-dir DIR] [--poses N] [--no-batch]\n",
                   argv[0]);
      return 2;
    }
  }
  const std::string sphere = data + "/sesync_pose_graphs/sphere2500.g2o";
  if (std::filesystem::exists(sphere)) {
    Expected<PoseGraph3d> pg = readG2o3d(sphere);
    if (!pg.isOk()) {
      std::fprintf(stderr, "%s\n", pg.status().toString().c_str());
      return 1;
    }
    run("sphere2500", *pg, csv_dir, with_batch);
  } else {
    std::fprintf(stderr, "skipping %s: not found (set --data or CANOPY_DATA_DIR)\n",
                 sphere.c_str());
  }
  LatticePoseGraphOptions lattice;
  lattice.poses = lattice_poses;
  run("lattice" + std::to_string(lattice_poses), makeLatticePoseGraph(lattice).graph, csv_dir,
      with_batch);
  return 0;
}
