// canopy_bench_fuzz_smoother: the randomized fixed-lag stream of tests/smoother/smoother_fuzz.h
// (every update checked, every 10th against the dense twin) for --updates updates over
// --seeds seeds; prints one JSON line. Exits 1 when any check failed (GoogleTest reports
// the seed and update).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "tests/smoother/smoother_fuzz.h"

namespace {

int g_updates = 100000;
int g_seeds = 10;
canopy::test::SmootherFuzzCounts g_total;

TEST(FuzzSmoother, Stream) {
  const int per_seed = (g_updates + g_seeds - 1) / g_seeds;
  for (int seed = 1; seed <= g_seeds; ++seed) {
    canopy::test::SmootherFuzzOptions o;
    o.seed = static_cast<std::uint32_t>(seed);
    o.updates = per_seed;
    o.factorization = seed % 3 == 0 ? canopy::Factorization::kQr : canopy::Factorization::kCholesky;
    canopy::test::SmootherFuzzCounts c;
    canopy::test::runSmootherFuzz(o, &c);
    g_total.updates += c.updates;
    g_total.marginalized += c.marginalized;
    g_total.forced_leaves += c.forced_leaves;
    g_total.dropped_leaving += c.dropped_leaving;
    g_total.restamps += c.restamps;
    g_total.restamps_with_lag_change += c.restamps_with_lag_change;
    g_total.lag_changes += c.lag_changes;
    g_total.removals += c.removals;
    g_total.failed_invalid += c.failed_invalid;
    g_total.failed_injected += c.failed_injected;
    g_total.twin_checks += c.twin_checks;
    if (::testing::Test::HasFailure()) return;
  }
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (std::strcmp(argv[i], "--updates") == 0 && has_value) {
      g_updates = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--seeds") == 0 && has_value) {
      g_seeds = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: %s [--updates N] [--seeds S]\n", argv[0]);
      return 2;
    }
  }
  if (g_updates <= 0 || g_seeds <= 0) {
    std::fprintf(stderr, "--updates and --seeds must be positive\n");
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const int failed = RUN_ALL_TESTS();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const canopy::test::SmootherFuzzCounts& c = g_total;
  std::printf(
      "{\"bench\":\"fuzz_smoother\",\"ok\":%s,\"seeds\":%d,\"updates\":%d,\"seconds\":%.2f,"
      "\"marginalized\":%d,\"forced_leaves\":%d,\"dropped_as_they_left\":%d,\"restamps\":%d,"
      "\"restamps_with_lag_change\":%d,\"lag_changes\":%d,\"removals\":%d,"
      "\"failed_invalid\":%d,\"failed_injected\":%d,\"twin_checks\":%d}\n",
      failed == 0 ? "true" : "false", g_seeds, c.updates, seconds, c.marginalized,
      c.forced_leaves, c.dropped_leaving, c.restamps, c.restamps_with_lag_change, c.lag_changes,
      c.removals, c.failed_invalid, c.failed_injected, c.twin_checks);
  return failed == 0 ? 0 : 1;
}
