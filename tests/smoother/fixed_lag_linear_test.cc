// The fixed-lag smoother on linear Gaussian problems, where marginalization is exact: after
// every update the estimate and marginal covariance of every key in the window equal the
// full-batch solution of the whole history, and a dense Schur-complement window reference.
#include <gtest/gtest.h>

#include <random>

#include "tests/smoother/fixed_lag_drivers.h"

namespace canopy::test {
namespace {

TEST(FixedLagLinear, ChainEqualsFullHistoryCholesky) {
  runChain(/*dim=*/4, /*keyframes=*/40, /*window=*/8, Factorization::kCholesky, true, 1);
}

TEST(FixedLagLinear, ChainEqualsFullHistoryQr) { runChain(4, 40, 8, Factorization::kQr, true, 2); }

TEST(FixedLagLinear, FuzzShort) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    FuzzOptions o;
    o.seed = seed;
    o.updates = 250;
    o.factorization = seed % 2 == 0 ? Factorization::kQr : Factorization::kCholesky;
    o.full_history = seed == 1;
    runFuzz(o);
  }
}

}  // namespace
}  // namespace canopy::test
