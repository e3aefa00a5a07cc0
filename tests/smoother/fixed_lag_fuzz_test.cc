// The randomized fixed-lag stream of smoother_fuzz.h, a few thousand updates over fixed
// seeds (the 100 000-update run is canopy_bench_fuzz_smoother). A failure names the seed
// and the update.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/smoother/smoother_fuzz.h"

namespace canopy::test {
namespace {

void run(std::uint32_t seed, int updates, Factorization factorization) {
  SmootherFuzzOptions o;
  o.seed = seed;
  o.updates = updates;
  o.factorization = factorization;
  SmootherFuzzCounts c;
  runSmootherFuzz(o, &c);
  if (::testing::Test::HasFailure()) {
    ADD_FAILURE() << "fuzz seed " << seed << " failed";
    return;
  }
  std::printf(
      "seed %u: %d updates, %d marginalized, %d forced leaves, %d dropped as they left, %d "
      "re-stamps (%d with a lag change), %d lag changes, %d removals, %d invalid and %d "
      "injected failures, %d twin checks; factors:",
      seed, c.updates, c.marginalized, c.forced_leaves, c.dropped_leaving, c.restamps,
      c.restamps_with_lag_change, c.lag_changes, c.removals, c.failed_invalid, c.failed_injected,
      c.twin_checks);
  for (const auto& [kind, n] : c.kinds) std::printf(" %s %d,", kind.c_str(), n);
  std::printf("\n");
  // The stream did what it is for.
  EXPECT_GT(c.marginalized, updates / 3) << "seed " << seed;
  EXPECT_GT(c.failed_injected + c.failed_invalid, updates / 20) << "seed " << seed;
  EXPECT_GT(c.restamps_with_lag_change, 0) << "seed " << seed;
  EXPECT_GT(c.dropped_leaving, 0) << "seed " << seed;
  EXPECT_GT(c.forced_leaves, 0) << "seed " << seed;
  EXPECT_GT(c.twin_checks, updates / 20) << "seed " << seed;
}

TEST(FixedLagFuzz, CholeskySeeds) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) run(seed, 1000, Factorization::kCholesky);
}

TEST(FixedLagFuzz, QrSeeds) {
  for (std::uint32_t seed = 11; seed <= 12; ++seed) run(seed, 1000, Factorization::kQr);
}

}  // namespace
}  // namespace canopy::test
