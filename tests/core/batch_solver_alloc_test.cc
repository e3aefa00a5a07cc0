// After its first iteration the batch solver must not touch the heap (STYLE.md §5): a whole
// solve makes as many allocations when it runs 2 iterations as when it runs 5. This
// executable links the allocation counter (tests/support/allocation_counter.h), whose count of
// glibc's malloc, calloc and realloc calls takes every allocation, the standard library's,
// Eigen's and CHOLMOD's alike; skipped under the sanitizers, whose runtime owns malloc.
//
// Eigen's matrix products take their packing buffers from the heap once a block exceeds
// EIGEN_STACK_ALLOCATION_LIMIT (128 KB): supernodes that large (sphere2500 has a few dozen)
// are not covered by this test; the problem here stays below it.
#include <gtest/gtest.h>

#include "core/batch/batch_solver.h"
#include "datasets/g2o/g2o_reader.h"
#include "datasets/synthetic/sphere_pose_graph.h"
#include "tests/support/allocation_counter.h"

namespace canopy {
namespace {

long long allocationsOfASolve(const FactorGraph& graph, const Values& initial, int iterations) {
  BatchOptions options;
  options.max_iterations = iterations;
  options.relative_error_tol = 0.0;  // run every iteration asked for
  options.absolute_error_tol = 0.0;
  Values values = initial;
  test::beginSpan();
  const BatchSummary s = optimizeBatch(graph, options, &values);
  test::endSpan();
  EXPECT_TRUE(s.status.isOk()) << s.status.toString();
  EXPECT_EQ(s.iterations, iterations) << s.toString();
  return test::span().malloc_calls;
}

TEST(BatchSolverAllocation, IterationsAfterTheFirstDoNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  SpherePoseGraphOptions o;
  o.rings = 10;
  o.poses_per_ring = 30;
  o.radius = 10.0;
  FactorGraph graph;
  Values initial;
  ASSERT_TRUE(
      buildPoseGraphProblem(makeSpherePoseGraph(o).graph, PoseGraphBuildOptions(), &graph, &initial)
          .isOk());
  allocationsOfASolve(graph, initial, 1);  // function-local statics are set up here
  const long long two = allocationsOfASolve(graph, initial, 2);
  const long long four = allocationsOfASolve(graph, initial, 4);
  EXPECT_GT(two, 0);  // the counter works: the set-up allocates
  EXPECT_EQ(four, two);
}

}  // namespace
}  // namespace canopy
