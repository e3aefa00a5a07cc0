// Feeds a 3D pose graph (g2o or synthetic) to Isam2 one edge per update, in file order, the
// way an online system would: a prior on the first vertex, then each edge with a new vertex
// initialized by composing the measurement with the current estimate of the known end.
// Also builds the same factors as one FactorGraph for the batch reference.
#pragma once

#include <gtest/gtest.h>

#include <deque>
#include <functional>
#include <unordered_set>

#include "core/batch/batch_solver.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/isam2/isam2.h"
#include "datasets/g2o/g2o_reader.h"

namespace canopy::test {

inline NoiseModel priorNoise() {
  Eigen::VectorXd sigmas(6);
  sigmas << 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3;
  return NoiseModel::diagonal(sigmas).value();
}

inline NoiseModel edgeNoise(const PoseGraph3d::Edge& e) {
  return NoiseModel::fromInformation(e.information).value();
}

// The whole problem as one graph: the prior on the first vertex at its pose, then the edges.
inline FactorGraph batchGraph(const PoseGraph3d& pg) {
  FactorGraph g;
  g.emplace<PriorFactor<Pose3>>(X(pg.vertices.front().id), pg.vertices.front().pose, priorNoise());
  for (const auto& e : pg.edges) g.emplace<BetweenFactor<Pose3>>(X(e.i), X(e.j), e.T_i_j, edgeNoise(e));
  return g;
}

inline Values vertexValues(const PoseGraph3d& pg) {
  Values v;
  for (const auto& vx : pg.vertices) v.insertOrAssign(X(vx.id), vx.pose);
  return v;
}

inline Pose3 estimateOf(const Isam2& isam, Key k) {
  Value v;
  const Status st = isam.calculateEstimate(k, &v);
  EXPECT_TRUE(st.isOk()) << st.toString();
  return st.isOk() ? std::get<Pose3>(v) : Pose3();
}

// Runs the prior update and then up to `max_edges` edges (all when negative), calling
// `after(update_index, result)` after each successful update. An edge with no known end
// waits until one end is known. Returns false (with a test failure) when an update fails.
inline bool feedPoseGraph(const PoseGraph3d& pg, Isam2* isam, long max_edges,
                          const std::function<void(long, const Isam2Result&)>& after = {}) {
  std::unordered_set<std::uint64_t> known;
  {
    FactorGraph g;
    const auto& v0 = pg.vertices.front();
    g.emplace<PriorFactor<Pose3>>(X(v0.id), v0.pose, priorNoise());
    Values v;
    EXPECT_TRUE(v.insert(X(v0.id), v0.pose).isOk());
    const Isam2Result r = isam->update(std::move(g), v);
    EXPECT_TRUE(r.status.isOk()) << "prior: " << r.status.toString();
    if (!r.status.isOk()) return false;
    known.insert(v0.id);
    if (after) after(0, r);
  }
  std::deque<const PoseGraph3d::Edge*> pending;
  long fed = 0;
  long update = 1;
  const long limit = max_edges < 0 ? static_cast<long>(pg.edges.size()) : max_edges;
  std::size_t next = 0;
  while (fed < limit) {
    const PoseGraph3d::Edge* e = nullptr;
    // Waiting edges first, once one of their ends is known.
    for (auto it = pending.begin(); it != pending.end(); ++it) {
      if (known.count((*it)->i) || known.count((*it)->j)) {
        e = *it;
        pending.erase(it);
        break;
      }
    }
    if (e == nullptr) {
      if (next >= pg.edges.size()) break;
      e = &pg.edges[next++];
      if (!known.count(e->i) && !known.count(e->j)) {
        pending.push_back(e);
        continue;
      }
    }
    FactorGraph g;
    g.emplace<BetweenFactor<Pose3>>(X(e->i), X(e->j), e->T_i_j, edgeNoise(*e));
    Values v;
    if (!known.count(e->j)) {
      EXPECT_TRUE(v.insert(X(e->j), estimateOf(*isam, X(e->i)) * e->T_i_j).isOk());
      known.insert(e->j);
    } else if (!known.count(e->i)) {
      EXPECT_TRUE(v.insert(X(e->i), estimateOf(*isam, X(e->j)) * e->T_i_j.inverse()).isOk());
      known.insert(e->i);
    }
    const Isam2Result r = isam->update(std::move(g), v);
    EXPECT_TRUE(r.status.isOk()) << "edge " << e->i << "-" << e->j << ": " << r.status.toString();
    if (!r.status.isOk()) return false;
    if (after) after(update, r);
    ++update;
    ++fed;
  }
  EXPECT_TRUE(pending.empty() || fed == limit) << pending.size() << " edges never reached";
  return true;
}

// Batch Levenberg-Marquardt on the whole graph from the vertices' poses.
inline BatchSummary batchOptimum(const PoseGraph3d& pg, Values* values) {
  *values = vertexValues(pg);
  BatchOptions options;
  options.relative_error_tol = 1e-10;
  options.absolute_error_tol = 0.0;
  options.max_iterations = 200;
  return optimizeBatch(batchGraph(pg), options, values);
}

inline double graphError(const FactorGraph& g, const Values& v) {
  double e = 0.0;
  const Status st = g.error(v, &e);
  EXPECT_TRUE(st.isOk()) << st.toString();
  return e;
}

}  // namespace canopy::test
