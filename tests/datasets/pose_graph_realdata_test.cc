// Levenberg-Marquardt on real pose-graph benchmarks from ../shared/data: the error decreases
// at every accepted step, the solver converges, and at the optimum the gradient is tiny.
// sphere2500 is also checked against GTSAM 4.3's LM on the same file and weighting
// (final error 675.7425 with its default tolerances): we must reach that optimum or better.
#include <gtest/gtest.h>

#include "core/batch/batch_solver.h"
#include "datasets/g2o/g2o_reader.h"
#include "tests/support/data_path.h"

namespace canopy {
namespace {

struct Solved {
  BatchSummary summary;
  std::size_t poses = 0;
};

Solved solve(const std::string& relative, double relative_tol) {
  Solved out;
  Expected<PoseGraph3d> pg = readG2o3d(test::dataPath(relative));
  EXPECT_TRUE(pg.isOk()) << pg.status().toString();
  if (!pg.isOk()) return out;
  out.poses = pg->vertices.size();
  FactorGraph graph;
  Values values;
  EXPECT_TRUE(buildPoseGraphProblem(*pg, PoseGraphBuildOptions(), &graph, &values).isOk());
  BatchOptions options;
  options.relative_error_tol = relative_tol;
  options.absolute_error_tol = 0.0;
  options.max_iterations = 200;
  out.summary = optimizeBatch(graph, options, &values);
  return out;
}

void expectConvergedMonotonically(const BatchSummary& s) {
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  EXPECT_TRUE(s.converged()) << s.toString();
  for (std::size_t i = 1; i < s.error_history.size(); ++i) {
    // Non-increasing, to the floating-point resolution of the error (the solver's last step
    // may be one whose change is below it).
    EXPECT_LE(s.error_history[i], s.error_history[i - 1] * (1.0 + 1e-12)) << "iteration " << i;
  }
}

TEST(PoseGraphRealData, Sphere2500) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/sphere2500.g2o");
  const Solved d = solve("sesync_pose_graphs/sphere2500.g2o", 1e-10);
  EXPECT_EQ(d.poses, 2500u);
  expectConvergedMonotonically(d.summary);
  EXPECT_LT(d.summary.final_error, 675.7425);
  EXPECT_NEAR(d.summary.final_error, 675.70096, 0.01);
  EXPECT_LT(d.summary.final_gradient_max, 1e-4);
}

TEST(PoseGraphRealData, SmallGrid3D) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/smallGrid3D.g2o");
  const Solved d = solve("sesync_pose_graphs/smallGrid3D.g2o", 1e-12);
  EXPECT_EQ(d.poses, 125u);
  expectConvergedMonotonically(d.summary);
  EXPECT_LT(d.summary.final_gradient_max, 1e-6 * d.summary.initial_error);
  EXPECT_LT(d.summary.final_error, 0.01 * d.summary.initial_error);
}

TEST(PoseGraphRealData, GtsamPose3Example) {
  CANOPY_SKIP_IF_NO_DATA("gtsam_examples_data/pose3example.txt");
  const Solved d = solve("gtsam_examples_data/pose3example.txt", 1e-12);
  EXPECT_EQ(d.poses, 5u);
  expectConvergedMonotonically(d.summary);
  EXPECT_LT(d.summary.final_gradient_max, 1e-6 * d.summary.initial_error);
}

}  // namespace
}  // namespace canopy
