// GrowMatrix and NodePool (issue 14): storage that a steady state reuses. Each must allocate
// nothing once warm, counted by the allocation counter linked into this executable
// (tests/support/allocation_counter.h; skipped under the sanitizers), and a NodePool must not
// change what the container holds or its iteration order (Isam2's results depend on it).
#include <gtest/gtest.h>

#include <random>
#include <set>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/graph/key.h"
#include "core/graph/node_pool.h"
#include "core/graph/values.h"
#include "core/linear/grow_matrix.h"
#include "tests/support/allocation_counter.h"

namespace canopy {
namespace {

TEST(GrowMatrix, ReshapesWithinItsLargestSizeWithoutAllocating) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  GrowMatrix m;
  m.reshape(7, 9);  // the largest: 63 entries
  const double* storage = m.matrix().data();
  test::beginSpan();
  for (auto [r, c] : {std::pair{3, 4}, {9, 7}, {1, 1}, {63, 1}, {0, 5}, {7, 9}}) {
    m.reshape(r, c);
    m.matrix().setConstant(r + c);
    EXPECT_EQ(m.matrix().rows(), r);
    EXPECT_EQ(m.matrix().cols(), c);
    EXPECT_EQ(m.matrix().data(), storage);
  }
  test::endSpan();
  EXPECT_EQ(test::span().malloc_calls, 0);
  EXPECT_TRUE((m.matrix().array() == 16.0).all());
  m.reshape(8, 8);  // beyond: it grows
  EXPECT_EQ(m.rows(), 8);
  EXPECT_EQ(m.cols(), 8);
}

// A sliding window of keys (one in, the oldest out, each step) through a pooled and a plain
// unordered_map: the same elements in the same iteration order at every step, and no
// allocation once the window is full.
TEST(NodePool, SlidingWindowMatchesAPlainMapAndStopsAllocating) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  using Map = std::unordered_map<Key, std::vector<int>>;
  Map pooled, plain;
  pooled.reserve(64);
  plain.reserve(64);
  NodePool<Map> pool;
  constexpr int kWindow = 20, kSteps = 200, kWarmup = 40;
  long long steady_mallocs = 0;
  for (int k = 0; k < kSteps; ++k) {
    if (k >= kWarmup) test::beginSpan();
    auto [it, inserted] = pool.tryEmplace(&pooled, X(k));
    ASSERT_TRUE(inserted);
    it->second.assign(3, k);  // a kept node's vector keeps its storage
    if (k >= kWindow) pool.erase(&pooled, X(k - kWindow));
    if (k >= kWarmup) {
      test::endSpan();
      steady_mallocs += test::span().malloc_calls;
    }
    plain[X(k)].assign(3, k);
    if (k >= kWindow) plain.erase(X(k - kWindow));
    ASSERT_EQ(pooled.size(), plain.size());
    auto a = pooled.begin();
    for (auto b = plain.begin(); b != plain.end(); ++a, ++b) {
      ASSERT_EQ(a->first, b->first) << "step " << k;
      ASSERT_EQ(a->second, b->second) << "step " << k;
    }
  }
  EXPECT_EQ(steady_mallocs, 0);
  EXPECT_FALSE(pool.tryEmplace(&pooled, X(kSteps - 1)).second);  // present: found, not added
}

TEST(NodePool, SetInsertOfAPresentValueKeepsTheNode) {
  using Set = std::set<std::pair<int, int>>;
  Set s;
  NodePool<Set> pool;
  pool.insert(&s, {1, 2});
  pool.erase(&s, {1, 2});
  EXPECT_EQ(pool.size(), 1u);
  pool.insert(&s, {3, 4});  // into the kept node
  EXPECT_EQ(pool.size(), 0u);
  pool.erase(&s, {5, 6});  // absent: nothing kept
  EXPECT_EQ(pool.size(), 0u);
  pool.insert(&s, {7, 8});
  pool.erase(&s, {7, 8});
  EXPECT_FALSE(pool.insert(&s, {3, 4}).second);  // present: the kept node stays kept
  EXPECT_EQ(pool.size(), 1u);
  EXPECT_EQ(s, (Set{{3, 4}}));
}

// Values keep the nodes of erased keys: a window of poses and velocities comes and goes
// without allocating, and a copy holds the values only.
TEST(NodePool, ValuesWindowStopsAllocating) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  Values values;
  values.reserve(64);
  constexpr int kWindow = 10, kSteps = 100, kWarmup = 20;
  long long steady_mallocs = 0;
  for (int k = 0; k < kSteps; ++k) {
    if (k >= kWarmup) test::beginSpan();
    values.insertOrAssign(X(k), Pose3());
    values.insertOrAssign(V(k), Eigen::Vector3d::Constant(k).eval());
    if (k >= kWindow) {
      EXPECT_TRUE(values.erase(X(k - kWindow)));
      EXPECT_TRUE(values.erase(V(k - kWindow)));
    }
    if (k >= kWarmup) {
      test::endSpan();
      steady_mallocs += test::span().malloc_calls;
    }
  }
  EXPECT_EQ(steady_mallocs, 0);
  EXPECT_FALSE(values.erase(X(0)));
  const Values copy = values;
  EXPECT_EQ(copy.size(), 2u * kWindow);
  ASSERT_NE(copy.find<Eigen::Vector3d>(V(kSteps - 1)), nullptr);
  EXPECT_EQ((*copy.find<Eigen::Vector3d>(V(kSteps - 1)))[0], kSteps - 1);
}

}  // namespace
}  // namespace canopy
