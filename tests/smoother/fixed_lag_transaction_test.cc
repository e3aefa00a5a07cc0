// FixedLagSmoother::update is a transaction: when the marginalization that follows the
// update fails (injected through Isam2Options::marginalization_fault, where the marginal
// factors are built), the whole state is bit for bit what it was before the call, and the
// same update then succeeds with the same result as on a smoother that never failed. Also
// Isam2::marginalizeLeaves on keys that are not leaves: its re-elimination is undone too.
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/graph/vector_factors.h"
#include "core/isam2/isam2.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "tests/smoother/linear_window.h"

namespace canopy::test {
namespace {

constexpr std::int64_t kMs = 1'000'000;
constexpr int kDim = 2;
Key x(int i) { return Key('x', i); }

std::string stateOf(const FixedLagSmoother& s) {
  std::ostringstream out;
  s.writeState(&out);
  return out.str();
}

std::string stateOf(const Isam2& isam) {
  std::ostringstream out;
  isam.writeState(&out);
  return out.str();
}

// A smoother whose marginalization fails while *fail is set.
FixedLagSmoother makeSmoother(const bool* fail) {
  FixedLagSmootherOptions o;
  o.lag_ns = 300 * kMs;
  o.isam2.wildfire_threshold = 0.0;
  o.isam2.marginalization_fault = [fail](const std::vector<Key>& keys) {
    return *fail ? Status(StatusCode::kNonFinite,
                          "injected: the marginal of " + keys.front().toString() + " is not finite")
                 : Status::ok();
  };
  return FixedLagSmoother(o);
}

// One update, the same for every smoother fed the same `seed`: frame k (a between factor
// from k-1, a cross factor from k-3 while it is in the window), the slots in `remove`, re-stamps in `restamp`.
FixedLagResult step(FixedLagSmoother* s, int k, std::uint32_t seed,
                    const std::vector<FactorSlot>& remove = {},
                    const KeyTimestamps& restamp = {}) {
  std::mt19937 rng(seed);
  FactorGraph g;
  Values v;
  KeyTimestamps t = restamp;
  g.add(k == 0 ? randomPrior(rng, x(0), kDim) : randomBetween(rng, x(k - 1), x(k), kDim));
  if (k >= 3 && s->isam2().linearizationPoint().exists(x(k - 3))) g.add(randomLinearFactor(rng, {x(k - 3), x(k)}, {kDim, kDim}, 2));
  EXPECT_TRUE(v.insert(x(k), Eigen::VectorXd::Zero(kDim).eval()).isOk());
  t[x(k)] = k * 100 * kMs;
  return s->update(std::move(g), v, t, remove);
}

void expectSameEstimate(const FixedLagSmoother& a, const FixedLagSmoother& b) {
  ASSERT_EQ(a.estimate().size(), b.estimate().size());
  for (const auto& [key, value] : a.estimate()) {
    const Value* other = b.estimate().findValue(key);
    ASSERT_NE(other, nullptr) << key;
    EXPECT_TRUE(identical(value, *other)) << key;
  }
}

// Runs `update` on `failing` with the fault on: it must fail with the injected status and
// change nothing. Then without the fault on both smoothers: same success, same estimate.
template <class Update>
void failThenSucceed(FixedLagSmoother* failing, FixedLagSmoother* clean, bool* fail,
                     const Update& update, const char* what, bool forced_leaves = false) {
  SCOPED_TRACE(what);
  const std::string before = stateOf(*failing);
  *fail = true;
  const FixedLagResult bad = update(failing);
  *fail = false;
  ASSERT_EQ(bad.status.code(), StatusCode::kNonFinite) << bad.status.toString();
  EXPECT_NE(bad.status.message().find("injected"), std::string::npos) << bad.status.message();
  EXPECT_TRUE(bad.marginalized_keys.empty());
  EXPECT_EQ(failing->isam2().checkInvariants(), "");
  EXPECT_EQ(stateOf(*failing), before);  // bit for bit, addresses of factors and cliques too

  const FixedLagResult good = update(failing);
  ASSERT_TRUE(good.status.isOk()) << good.status.toString();
  const FixedLagResult twin = update(clean);
  ASSERT_TRUE(twin.status.isOk()) << twin.status.toString();
  EXPECT_FALSE(good.marginalized_keys.empty());
  EXPECT_EQ(good.forced_leaves, forced_leaves);
  EXPECT_EQ(good.marginalized_keys, twin.marginalized_keys);
  EXPECT_EQ(good.new_factor_slots, twin.new_factor_slots);
  EXPECT_EQ(good.marginal_factor_slots, twin.marginal_factor_slots);
  EXPECT_EQ(failing->isam2().checkInvariants(), "");
  expectSameEstimate(*failing, *clean);
  EXPECT_EQ(failing->timestamps(), clean->timestamps());
}

TEST(FixedLagTransaction, FailedMarginalizationChangesNothing) {
  bool fail = false;
  const bool never = false;
  FixedLagSmoother failing = makeSmoother(&fail);
  FixedLagSmoother clean = makeSmoother(&never);
  int k = 0;
  for (; k < 6; ++k) {
    ASSERT_TRUE(step(&failing, k, 100 + k).status.isOk());
    ASSERT_TRUE(step(&clean, k, 100 + k).status.isOk());
  }
  // A frame whose timestamp pushes the oldest key out of the window.
  failThenSucceed(&failing, &clean, &fail, [&](FixedLagSmoother* s) { return step(s, k, 100 + k); },
                  "plain");
  ++k;
  // The same, with a user factor removed in the update (the cross factor of the last frame).
  const FactorSlot cross = failing.isam2().factorsOf(x(k - 1)).back();
  ASSERT_EQ(cross, clean.isam2().factorsOf(x(k - 1)).back());
  failThenSucceed(&failing, &clean, &fail,
                  [&](FixedLagSmoother* s) { return step(s, k, 100 + k, {cross}); }, "removal");
  ++k;
  // A re-stamp and a lag change together (the keys leaving are not leaves: the update
  // forces them into its re-eliminated top, and that re-elimination is undone as well).
  failing.setLag(250 * kMs);
  clean.setLag(250 * kMs);
  failThenSucceed(&failing, &clean, &fail,
                  [&](FixedLagSmoother* s) { return step(s, k, 100 + k, {}, {{x(k - 1), 0}}); },
                  "re-stamp and lag change", /*forced_leaves=*/true);
  ++k;
  // And it goes on.
  for (; k < 14; ++k) {
    const FixedLagResult r = step(&failing, k, 100 + k);
    ASSERT_TRUE(r.status.isOk()) << r.status.toString();
    ASSERT_TRUE(step(&clean, k, 100 + k).status.isOk());
    EXPECT_EQ(failing.isam2().checkInvariants(), "");
    expectSameEstimate(failing, clean);
  }
}

// The factors an update deletes (removed slots, the factors on marginalized keys) reach the
// removed-factor sink (Isam2::setRemovedFactorSink) when, and only when, the update commits:
// each step hands over exactly the factors that left the graph, and a failed update none;
// the solver's own marginal factors are the exception (it keeps them to re-fill).
TEST(FixedLagTransaction, DeletedFactorsReachTheSinkOnlyWhenCommitted) {
  bool fail = false;
  FixedLagSmoother smoother = makeSmoother(&fail);
  std::vector<std::unique_ptr<NonlinearFactor>> sunk;  // kept alive: addresses stay unique
  smoother.setRemovedFactorSink(
      [&sunk](std::unique_ptr<NonlinearFactor> f) { sunk.push_back(std::move(f)); });
  auto live = [&smoother] {
    std::set<const NonlinearFactor*> factors;
    for (FactorSlot s = 0; s < smoother.factors().numSlots(); ++s) {
      if (smoother.factors().at(s) != nullptr) factors.insert(smoother.factors().at(s));
    }
    return factors;
  };
  int removed = 0, marginalized = 0, own_deleted = 0;
  std::set<const NonlinearFactor*> own;  // the live marginal factors the solver made
  for (int k = 0; k < 12; ++k) {
    std::vector<FactorSlot> remove;
    if (k == 8) remove.push_back(smoother.isam2().factorsOf(x(k - 1)).back());  // a cross factor
    const std::set<const NonlinearFactor*> before = live();
    if (k == 7 || k == 8) {  // fails first (a marginalizing update), changes and hands over nothing
      fail = true;
      ASSERT_FALSE(step(&smoother, k, 200 + k, remove).status.isOk());
      fail = false;
      EXPECT_TRUE(sunk.empty()) << "keyframe " << k;
      EXPECT_EQ(live(), before) << "keyframe " << k;
    }
    const FixedLagResult r = step(&smoother, k, 200 + k, remove);
    ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    const std::set<const NonlinearFactor*> after = live();
    std::set<const NonlinearFactor*> gone;
    for (const NonlinearFactor* f : before) {
      if (after.count(f) > 0) continue;
      if (own.erase(f) > 0) {
        ++own_deleted;  // kept by the solver, not handed over
      } else {
        gone.insert(f);
      }
    }
    for (FactorSlot s : r.marginal_factor_slots) own.insert(smoother.factors().at(s));
    std::set<const NonlinearFactor*> handed;
    for (const auto& f : sunk) handed.insert(f.get());
    EXPECT_EQ(handed.size(), sunk.size());
    EXPECT_EQ(handed, gone) << "keyframe " << k;
    removed += static_cast<int>(remove.size());
    if (!r.marginalized_keys.empty()) ++marginalized;
    sunk.clear();
  }
  EXPECT_EQ(removed, 1);
  EXPECT_GE(marginalized, 4);  // the steps above deleted factors by marginalization too
  EXPECT_GE(own_deleted, 2);   // and marginal factors of earlier steps
}

TEST(FixedLagTransaction, Isam2MarginalizeLeavesUndoesItsReelimination) {
  bool fail = false;
  Isam2Options o;
  o.marginalization_fault = [&fail](const std::vector<Key>&) {
    return fail ? Status(StatusCode::kNonFinite, "injected") : Status::ok();
  };
  Isam2 isam(o);
  std::mt19937 rng(9);
  FactorGraph g;
  Values v;
  for (int k = 0; k < 8; ++k) {
    g.add(k == 0 ? randomPrior(rng, x(0), kDim) : randomBetween(rng, x(k - 1), x(k), kDim));
    ASSERT_TRUE(v.insert(x(k), Eigen::VectorXd::Zero(kDim).eval()).isOk());
  }
  ASSERT_TRUE(isam.update(std::move(g), v).status.isOk());
  // x3 sits in the middle of the chain: not a leaf, so a re-elimination comes first.
  std::vector<Key> below;
  ASSERT_FALSE(isam.leafSubtreeKeys({x(3)}, &below));
  const std::string before = stateOf(isam);
  fail = true;
  EXPECT_EQ(isam.marginalizeLeaves({x(3)}).code(), StatusCode::kNonFinite);
  EXPECT_EQ(stateOf(isam), before);
  EXPECT_EQ(isam.checkInvariants(), "");
  fail = false;
  ASSERT_TRUE(isam.marginalizeLeaves({x(3)}).isOk());
  EXPECT_FALSE(isam.linearizationPoint().exists(x(3)));
  EXPECT_EQ(isam.checkInvariants(), "");
}

// A factor built with a noise model that does not fit its residual is input, not a bug:
// the update is refused naming the factor, and nothing changes.
TEST(FixedLagTransaction, FactorWithAMismatchedNoiseModelIsRefused) {
  const bool never = false;
  FixedLagSmoother s = makeSmoother(&never);
  for (int k = 0; k < 4; ++k) ASSERT_TRUE(step(&s, k, 200 + k).status.isOk());
  const std::string before = stateOf(s);
  FactorGraph g;
  g.emplace<VectorPriorFactor>(x(3), Eigen::VectorXd::Zero(kDim), NoiseModel::unit(kDim + 1));
  const FixedLagResult r = s.update(std::move(g), Values(), {});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("new factor 0"), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find("x3"), std::string::npos) << r.status.message();
  EXPECT_EQ(stateOf(s), before);
}

}  // namespace
}  // namespace canopy::test
