// Long runs of the fixed-lag smoother (not `unit`: seconds natively, minutes under qemu): the
// 15-dim IMU-like chain against the full history, and thousands of fuzzed updates.
#include <gtest/gtest.h>

#include "tests/smoother/fixed_lag_drivers.h"

namespace canopy::test {
namespace {

TEST(FixedLagLong, ImuLikeChainEqualsFullHistory) {
  runChain(/*dim=*/15, /*keyframes=*/60, /*window=*/12, Factorization::kCholesky, true, 3);
}

TEST(FixedLagLong, FuzzThousandsOfUpdates) {
  for (std::uint32_t seed = 10; seed < 14; ++seed) {
    FuzzOptions o;
    o.seed = seed;
    o.updates = 1500;
    o.dim = seed % 2 == 0 ? 3 : 6;
    o.factorization = seed == 13 ? Factorization::kQr : Factorization::kCholesky;
    runFuzz(o);
  }
}

}  // namespace
}  // namespace canopy::test
