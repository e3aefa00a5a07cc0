// Heap allocations of a steady-state fixed-lag smoother update (issue 14, STYLE.md §5): on
// a pose chain with sparse local loop factors (lag 10), the malloc-family calls (operator new
// and Eigen's and C code's malloc alike) made inside FixedLagSmoother::update (the new
// factors and values are built before counting, and one FixedLagResult is reused for every
// update) are counted by the allocation counter linked into this executable
// (tests/support/allocation_counter.h; skipped under the sanitizers), over 40 updates after a
// 40-update warm-up. Once warm, the update's scratch (staging, ordering, the Bayes tree's
// walks, elimination and back-substitution), the cliques and their conditionals and
// marginals (grow-only storage, core/linear/grow_matrix.h), the linearization buffers, the
// hash nodes of the window's keys (θ, the estimate, δ, the variable index, the key map, the
// timestamps and marginal bookkeeping: core/graph/node_pool.h) and the result allocate
// nothing, and so does the marginal factor of the leaving key: Isam2 keeps the marginal
// factors that leave with the window and re-fills them in place (LinearizedFactor::assign:
// key lists, Hessian and linearization point in their old storage). What still allocates,
// 3.5 per update (2.7 of them operator new) under every policy, is not itemized yet
// (heaptrack cannot see this executable, which links its own allocation counter). The
// bound, 4 per update, holds that; before the
// marginal factors were re-filled it was 16 (15.6 measured: a new LinearizedFactor each
// update), before this work the same updates made 74-75 operator new calls alone (and 179
// before the earlier sessions).
#include <gtest/gtest.h>

#include <cstdio>
#include <random>
#include <vector>

#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "tests/support/allocation_counter.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

constexpr std::int64_t kPeriod = 100'000'000;  // 10 Hz

// Under each marginal linearization (kFej also keeps the first estimates: one hash-map node
// per key a marginal takes first).
void countSteadyStateAllocations(MarginalLinearization policy) {
  SCOPED_TRACE(toString(policy));
  constexpr int kLag = 10, kWarmup = 40, kKeyframes = 80;
  std::mt19937 rng(17);
  FixedLagSmootherOptions options;
  options.marginal_linearization = policy;
  options.lag_ns = (kLag - 1) * kPeriod;
  options.isam2.relinearize_threshold = 1e-3;
  options.isam2.relinearize_skip = 1;
  FixedLagSmoother smoother(options);
  const NoiseModel odo = NoiseModel::isotropic(6, 0.01).value();
  const NoiseModel loop = NoiseModel::isotropic(6, 0.05).value();
  std::vector<Pose3> truth;
  constexpr long kBoundPerUpdate = 4;
  int updates = 0;
  test::beginSpan();
  test::endSpan();  // cleared; resumed around each steady update
  // One result for every update (its vectors keep their storage), as a caller that counts
  // its allocations would keep it.
  FixedLagResult r;
  const std::vector<FactorSlot> kNoSlots;
  const std::vector<std::pair<FactorSlot, Key>> kNoExtensions;
  for (int k = 0; k < kKeyframes; ++k) {
    // A helix: yaw 0.05 rad and 0.3 m forward per keyframe.
    truth.push_back(
        Pose3::exp((Eigen::Matrix<double, 6, 1>() << 0, 0, 0.05 * k, 0.3 * k, 0, 0).finished()));
    FactorGraph graph;
    Values values;
    Pose3 guess = truth[k];
    if (k == 0) {
      graph.emplace<PriorFactor<Pose3>>(X(0), truth[0], odo);
    } else {
      const Pose3 d =
          Pose3::between(truth[k - 1], truth[k]).boxplus(test::randomVector<6>(rng, 0.003));
      graph.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), d, odo);
      Pose3 previous;
      ASSERT_TRUE(smoother.calculateEstimate(X(k - 1), &previous).isOk());
      guess = previous * d;
    }
    if (k >= 3 && k % 2 == 0) {  // a sparse local loop factor
      const Pose3 d =
          Pose3::between(truth[k - 3], truth[k]).boxplus(test::randomVector<6>(rng, 0.01));
      graph.emplace<BetweenFactor<Pose3>>(X(k - 3), X(k), d, loop);
    }
    ASSERT_TRUE(values.insert(X(k), guess).isOk());
    const std::unordered_map<Key, std::int64_t> times = {{X(k), k * kPeriod}};
    if (k >= kWarmup) test::resumeSpan();  // the steady updates' spans add up
    (void)smoother.update(std::move(graph), values, times, kNoSlots, kNoExtensions, &r);
    test::endSpan();
    ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    if (k < kWarmup) continue;
    ++updates;
    EXPECT_EQ(r.marginalized_keys.size(), 1u) << "keyframe " << k;  // a steady state
  }
  ASSERT_EQ(updates, kKeyframes - kWarmup);
  EXPECT_EQ(smoother.isam2().checkInvariants(), "");
  const test::AllocationSpan counted = test::span();
  EXPECT_LE(counted.malloc_calls, kBoundPerUpdate * updates)
      << "per update: " << static_cast<double>(counted.malloc_calls) / updates;
  std::printf("{\"test\": \"fixed_lag_alloc\", \"policy\": \"%s\", \"per_update\": %.1f, "
              "\"operator_new_per_update\": %.1f}\n",
              toString(policy), static_cast<double>(counted.malloc_calls) / updates,
              static_cast<double>(counted.operator_new_calls) / updates);
}

TEST(FixedLagAllocation, SteadyStateUpdateAllocatesAlmostNothing) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  for (MarginalLinearization policy : {MarginalLinearization::kFrozen,
                                       MarginalLinearization::kFree, MarginalLinearization::kFej}) {
    countSteadyStateAllocations(policy);
  }
}

}  // namespace
}  // namespace canopy
