// After its first iteration the batch solver must not touch the heap (STYLE.md §5): a whole
// solve makes as many allocations when it runs 2 iterations as when it runs 5. This
// executable replaces glibc's malloc, calloc and realloc to count every allocation, the
// standard library's, Eigen's and CHOLMOD's alike.
//
// Eigen's matrix products take their packing buffers from the heap once a block exceeds
// EIGEN_STACK_ALLOCATION_LIMIT (128 KB): supernodes that large (sphere2500 has a few dozen)
// are not covered by this test; the problem here stays below it.
#include <gtest/gtest.h>

#include <atomic>
#include <cstddef>

#include "core/batch/batch_solver.h"
#include "datasets/g2o/g2o_reader.h"
#include "datasets/synthetic/sphere_pose_graph.h"

// A sanitizer's runtime (ASan, TSan) owns malloc itself: replacing it there breaks the
// runtime's start-up, so the count is only taken in a plain glibc build.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define CANOPY_SANITIZER_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define CANOPY_SANITIZER_MALLOC 1
#endif
#endif
#if defined(__GLIBC__) && !defined(CANOPY_SANITIZER_MALLOC)
#define CANOPY_COUNT_MALLOC 1
#endif

#ifdef CANOPY_COUNT_MALLOC
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
}  // namespace

extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* __libc_calloc(std::size_t count, std::size_t size);
extern "C" void* __libc_realloc(void* p, std::size_t size);

extern "C" void* malloc(std::size_t size) noexcept {
  if (g_counting) ++g_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t count, std::size_t size) noexcept {
  if (g_counting) ++g_allocations;
  return __libc_calloc(count, size);
}
extern "C" void* realloc(void* p, std::size_t size) noexcept {
  if (g_counting) ++g_allocations;
  return __libc_realloc(p, size);
}
#endif

namespace canopy {
namespace {

#ifdef CANOPY_COUNT_MALLOC
long allocationsOfASolve(const FactorGraph& graph, const Values& initial, int iterations) {
  BatchOptions options;
  options.max_iterations = iterations;
  options.relative_error_tol = 0.0;  // run every iteration asked for
  options.absolute_error_tol = 0.0;
  Values values = initial;
  g_allocations = 0;
  g_counting = true;
  const BatchSummary s = optimizeBatch(graph, options, &values);
  g_counting = false;
  EXPECT_TRUE(s.status.isOk()) << s.status.toString();
  EXPECT_EQ(s.iterations, iterations) << s.toString();
  return g_allocations;
}
#endif

TEST(BatchSolverAllocation, IterationsAfterTheFirstDoNotAllocate) {
#ifndef CANOPY_COUNT_MALLOC
  GTEST_SKIP() << "counting allocations needs glibc's __libc_malloc and no sanitizer's malloc";
#else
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
  const long two = allocationsOfASolve(graph, initial, 2);
  const long four = allocationsOfASolve(graph, initial, 4);
  EXPECT_GT(two, 0);  // the counter works: the set-up allocates
  EXPECT_EQ(four, two);
#endif
}

}  // namespace
}  // namespace canopy
