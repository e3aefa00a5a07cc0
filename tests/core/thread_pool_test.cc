// ThreadPool: every index runs exactly once per parallelFor, on however many threads, and the
// pool can be reused many times (the solver calls it twice per update).
#include "core/common/thread_pool.h"

#include <gtest/gtest.h>

#include <atomic>
#include <vector>

namespace canopy {
namespace {

TEST(ThreadPool, EveryIndexRunsOnce) {
  for (int threads : {1, 2, 4}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (int n : {0, 1, 2, 7, 1000}) {
      std::vector<std::atomic<int>> hits(n);
      for (auto& h : hits) h.store(0);
      pool.parallelFor(n, [&](int i) { hits[i].fetch_add(1); });
      for (int i = 0; i < n; ++i) EXPECT_EQ(hits[i].load(), 1) << threads << " " << n << " " << i;
    }
  }
}

TEST(ThreadPool, ReusedManyTimes) {
  ThreadPool pool(3);
  std::atomic<long> sum{0};
  for (int round = 0; round < 2000; ++round) {
    pool.parallelFor(5, [&](int i) { sum.fetch_add(i); });
  }
  EXPECT_EQ(sum.load(), 2000L * 10);
}

}  // namespace
}  // namespace canopy
