// Isam2 with a thread pool (Isam2Options::threads) gives bit-identical results for any
// thread count: on a pose graph whose Bayes tree has many independent subtrees (parallel
// clique elimination) fed pose by pose, and on the VIO-shaped fixed-lag stream (parallel
// linearization), every estimate after every update equals the single-threaded one exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <initializer_list>
#include <type_traits>
#include <variant>
#include <vector>

#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/isam2/isam2.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "datasets/synthetic/lattice_pose_graph.h"
#include "datasets/synthetic/vio_window_stream.h"

namespace canopy {
namespace {

// The number of keys whose estimates are not bit-identical (missing keys count too).
int differingKeys(const Values& a, const Values& b) {
  int n = a.size() == b.size() ? 0 : 1;
  for (const auto& [key, value] : a) {
    const Value* other = b.findValue(key);
    n += other != nullptr && identical(value, *other) ? 0 : 1;
  }
  return n;
}

std::vector<Values> latticeRun(int threads) {
  LatticePoseGraphOptions lo;
  lo.poses = 300;
  lo.extent = 3;
  const LatticePoseGraph lattice = makeLatticePoseGraph(lo);
  Isam2Options options;
  options.threads = threads;
  options.relinearize_skip = 1;
  Isam2 isam(options);
  std::vector<Values> estimates;
  const NoiseModel prior = NoiseModel::isotropic(6, 1e-3).value();
  std::size_t e = 0;
  for (const auto& v : lattice.graph.vertices) {
    FactorGraph graph;
    Values values;
    EXPECT_TRUE(values.insert(X(v.id), v.pose).isOk());
    if (v.id == 0) graph.emplace<PriorFactor<Pose3>>(X(0), v.pose, prior);
    // The pose's odometry and loop closures (edges come in the order a robot makes them).
    for (; e < lattice.graph.edges.size(); ++e) {
      const auto& edge = lattice.graph.edges[e];
      if (std::max(edge.i, edge.j) > v.id) break;
      graph.emplace<BetweenFactor<Pose3>>(X(edge.i), X(edge.j), edge.T_i_j,
                                          NoiseModel::fromInformation(edge.information).value());
    }
    const Isam2Result r = isam.update(std::move(graph), values);
    EXPECT_TRUE(r.status.isOk()) << r.status.toString();
    estimates.push_back(isam.calculateEstimate());
  }
  return estimates;
}

// Every estimate of run(threads) equals that of run(1), bit for bit (a second single-thread
// run included: the result must not depend on where memory was allocated either).
template <class Run>
void expectBitIdentical(Run run, std::initializer_list<int> thread_counts) {
  const std::vector<Values> one = run(1);
  for (int threads : thread_counts) {
    const std::vector<Values> many = run(threads);
    ASSERT_EQ(many.size(), one.size());
    for (std::size_t u = 0; u < one.size(); ++u) {
      ASSERT_EQ(differingKeys(one[u], many[u]), 0) << threads << " threads, update " << u;
    }
  }
}

TEST(Isam2Threads, PoseGraphIsBitIdenticalForAnyThreadCount) {
  expectBitIdentical(latticeRun, {1, 2, 4});
}

std::vector<Values> vioRun(int threads) {
  VioWindowStreamOptions so;
  so.lag_keyframes = 10;
  so.multi_pose_factors = 40;
  VioWindowStream stream(so);
  FixedLagSmootherOptions o;
  o.lag_ns = stream.lagNs();
  o.isam2.relinearize_threshold = 1e-3;
  o.isam2.relinearize_skip = 1;
  o.isam2.threads = threads;
  FixedLagSmoother smoother(o);
  std::vector<Values> estimates;
  for (int k = 0; k < 40; ++k) {
    VioWindowStep step = stream.next();
    const FixedLagResult r =
        smoother.update(std::move(step.factors), step.values, step.timestamps, step.remove);
    EXPECT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    stream.acknowledge(r.new_factor_slots);
    estimates.push_back(smoother.calculateEstimate());
  }
  return estimates;
}

TEST(Isam2Threads, FixedLagStreamIsBitIdenticalForAnyThreadCount) {
  expectBitIdentical(vioRun, {1, 2, 3});
}

}  // namespace
}  // namespace canopy
