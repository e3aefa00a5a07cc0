// Levenberg-Marquardt on real pose-graph benchmarks from ../shared/data: the error decreases
// at every accepted step, the solver converges, and at the optimum the gradient is tiny.
// sphere2500 is also checked against GTSAM 4.3's LM on the same file and weighting
// (final error 675.7425 with its default tolerances): we must reach that optimum or better.
// The default options must also land on the tightly converged optimum of each graph, found
// independently by the solver as it was before issue 14 (CHOLMOD's own numeric
// factorization, Marquardt-Nielsen damping; tolerances 0, stopped at the error's
// floating-point resolution with the gradient below 1e-5; commit 6c0e610).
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

constexpr double kSphere2500Optimum = 675.700962925942;
constexpr double kSmallGrid3DOptimum = 517.925332360324;

// Tolerances tighter than the defaults: only the relative decrease stops the solve.
BatchOptions tolerance(double relative_tol) {
  BatchOptions options;
  options.relative_error_tol = relative_tol;
  options.absolute_error_tol = 0.0;
  options.max_iterations = 200;
  return options;
}

Solved solve(const std::string& relative, const BatchOptions& options) {
  Solved out;
  Expected<PoseGraph3d> pg = readG2o3d(test::dataPath(relative));
  EXPECT_TRUE(pg.isOk()) << pg.status().toString();
  if (!pg.isOk()) return out;
  out.poses = pg->vertices.size();
  FactorGraph graph;
  Values values;
  EXPECT_TRUE(buildPoseGraphProblem(*pg, PoseGraphBuildOptions(), &graph, &values).isOk());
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
  const Solved d = solve("sesync_pose_graphs/sphere2500.g2o", tolerance(1e-10));
  EXPECT_EQ(d.poses, 2500u);
  expectConvergedMonotonically(d.summary);
  EXPECT_LT(d.summary.final_error, 675.7425);
  EXPECT_NEAR(d.summary.final_error, 675.70096, 0.01);
  EXPECT_LT(d.summary.final_gradient_max, 1e-4);
}

TEST(PoseGraphRealData, TightlyConvergedOptimaEqualTheReference) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/sphere2500.g2o");
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/smallGrid3D.g2o");
  const Solved sphere = solve("sesync_pose_graphs/sphere2500.g2o", tolerance(0.0));
  const Solved grid = solve("sesync_pose_graphs/smallGrid3D.g2o", tolerance(0.0));
  expectConvergedMonotonically(sphere.summary);
  expectConvergedMonotonically(grid.summary);
  EXPECT_NEAR(sphere.summary.final_error, kSphere2500Optimum, 1e-12 * kSphere2500Optimum);
  EXPECT_NEAR(grid.summary.final_error, kSmallGrid3DOptimum, 1e-12 * kSmallGrid3DOptimum);
}

// Marquardt-Nielsen, the damping rules before issue 14 (see BatchOptions).
BatchOptions marquardtNielsen() {
  BatchOptions options;
  options.diagonal_damping = true;
  options.lambda_update = BatchOptions::LambdaUpdate::kNielsen;
  options.min_model_fidelity = 0.0;
  return options;
}

TEST(PoseGraphRealData, DefaultTolerancesReachTheOptimum) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/sphere2500.g2o");
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/smallGrid3D.g2o");
  for (const BatchOptions& options : {BatchOptions(), marquardtNielsen()}) {
    const Solved sphere = solve("sesync_pose_graphs/sphere2500.g2o", options);
    const Solved grid = solve("sesync_pose_graphs/smallGrid3D.g2o", options);
    expectConvergedMonotonically(sphere.summary);
    expectConvergedMonotonically(grid.summary);
    // Within the relative tolerance 1e-5 of the last decrease: a few 1e-9 of the optimum.
    EXPECT_NEAR(sphere.summary.final_error, kSphere2500Optimum, 1e-8 * kSphere2500Optimum);
    EXPECT_NEAR(grid.summary.final_error, kSmallGrid3DOptimum, 1e-8 * kSmallGrid3DOptimum);
    // Every step is one Cholesky of the whole graph, none repeated, on one symbolic analysis.
    EXPECT_EQ(sphere.summary.linear_solves, sphere.summary.iterations);
    EXPECT_EQ(sphere.summary.symbolic_analyses, 1);
  }
  // GTSAM 4.3's LM, whose rules are the defaults, needs 5 iterations on sphere2500 (and
  // stops at 675.7425).
  const Solved gtsam = solve("sesync_pose_graphs/sphere2500.g2o", BatchOptions());
  EXPECT_LE(gtsam.summary.iterations, 5) << gtsam.summary.toString();
}

TEST(PoseGraphRealData, SmallGrid3D) {
  CANOPY_SKIP_IF_NO_DATA("sesync_pose_graphs/smallGrid3D.g2o");
  const Solved d = solve("sesync_pose_graphs/smallGrid3D.g2o", tolerance(1e-12));
  EXPECT_EQ(d.poses, 125u);
  expectConvergedMonotonically(d.summary);
  EXPECT_LT(d.summary.final_gradient_max, 1e-6 * d.summary.initial_error);
  EXPECT_LT(d.summary.final_error, 0.01 * d.summary.initial_error);
}

TEST(PoseGraphRealData, GtsamPose3Example) {
  CANOPY_SKIP_IF_NO_DATA("gtsam_examples_data/pose3example.txt");
  const Solved d = solve("gtsam_examples_data/pose3example.txt", tolerance(1e-12));
  EXPECT_EQ(d.poses, 5u);
  expectConvergedMonotonically(d.summary);
  EXPECT_LT(d.summary.final_gradient_max, 1e-6 * d.summary.initial_error);
}

}  // namespace
}  // namespace canopy
