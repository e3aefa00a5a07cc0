// Powell's dogleg inside Isam2 (seed §C.12): it reaches the optimum Gauss-Newton reaches,
// it takes the Gauss-Newton step when the trust region holds it, and it keeps the error
// from increasing on a badly initialized problem.
#include <gtest/gtest.h>

#include "datasets/synthetic/sphere_pose_graph.h"
#include "tests/isam2/pose_graph_feed.h"

namespace canopy {
namespace {

PoseGraph3d smallSphere() {
  SpherePoseGraphOptions o;
  o.rings = 5;
  o.poses_per_ring = 16;
  o.radius = 10.0;
  return makeSpherePoseGraph(o).graph;
}

double finalError(const PoseGraph3d& pg, const Isam2& isam) {
  double e = 0.0;
  EXPECT_TRUE(test::batchGraph(pg).error(isam.calculateBestEstimate(), &e).isOk());
  return e;
}

TEST(Isam2Dogleg, ReachesTheGaussNewtonOptimum) {
  const PoseGraph3d pg = smallSphere();
  Isam2Options gn_options;
  gn_options.relinearize_skip = 1;
  Isam2 gn(gn_options);
  ASSERT_TRUE(test::feedPoseGraph(pg, &gn, -1));
  Isam2Options dl_options = gn_options;
  dl_options.optimizer = Isam2Options::Optimizer::kDogleg;
  Isam2 dl(dl_options);
  double last_delta = 0.0;
  ASSERT_TRUE(test::feedPoseGraph(pg, &dl, -1, [&](long, const Isam2Result& r) {
    EXPECT_GT(r.dogleg_delta, 0.0);
    EXPECT_GE(r.dogleg_trials, 1);
    last_delta = r.dogleg_delta;
  }));
  EXPECT_GT(last_delta, 0.0);
  FactorGraph batch = test::batchGraph(pg);
  Values values = test::vertexValues(pg);
  const BatchSummary s = optimizeBatch(batch, BatchOptions(), &values);
  ASSERT_TRUE(s.status.isOk());
  EXPECT_LT(finalError(pg, dl), 1.01 * s.final_error);
  EXPECT_NEAR(finalError(pg, dl), finalError(pg, gn), 0.01 * s.final_error);
}

TEST(Isam2Dogleg, LargeTrustRegionTakesTheGaussNewtonStep) {
  const PoseGraph3d pg = smallSphere();
  Isam2Options gn_options;
  gn_options.relinearize_skip = 1;
  gn_options.wildfire_threshold = 0.0;
  Isam2Options dl_options = gn_options;
  dl_options.optimizer = Isam2Options::Optimizer::kDogleg;
  dl_options.dogleg.initial_delta = 1e12;
  dl_options.dogleg.wildfire_threshold = 0.0;
  Isam2 gn(gn_options), dl(dl_options);
  ASSERT_TRUE(test::feedPoseGraph(pg, &gn, 40));
  ASSERT_TRUE(test::feedPoseGraph(pg, &dl, 40));
  for (const auto& [key, d] : gn.delta()) {
    ASSERT_NE(dl.delta().find(key), dl.delta().end()) << key;
    EXPECT_LT((dl.delta().at(key) - d).cwiseAbs().maxCoeff(), 1e-9) << key;
  }
}

TEST(Isam2Dogleg, StepNeverIncreasesTheErrorFromABadStart) {
  // All poses start at the identity: Gauss-Newton's first steps are poor; dogleg's accepted
  // step keeps the nonlinear error at or below the error at the linearization point.
  const PoseGraph3d pg = smallSphere();
  Isam2Options options;
  options.optimizer = Isam2Options::Optimizer::kDogleg;
  options.relinearize_skip = 1;
  Isam2 isam(options);
  FactorGraph g = test::batchGraph(pg);
  Values v;
  for (const auto& vx : pg.vertices) v.insertOrAssign(X(vx.id), Pose3());
  const FactorGraph reference = test::batchGraph(pg);
  for (int round = 0; round < 5; ++round) {
    const Isam2Result r = round == 0 ? isam.update(std::move(g), v) : isam.update(FactorGraph(), Values());
    ASSERT_TRUE(r.status.isOk()) << r.status.toString();
    double at_theta = 0.0, at_estimate = 0.0;
    ASSERT_TRUE(reference.error(isam.linearizationPoint(), &at_theta).isOk());
    ASSERT_TRUE(reference.error(isam.calculateEstimate(), &at_estimate).isOk());
    EXPECT_LE(at_estimate, at_theta * (1.0 + 1e-12)) << "round " << round;
  }
}

}  // namespace
}  // namespace canopy
