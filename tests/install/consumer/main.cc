// A user's program built against an installed Canopy: a two-pose graph solved in batch.
#include <cstdio>

#include "core/batch/batch_solver.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "datasets/synthetic/sphere_pose_graph.h"

int main() {
  using namespace canopy;
  FactorGraph graph;
  graph.emplace<PriorFactor<Pose3>>(X(0), Pose3(), NoiseModel::unit(6));
  const Pose3 step(Rot3::exp(Eigen::Vector3d(0.0, 0.0, 0.3)), Eigen::Vector3d(1.0, 0.0, 0.0));
  graph.emplace<BetweenFactor<Pose3>>(X(0), X(1), step, NoiseModel::unit(6));
  Values values;
  if (!values.insert(X(0), Pose3()).isOk() || !values.insert(X(1), Pose3()).isOk()) return 1;
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  std::printf("%s\n", s.toString().c_str());
  const bool ok = s.status.isOk() && values.at<Pose3>(X(1)).isApprox(step, 1e-6) &&
                  !makeSpherePoseGraph(SpherePoseGraphOptions()).graph.edges.empty();
  return ok ? 0 : 1;
}
