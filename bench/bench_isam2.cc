// canopy_bench_isam2: iSAM2 on 3D pose graphs, fed in one of two protocols.
//   edge: one update per edge, in the file's order (the iSAM2 paper, Kaess et al. 2012, §7).
//         sphere2500.g2o lists all odometry first and the loop closures after it, so in this
//         protocol every loop closure lands on the full chain.
//   pose: one update per new pose, holding every edge whose newer end it is (its odometry
//         and its loop closures to earlier poses) and its initial value, as GTSAM's own
//         timing/timeIncremental.cpp feeds ISAM2. Poses come in increasing id.
// Either way a new pose starts at the composition of the edge that reaches it with the
// current estimate of the pose at the edge's other end (the odometry, under `pose`).
//
// Prints one JSON object per line, per dataset and per protocol ("protocol" field): total and
// per-update seconds (median, p99, max), the seconds of each iSAM2 phase summed over the run,
// cliques re-eliminated per update and the fitted c of "affected cliques ≈ c·√N", cliques
// solved by the back-substitution per update (how much the wildfire prunes), the final
// error against batch LM on the graph fed, and, for context, the cumulative time of one
// batch LM solve (optimizeBatch) of the graph so far after every N updates (N edges under
// `edge`, N poses under `pose`; --batch-every, default 100), from the initial
// values fed to iSAM2, with the ratio of iSAM2's total to it. Writes a CSV with one row per
// update to DIR/isam2_<dataset>_<protocol>.csv.
// Datasets: sphere2500 from CANOPY_DATA_DIR (or --data DIR) and a synthetic lattice walk
// with local loop closures (no data needed).
//
//   canopy_bench_isam2 [--data DIR] [--csv-dir DIR] [--poses N] [--protocol edge|pose|both]
//                      [--batch-every N] [--dataset sphere2500|lattice|all] [--max-poses N]
// --poses: lattice size (default 10000). --batch-every 0: no batch solves along the way.
// --max-poses N: feed only the edges among the first N poses to arrive (to profile a prefix).
// Exit status 1 when a run failed (its line then holds "error"), 2 on a bad option.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <string>
#include <unordered_set>
#include <variant>
#include <vector>

#include "core/batch/batch_solver.h"
#include "core/common/parse_number.h"
#include "core/common/timing.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/isam2/isam2.h"
#include "datasets/g2o/g2o_reader.h"
#include "datasets/synthetic/lattice_pose_graph.h"

namespace {

using namespace canopy;
using Clock = std::chrono::steady_clock;

enum class Protocol { kEdge, kPose };

const char* protocolName(Protocol p) { return p == Protocol::kEdge ? "edge" : "pose"; }

struct BenchOptions {
  std::string data = CANOPY_DATA_DIR;
  std::string csv_dir = ".";
  std::string dataset = "all";  // sphere2500, lattice or all
  int lattice_poses = 10000;
  std::vector<Protocol> protocols = {Protocol::kEdge, Protocol::kPose};
  int batch_every = 100;      // updates between batch solves; 0: none
  std::size_t max_poses = 0;  // 0: the whole graph
};

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * (v.size() - 1) + 0.5));
  return v[i];
}

// The edges of one iSAM2 update, as indices into PoseGraph3d::edges.
using Step = std::vector<std::size_t>;

std::vector<Step> edgeSteps(const PoseGraph3d& pg) {
  std::vector<Step> steps(pg.edges.size());
  for (std::size_t e = 0; e < pg.edges.size(); ++e) steps[e] = {e};
  return steps;
}

// One step per newer end, in increasing id; inside a step the edge from the nearest earlier
// pose (the odometry) comes first, so that it is the one that initializes the new pose.
std::vector<Step> poseSteps(const PoseGraph3d& pg) {
  std::map<std::uint64_t, Step> by_newer;
  for (std::size_t e = 0; e < pg.edges.size(); ++e) {
    by_newer[std::max(pg.edges[e].i, pg.edges[e].j)].push_back(e);
  }
  std::vector<Step> steps;
  steps.reserve(by_newer.size());
  auto older = [&](std::size_t e) { return std::min(pg.edges[e].i, pg.edges[e].j); };
  for (auto& [newer, step] : by_newer) {
    std::stable_sort(step.begin(), step.end(),
                     [&](std::size_t a, std::size_t b) { return older(a) > older(b); });
    steps.push_back(std::move(step));
  }
  return steps;
}

std::vector<Step> stepsFor(Protocol protocol, const PoseGraph3d& pg) {
  return protocol == Protocol::kEdge ? edgeSteps(pg) : poseSteps(pg);
}

// One CSV row: what one update did and how long it took.
struct UpdateRow {
  std::size_t poses = 0;  // in the solver after the update
  std::size_t edges = 0;  // in this update
  int cliques_reeliminated = 0;
  int cliques_solved = 0;  // by the (wildfire) back-substitution
  int variables_reeliminated = 0;
  int variables_relinearized = 0;
  int cliques = 0;
  double seconds = 0.0;  // wall time of Isam2::update
  double seconds_relinearize = 0.0;
  double seconds_ordering = 0.0;
  double seconds_eliminate = 0.0;
  double seconds_backsubstitute = 0.0;
};

void writeCsvHeader(std::ostream& csv) {
  csv << "update,poses,cliques_reeliminated,variables_reeliminated,variables_relinearized,cliques,"
         "seconds,edges,seconds_relinearize,seconds_ordering,seconds_eliminate,"
         "seconds_backsubstitute,cliques_solved\n";
}

void writeCsvRow(std::size_t update, const UpdateRow& r, std::ostream& csv) {
  csv << update << ',' << r.poses << ',' << r.cliques_reeliminated << ','
      << r.variables_reeliminated << ',' << r.variables_relinearized << ',' << r.cliques << ','
      << r.seconds << ',' << r.edges << ',' << r.seconds_relinearize << ',' << r.seconds_ordering
      << ',' << r.seconds_eliminate << ',' << r.seconds_backsubstitute << ',' << r.cliques_solved
      << '\n';
}

// One incremental run: the solver, the poses it has a value for, and the same factors and
// initial values kept aside for the batch solves.
struct RunState {
  explicit RunState(const Isam2Options& options) : isam(options) {}
  Isam2 isam;
  std::unordered_set<std::uint64_t> known;
  FactorGraph reference;
  Values reference_initial;
  std::vector<UpdateRow> rows;
  std::size_t poses = 0;
  std::size_t edges = 0;
  int batch_solves = 0;
  double batch_seconds = 0.0;
};

// The current estimate of pose `id`: from the values of the update being built, else iSAM2's.
Status currentPose(const RunState& run, const Values& fresh, std::uint64_t id, Pose3* out) {
  if (const Pose3* p = fresh.find<Pose3>(X(id))) {
    *out = *p;
    return Status::ok();
  }
  Value value;
  CANOPY_RETURN_IF_ERROR(run.isam.calculateEstimate(X(id), &value));
  const Pose3* p = std::get_if<Pose3>(&value);
  if (p == nullptr) return Status(StatusCode::kWrongType, "x" + std::to_string(id) + " not a pose");
  *out = *p;
  return Status::ok();
}

// Initial values for the poses that the step's edges reach first. An edge whose ends are
// both unknown waits for another edge of the step to reach one of them.
Status initialValues(const PoseGraph3d& pg, const Step& step, RunState* run, Values* values) {
  std::vector<std::size_t> pending = step;
  while (!pending.empty()) {
    std::vector<std::size_t> waiting;
    for (std::size_t e : pending) {
      const PoseGraph3d::Edge& edge = pg.edges[e];
      const bool has_i = run->known.count(edge.i) != 0;
      const bool has_j = run->known.count(edge.j) != 0;
      if (has_i && has_j) continue;
      if (!has_i && !has_j) {
        waiting.push_back(e);
        continue;
      }
      Pose3 other;
      CANOPY_RETURN_IF_ERROR(currentPose(*run, *values, has_i ? edge.i : edge.j, &other));
      const std::uint64_t id = has_i ? edge.j : edge.i;
      const Pose3 pose = has_i ? other * edge.T_i_j : other * edge.T_i_j.inverse();
      CANOPY_RETURN_IF_ERROR(values->insert(X(id), pose));
      run->reference_initial.insertOrAssign(X(id), pose);
      run->known.insert(id);
    }
    if (waiting.size() == pending.size()) {
      const PoseGraph3d::Edge& edge = pg.edges[waiting.front()];
      return Status(StatusCode::kFailedPrecondition,
                    "edge " + std::to_string(edge.i) + "-" + std::to_string(edge.j) +
                        " reaches no pose known at its update");
    }
    pending = std::move(waiting);
  }
  return Status::ok();
}

// Runs and times one Isam2 update, and records its row.
Status timedUpdate(FactorGraph&& graph, const Values& values, std::size_t edges, RunState* run,
                   std::ostream& csv) {
  const auto t0 = Clock::now();
  const Isam2Result r = run->isam.update(std::move(graph), values);
  const double seconds = secondsSince(t0);
  if (!r.status.isOk()) {
    return Status(r.status.code(),
                  "update " + std::to_string(run->rows.size()) + ": " + r.status.message());
  }
  run->poses += values.size();
  run->edges += edges;
  UpdateRow row;
  row.poses = run->poses;
  row.edges = edges;
  row.cliques_reeliminated = r.cliques_reeliminated;
  row.cliques_solved = r.cliques_solved;
  row.variables_reeliminated = r.variables_reeliminated;
  row.variables_relinearized = r.variables_relinearized;
  row.cliques = r.cliques;
  row.seconds = seconds;
  row.seconds_relinearize = r.seconds_relinearize;
  row.seconds_ordering = r.seconds_ordering;
  row.seconds_eliminate = r.seconds_eliminate;
  row.seconds_backsubstitute = r.seconds_backsubstitute;
  writeCsvRow(run->rows.size(), row, csv);
  run->rows.push_back(row);
  return Status::ok();
}

// The first update: the pose of `id` (its vertex, else the identity) and a tight prior on it,
// which fixes the gauge.
Status feedPrior(const PoseGraph3d& pg, std::uint64_t id, RunState* run, std::ostream& csv) {
  Pose3 pose;
  for (const PoseGraph3d::Vertex& v : pg.vertices) {
    if (v.id == id) pose = v.pose;
  }
  Expected<NoiseModel> noise = NoiseModel::isotropic(6, 1e-3);
  if (!noise.isOk()) return noise.status();
  FactorGraph graph;
  graph.emplace<PriorFactor<Pose3>>(X(id), pose, *noise);
  run->reference.emplace<PriorFactor<Pose3>>(X(id), pose, *noise);
  Values values;
  CANOPY_RETURN_IF_ERROR(values.insert(X(id), pose));
  run->reference_initial.insertOrAssign(X(id), pose);
  run->known.insert(id);
  return timedUpdate(std::move(graph), values, 0, run, csv);
}

Status feedStep(const PoseGraph3d& pg, const std::vector<NoiseModel>& noise, const Step& step,
                RunState* run, std::ostream& csv) {
  Values values;
  CANOPY_RETURN_IF_ERROR(initialValues(pg, step, run, &values));
  FactorGraph graph;
  for (std::size_t e : step) {
    const PoseGraph3d::Edge& edge = pg.edges[e];
    graph.emplace<BetweenFactor<Pose3>>(X(edge.i), X(edge.j), edge.T_i_j, noise[e]);
    run->reference.emplace<BetweenFactor<Pose3>>(X(edge.i), X(edge.j), edge.T_i_j, noise[e]);
  }
  return timedUpdate(std::move(graph), values, step.size(), run, csv);
}

// One batch LM solve of the graph fed so far, from the initial values fed to iSAM2.
Status batchSolve(const RunState& run, BatchSummary* summary) {
  Values values = run.reference_initial;
  *summary = optimizeBatch(run.reference, BatchOptions(), &values);
  return summary->status;
}

Status edgeNoiseModels(const PoseGraph3d& pg, std::vector<NoiseModel>* noise) {
  noise->clear();
  noise->reserve(pg.edges.size());
  for (const PoseGraph3d::Edge& edge : pg.edges) {
    Expected<NoiseModel> n = NoiseModel::fromInformation(edge.information);
    if (!n.isOk()) {
      return Status(n.status().code(), "edge " + std::to_string(edge.i) + "-" +
                                           std::to_string(edge.j) + ": " + n.status().message());
    }
    noise->push_back(*n);
  }
  return Status::ok();
}

std::uint64_t firstPose(const PoseGraph3d& pg) {
  return pg.vertices.empty() ? pg.edges.front().i : pg.vertices.front().id;
}

// True when the step reaches a pose the solver has no value for yet.
bool addsPose(const PoseGraph3d& pg, const Step& step, const RunState& run) {
  for (std::size_t e : step) {
    if (run.known.count(pg.edges[e].i) == 0 || run.known.count(pg.edges[e].j) == 0) return true;
  }
  return false;
}

// Feeds the graph to a fresh Isam2 in `protocol`, with the batch solves along the way. With
// max_poses, a step that would bring in a pose beyond the first max_poses is left out, and so
// is every later edge on that pose.
Status feedGraph(const PoseGraph3d& pg, Protocol protocol, const BenchOptions& options,
                 RunState* run, std::ostream& csv) {
  std::vector<NoiseModel> noise;
  CANOPY_RETURN_IF_ERROR(edgeNoiseModels(pg, &noise));
  CANOPY_RETURN_IF_ERROR(feedPrior(pg, firstPose(pg), run, csv));
  int fed = 0;
  for (const Step& step : stepsFor(protocol, pg)) {
    const bool full = options.max_poses > 0 && run->poses >= options.max_poses;
    if (full && addsPose(pg, step, *run)) continue;
    CANOPY_RETURN_IF_ERROR(feedStep(pg, noise, step, run, csv));
    if (options.batch_every > 0 && ++fed % options.batch_every == 0) {
      BatchSummary batch;
      CANOPY_RETURN_IF_ERROR(batchSolve(*run, &batch));
      run->batch_seconds += batch.seconds;
      ++run->batch_solves;
    }
  }
  return Status::ok();
}

// Least-squares fit of "cliques re-eliminated ≈ c·√N" over the updates.
double fitSqrtN(const std::vector<UpdateRow>& rows) {
  double num = 0.0, den = 0.0;
  for (const UpdateRow& r : rows) {
    num += r.cliques_reeliminated * std::sqrt(static_cast<double>(r.poses));
    den += static_cast<double>(r.poses);
  }
  return den > 0.0 ? num / den : 0.0;
}

template <class Field>
std::vector<double> column(const std::vector<UpdateRow>& rows, Field field) {
  std::vector<double> out;
  out.reserve(rows.size());
  for (const UpdateRow& r : rows) out.push_back(static_cast<double>(r.*field));
  return out;
}

double sum(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0); }

void printSummary(const std::string& name, Protocol protocol, const BenchOptions& options,
                  const RunState& run, double final_error, const BatchSummary& batch) {
  const std::vector<double> seconds = column(run.rows, &UpdateRow::seconds);
  const std::vector<double> affected = column(run.rows, &UpdateRow::cliques_reeliminated);
  const double total = sum(seconds);
  const BayesTreeStats stats = run.isam.bayesTree().stats();
  std::printf(
      "{\"bench\":\"isam2\",\"dataset\":\"%s\",\"protocol\":\"%s\",\"poses\":%zu,\"edges\":%zu,"
      "\"updates\":%zu,\"total_seconds\":%.4f,\"median_update_seconds\":%.6f,"
      "\"p99_update_seconds\":%.6f,\"max_update_seconds\":%.6f,\"relinearize_seconds\":%.4f,"
      "\"ordering_seconds\":%.4f,\"eliminate_seconds\":%.4f,\"backsubstitute_seconds\":%.4f,"
      "\"median_affected_cliques\":%.1f,\"mean_affected_cliques\":%.2f,\"mean_cliques_solved\":%.1f,"
      "\"c_sqrt_n\":%.3f,"
      "\"final_error\":%.6f,\"batch_lm_error\":%.6f,\"error_ratio\":%.6f,\"batch_every\":%d,"
      "\"batch_solves\":%d,\"batch_every_seconds\":%.3f,\"ratio_vs_batch_every\":%.4f,"
      "\"cliques\":%d,\"max_clique_dim\":%d,\"tree_height\":%d}\n",
      name.c_str(), protocolName(protocol), run.poses, run.edges, run.rows.size(), total,
      percentile(seconds, 0.5), percentile(seconds, 0.99), percentile(seconds, 1.0),
      sum(column(run.rows, &UpdateRow::seconds_relinearize)),
      sum(column(run.rows, &UpdateRow::seconds_ordering)),
      sum(column(run.rows, &UpdateRow::seconds_eliminate)),
      sum(column(run.rows, &UpdateRow::seconds_backsubstitute)), percentile(affected, 0.5),
      sum(affected) / affected.size(),
      sum(column(run.rows, &UpdateRow::cliques_solved)) / run.rows.size(), fitSqrtN(run.rows), final_error, batch.final_error,
      final_error / batch.final_error, options.batch_every, run.batch_solves, run.batch_seconds,
      run.batch_seconds > 0.0 ? total / run.batch_seconds : 0.0, stats.cliques,
      stats.max_clique_dim, stats.height);
  std::fflush(stdout);
}

void printError(const std::string& name, Protocol protocol, const Status& st) {
  std::printf("{\"bench\":\"isam2\",\"dataset\":\"%s\",\"protocol\":\"%s\",\"error\":\"%s\"}\n",
              name.c_str(), protocolName(protocol), st.toString().c_str());
  std::fflush(stdout);
}

// One dataset in one protocol: feed, compare with batch LM on what was fed, print.
Status runProtocol(const std::string& name, const PoseGraph3d& pg, Protocol protocol,
                   const BenchOptions& options) {
  if (pg.edges.empty()) return Status(StatusCode::kInvalidArgument, name + " has no edges");
  const std::string csv_path =
      options.csv_dir + "/isam2_" + name + "_" + protocolName(protocol) + ".csv";
  std::ofstream csv(csv_path);
  if (!csv) return Status(StatusCode::kIoError, "cannot write " + csv_path);
  writeCsvHeader(csv);
  RunState run{Isam2Options()};  // GTSAM's defaults: threshold 0.1, skip 10, wildfire 0.001
  CANOPY_RETURN_IF_ERROR(feedGraph(pg, protocol, options, &run, csv));
  double final_error = 0.0;
  CANOPY_RETURN_IF_ERROR(run.reference.error(run.isam.calculateBestEstimate(), &final_error));
  BatchSummary batch;
  CANOPY_RETURN_IF_ERROR(batchSolve(run, &batch));
  printSummary(name, protocol, options, run, final_error, batch);
  return Status::ok();
}

// Every requested protocol on one dataset; false when one of them failed.
bool runDataset(const std::string& name, const PoseGraph3d& pg, const BenchOptions& options) {
  bool ok = true;
  for (Protocol protocol : options.protocols) {
    const Status st = runProtocol(name, pg, protocol, options);
    if (!st.isOk()) {
      printError(name, protocol, st);
      ok = false;
    }
  }
  return ok;
}

bool parseProtocols(const char* arg, std::vector<Protocol>* protocols) {
  if (std::strcmp(arg, "edge") == 0) {
    *protocols = {Protocol::kEdge};
  } else if (std::strcmp(arg, "pose") == 0) {
    *protocols = {Protocol::kPose};
  } else if (std::strcmp(arg, "both") == 0) {
    *protocols = {Protocol::kEdge, Protocol::kPose};
  } else {
    return false;
  }
  return true;
}

// `val` as an int in [lo, 10^8] into *out; false after printing why not.
bool count(const char* opt, const char* val, int lo, int* out) {
  const Expected<std::int64_t> n = parseInteger(val, opt, lo, 100000000);
  if (!n.isOk()) {
    std::fprintf(stderr, "%s\n", n.status().message().c_str());
    return false;
  }
  *out = static_cast<int>(*n);
  return true;
}

bool parseArgs(int argc, char** argv, BenchOptions* o) {
  for (int a = 1; a < argc; ++a) {
    const char* opt = argv[a];
    const char* val = a + 1 < argc ? argv[a + 1] : nullptr;
    if (val == nullptr) {
      std::fprintf(stderr, "missing value after %s\n", opt);
      return false;
    }
    ++a;
    if (std::strcmp(opt, "--data") == 0) {
      o->data = val;
    } else if (std::strcmp(opt, "--csv-dir") == 0) {
      o->csv_dir = val;
    } else if (std::strcmp(opt, "--poses") == 0) {
      if (!count(opt, val, 10, &o->lattice_poses)) return false;
    } else if (std::strcmp(opt, "--protocol") == 0) {
      if (!parseProtocols(val, &o->protocols)) return false;
    } else if (std::strcmp(opt, "--batch-every") == 0) {
      if (!count(opt, val, 0, &o->batch_every)) return false;
    } else if (std::strcmp(opt, "--dataset") == 0) {
      o->dataset = val;
      if (o->dataset != "sphere2500" && o->dataset != "lattice" && o->dataset != "all") {
        return false;
      }
    } else if (std::strcmp(opt, "--max-poses") == 0) {
      int n = 0;
      if (!count(opt, val, 0, &n)) return false;
      o->max_poses = static_cast<std::size_t>(n);
    } else {
      std::fprintf(stderr, "unknown option '%s'\n", opt);
      return false;
    }
  }
  return true;
}

// sphere2500 from the data folder; false when it is there but cannot be read or run.
bool runSphere(const BenchOptions& options) {
  const std::string path = options.data + "/sesync_pose_graphs/sphere2500.g2o";
  if (!std::filesystem::exists(path)) {
    std::fprintf(stderr, "skipping %s: not found (set --data or CANOPY_DATA_DIR)\n",
                 path.c_str());
    return true;
  }
  Expected<PoseGraph3d> pg = readG2o3d(path);
  if (!pg.isOk()) {
    std::fprintf(stderr, "%s\n", pg.status().toString().c_str());
    return false;
  }
  return runDataset("sphere2500", *pg, options);
}

bool runLattice(const BenchOptions& options) {
  LatticePoseGraphOptions lattice;
  lattice.poses = options.lattice_poses;
  return runDataset("lattice" + std::to_string(lattice.poses), makeLatticePoseGraph(lattice).graph,
                    options);
}

}  // namespace

int main(int argc, char** argv) {
  BenchOptions options;
  if (!parseArgs(argc, argv, &options)) {
    std::fprintf(stderr,
                 "usage: %s [--data DIR] [--csv-dir DIR] [--poses N] [--protocol edge|pose|both] "
                 "[--batch-every N] [--dataset sphere2500|lattice|all] [--max-poses N]\n",
                 argv[0]);
    return 2;
  }
  bool ok = true;
  if (options.dataset != "lattice") ok = runSphere(options) && ok;
  if (options.dataset != "sphere2500") ok = runLattice(options) && ok;
  return ok ? 0 : 1;
}
