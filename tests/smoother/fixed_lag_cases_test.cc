// The fixed-lag smoother's defined behaviour in the cases where GTSAM's
// IncrementalFixedLagSmoother fails (issue numbers of github.com/borglab/gtsam), and its
// API: every case against the dense references of SmootherTwin, or with the state checked
// unchanged after an error.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "tests/smoother/smoother_twin.h"

namespace canopy::test {
namespace {

constexpr std::int64_t kMs = 1'000'000;
Key x(int i) { return Key('x', i); }
Key y(int i) { return Key('y', i); }
using Factors = std::vector<std::unique_ptr<LinearTestFactor>>;

Factors one(std::unique_ptr<LinearTestFactor> f) {
  Factors v;
  v.push_back(std::move(f));
  return v;
}

// Removing a factor in the same update in which its key leaves the window; removing every
// factor of a key (GTSAM #1679), before and in the update of its marginalization.
TEST(FixedLagCases, RemovalsBeforeAndDuringMarginalization) {
  std::mt19937 rng(1);
  SmootherTwin twin(300 * kMs, true);
  std::vector<FactorSlot> cross_on_0, all_of_5;
  for (int k = 0; k < 12; ++k) {
    Factors f;
    f.push_back(randomPrior(rng, x(k), 2));  // every key determined by itself
    if (k > 0) f.push_back(randomBetween(rng, x(k - 1), x(k), 2));
    const bool cross = k == 2 || k == 6;
    if (cross) f.push_back(randomLinearFactor(rng, {x(k - 2), x(k)}, {2, 2}, 2));
    std::vector<FactorSlot> remove;
    if (k == 4) remove = cross_on_0;  // x0 leaves in this update (t0 < 400 - 300)
    if (k == 7) remove = all_of_5;    // x5 loses every factor: it is dropped, not marginalized
    const FixedLagResult r = twin.update(std::move(f), {{x(k), 2, true, k * 100 * kMs}}, remove);
    ASSERT_TRUE(r.status.isOk()) << k << ": " << r.status.toString();
    if (k == 2) cross_on_0 = {r.new_factor_slots[2]};
    if (k == 4) {
      EXPECT_EQ(r.factors_removed_by_user, 1);
      EXPECT_EQ(r.marginalized_keys, std::vector<Key>{x(0)});
    }
    if (k == 5) all_of_5 = {r.new_factor_slots[0], r.new_factor_slots[1]};
    if (k == 6) {
      // The factors of x5 as they are now: its prior, both betweens.
      all_of_5 = twin.smoother().isam2().factorsOf(x(5));
      ASSERT_EQ(all_of_5.size(), 3u);
    }
    if (k == 7) {
      EXPECT_EQ(r.isam2.unused_keys, std::vector<Key>{x(5)});
      EXPECT_EQ(twin.smoother().timestamps().count(x(5)), 0u);
    }
    twin.check();
  }
}

// GTSAM #1795: a key whose only factor is a prior leaves the window; GTSAM #2478: a value
// that no factor uses is refused, and the smoother is unchanged.
TEST(FixedLagCases, KeyWithOnlyAPriorAndAnUnusedValue) {
  std::mt19937 rng(2);
  SmootherTwin twin(200 * kMs, true);
  for (int k = 0; k < 6; ++k) {
    Factors f;
    f.push_back(randomPrior(rng, x(k), 3));
    if (k > 0) f.push_back(randomBetween(rng, x(k - 1), x(k), 3));
    std::vector<SmootherTwin::NewKey> keys = {{x(k), 3, true, k * 100 * kMs}};
    if (k == 1) {
      f.push_back(randomPrior(rng, y(0), 3));  // alone, with an old timestamp
      keys.push_back({y(0), 3, true, 50 * kMs});
    }
    const FixedLagResult r = twin.update(std::move(f), keys);
    ASSERT_TRUE(r.status.isOk()) << r.status.toString();
    twin.check();
  }
  EXPECT_EQ(twin.marginalized().count(y(0)), 1u);

  FixedLagSmoother& s = twin.smoother();
  const Values before = s.calculateEstimate();
  const std::size_t factors = s.factors().size();
  const auto stamps = s.timestamps();
  FactorGraph g;
  g.add(randomBetween(rng, x(5), x(6), 3));
  Values v;
  ASSERT_TRUE(v.insert(x(6), Eigen::VectorXd::Zero(3).eval()).isOk());
  ASSERT_TRUE(v.insert(y(9), Eigen::VectorXd::Zero(3).eval()).isOk());  // used by no factor
  const FixedLagResult r = s.update(std::move(g), v, {{x(6), 600 * kMs}, {y(9), 600 * kMs}});
  EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status.message().find("y9"), std::string::npos) << r.status.message();
  EXPECT_EQ(s.factors().size(), factors);
  EXPECT_EQ(s.timestamps(), stamps);
  EXPECT_EQ(s.calculateEstimate().size(), before.size());
  twin.check();
}

TEST(FixedLagCases, BadUpdatesLeaveTheSmootherUnchanged) {
  std::mt19937 rng(3);
  SmootherTwin twin(200 * kMs, false);
  for (int k = 0; k < 5; ++k) {
    Factors f;
    f.push_back(k == 0 ? randomPrior(rng, x(0), 2) : randomBetween(rng, x(k - 1), x(k), 2));
    const FixedLagResult r = twin.update(std::move(f), {{x(k), 2, true, k * 100 * kMs}});
    ASSERT_TRUE(r.status.isOk());
  }
  FixedLagSmoother& s = twin.smoother();
  const auto stamps = s.timestamps();
  const std::int64_t latest = s.latestTimestamp();
  // A timestamp for a key that is neither new nor known.
  {
    const FixedLagResult r = s.update(FactorGraph(), Values(), {{y(1), 900 * kMs}});
    EXPECT_EQ(r.status.code(), StatusCode::kNotFound);
    EXPECT_NE(r.status.message().find("y1"), std::string::npos) << r.status.message();
  }
  // Removing a slot that holds no factor (x0's prior was deleted when x0 was marginalized;
  // its slot may since hold a marginal factor, so an index past the end is used).
  {
    ASSERT_TRUE(twin.marginalized().count(x(0)));
    const FactorSlot empty = s.factors().numSlots() + 3;
    const FixedLagResult r = s.update(FactorGraph(), Values(), {}, {empty});
    EXPECT_EQ(r.status.code(), StatusCode::kNotFound);
  }
  // A factor on a key without a value, with a timestamp that would marginalize others.
  {
    FactorGraph g;
    g.add(randomBetween(rng, x(4), x(99), 2));
    const FixedLagResult r = s.update(std::move(g), Values(), {{x(4), 5000 * kMs}});
    EXPECT_EQ(r.status.code(), StatusCode::kNotFound);
  }
  // A negative lag.
  {
    s.setLag(-1);
    const FixedLagResult r = s.update(FactorGraph(), Values(), {});
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument);
    s.setLag(200 * kMs);
  }
  EXPECT_EQ(s.timestamps(), stamps);
  EXPECT_EQ(s.latestTimestamp(), latest);
  twin.check();
  // And it goes on.
  const FixedLagResult r =
      twin.update(one(randomBetween(rng, x(4), x(5), 2)), {{x(5), 2, true, 500 * kMs}});
  ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  twin.check();
}

// GTSAM #1638: the keys to marginalize are not touched by the update (which only adds an
// unrelated key far in the future), and sit wherever the first ordering put them.
TEST(FixedLagCases, KeysUntouchedByTheUpdateAreStillMarginalized) {
  std::mt19937 rng(4);
  SmootherTwin twin(10'000 * kMs, true);
  Factors f;
  f.push_back(randomPrior(rng, x(0), 3));
  std::vector<SmootherTwin::NewKey> keys;
  for (int k = 0; k < 10; ++k) {
    keys.push_back({x(k), 3, true, k * 100 * kMs});
    if (k > 0) f.push_back(randomBetween(rng, x(k - 1), x(k), 3));
    if (k > 2) f.push_back(randomLinearFactor(rng, {x(k - 3), x(k - 1), x(k)}, {3, 3, 3}, 3));
  }
  ASSERT_TRUE(twin.update(std::move(f), keys).status.isOk());
  twin.check();
  twin.smoother().setLag(450 * kMs);
  // y0 at 1 s: x0..x5 (t < 550 ms) leave; the new factor touches only y0.
  const FixedLagResult r =
      twin.update(one(randomPrior(rng, y(0), 3)), {{y(0), 3, true, 1000 * kMs}});
  ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  EXPECT_EQ(r.marginalized_keys.size(), 6u);
  twin.check();
  // Everything of the old component leaves, root clique included.
  twin.smoother().setLag(0);
  const FixedLagResult r2 =
      twin.update(one(randomPrior(rng, y(1), 3)), {{y(1), 3, true, 1100 * kMs}});
  ASSERT_TRUE(r2.status.isOk()) << r2.status.toString();
  twin.check();
  EXPECT_EQ(twin.smoother().isam2().linearizationPoint().size(), 1u);  // y1 only
}

// VO-style keyframes and side frames, so that the key leaving the window alternates between
// a keyframe of the chain and a frame hanging off it, with some side frames dropped before
// they are old; and marginalizing repeatedly out of one clique.
TEST(FixedLagCases, AlternatingKeyframeAndSideFrameMarginalization) {
  std::mt19937 rng(5);
  SmootherTwin twin(400 * kMs, true);
  std::vector<FactorSlot> side_slots;
  for (int j = 0; j < 30; ++j) {
    {
      Factors f;
      f.push_back(j == 0 ? randomPrior(rng, x(0), 2) : randomBetween(rng, x(j - 1), x(j), 2));
      if (j >= 2) f.push_back(randomLinearFactor(rng, {x(j - 2), x(j)}, {2, 2}, 1));
      std::vector<FactorSlot> remove;
      if (j % 4 == 3 && !side_slots.empty()) remove = side_slots;  // drop y(j - 1)
      const FixedLagResult r = twin.update(std::move(f), {{x(j), 2, true, j * 100 * kMs}}, remove);
      ASSERT_TRUE(r.status.isOk()) << "x" << j << ": " << r.status.toString();
      twin.check();
    }
    {
      const FixedLagResult r = twin.update(one(randomBetween(rng, x(j), y(j), 2)),
                                           {{y(j), 2, true, j * 100 * kMs + 50 * kMs}});
      ASSERT_TRUE(r.status.isOk()) << "y" << j << ": " << r.status.toString();
      side_slots = r.new_factor_slots;
      twin.check();
    }
  }
  EXPECT_GT(twin.marginalized().size(), 40u);
}

// GTSAM #1679, its trigger: a faulty frame has all its factors removed and is marginalized
// in the same update (re-stamped into the past, as a VO front end marks a frame to drop);
// and, the second case, all its factors removed while it stays in the window. Either
// way it carries no information: it is dropped (not marginalized) and nothing refers to it.
TEST(FixedLagCases, Gtsam1679RemoveEveryFactorOfAKeyAndMarginalizeIt) {
  for (bool marginalize_it : {true, false}) {
    SCOPED_TRACE(marginalize_it ? "re-stamped into the past" : "kept in the window");
    std::mt19937 rng(8);
    SmootherTwin twin(450 * kMs, true);
    for (int k = 0; k < 10; ++k) {
      Factors f;
      f.push_back(randomPrior(rng, x(k), 2));
      if (k > 0) f.push_back(randomBetween(rng, x(k - 1), x(k), 2));
      // (Not from x6 in the update that drops it: a new factor would keep it.)
      if (k > 1 && k != 8) f.push_back(randomLinearFactor(rng, {x(k - 2), x(k)}, {2, 2}, 2));
      std::vector<FactorSlot> remove;
      KeyTimestamps restamp;
      if (k == 8) {
        remove = twin.smoother().isam2().factorsOf(x(6));  // x6 is faulty: all its factors go
        ASSERT_EQ(remove.size(), 4u);
        if (marginalize_it) restamp[x(6)] = 0;
      }
      const FixedLagResult r = twin.update(std::move(f), {{x(k), 2, true, k * 100 * kMs}}, remove,
                                           restamp);
      ASSERT_TRUE(r.status.isOk()) << k << ": " << r.status.toString();
      if (k == 8) {
        EXPECT_EQ(r.isam2.unused_keys, std::vector<Key>{x(6)});
        EXPECT_EQ(std::count(r.marginalized_keys.begin(), r.marginalized_keys.end(), x(6)), 0);
        EXPECT_EQ(r.marginalized_keys, std::vector<Key>{x(3)});
      }
      twin.check();
    }
    EXPECT_EQ(twin.dropped().count(x(6)), 1u);
  }
}

// GTSAM #1680, its trigger: a VO sliding window where each new frame makes either the
// oldest keyframe leave (by a lag change) or the previous frame, when it is no keyframe (by
// re-stamping it into the past), both in the update that adds the frame. The frames are
// linked to the previous frame and to keyframes of the window, so the frame that leaves sits
// anywhere in the tree.
TEST(FixedLagCases, Gtsam1680RestampAndLagChangeInOneUpdate) {
  std::mt19937 rng(10);
  const int kWindow = 5;
  SmootherTwin twin(1000 * kMs, true);
  std::vector<int> keyframes;
  int forced = 0;
  for (int j = 0; j < 60; ++j) {
    const std::int64_t t = j * 100 * kMs;
    Factors f;
    if (j == 0) f.push_back(randomPrior(rng, x(0), 3));
    if (j > 0) f.push_back(randomBetween(rng, x(j - 1), x(j), 3));
    for (int c = 0; c < 2 && !keyframes.empty(); ++c) {
      const int kf = keyframes[rng() % keyframes.size()];
      if (kf != j - 1) f.push_back(randomLinearFactor(rng, {x(kf), x(j)}, {3, 3}, 3));
    }
    KeyTimestamps restamp;
    if (j > 0) {
      if (j == 1 || rng() % 2 == 0) {
        keyframes.push_back(j - 1);  // the previous frame is a keyframe: it stays
      } else {
        restamp[x(j - 1)] = -1;  // not a keyframe: it leaves now
      }
    }
    if (static_cast<int>(keyframes.size()) > kWindow) keyframes.erase(keyframes.begin());
    // The lag keeps exactly the keyframes of the window (and the new frame).
    const std::int64_t oldest = keyframes.empty() ? t : keyframes.front() * 100 * kMs;
    twin.smoother().setLag(t - oldest);
    const FixedLagResult r = twin.update(std::move(f), {{x(j), 3, true, t}}, {}, restamp);
    ASSERT_TRUE(r.status.isOk()) << "frame " << j << ": " << r.status.toString();
    if (r.forced_leaves) ++forced;
    for (int kf : keyframes) EXPECT_TRUE(twin.inWindow(x(kf))) << "keyframe " << kf;
    if (!restamp.empty()) {
      EXPECT_FALSE(twin.inWindow(x(j - 1)));
    }
    twin.check();
    if (::testing::Test::HasFailure()) FAIL() << "frame " << j;
  }
  EXPECT_GT(forced, 5) << "the leaving frame was never inside the tree";
}

TEST(FixedLagCases, AccessorsAndResult) {
  std::mt19937 rng(6);
  SmootherTwin twin(150 * kMs, false);
  FixedLagResult r;
  for (int k = 0; k < 4; ++k) {
    Factors f;
    f.push_back(k == 0 ? randomPrior(rng, x(0), 2) : randomBetween(rng, x(k - 1), x(k), 2));
    r = twin.update(std::move(f), {{x(k), 2, true, k * 100 * kMs}});
    ASSERT_TRUE(r.status.isOk());
  }
  FixedLagSmoother& s = twin.smoother();
  EXPECT_EQ(s.lag(), 150 * kMs);
  EXPECT_EQ(s.latestTimestamp(), 300 * kMs);
  EXPECT_EQ(s.timestamps().size(), 2u);  // x2, x3
  EXPECT_EQ(r.marginalized_keys, std::vector<Key>{x(1)});
  EXPECT_EQ(r.marginal_factor_slots.size(), 1u);
  EXPECT_EQ(r.cliques, s.isam2().bayesTree().numCliques());
  EXPECT_GE(r.seconds_total, r.seconds_update);
  EXPECT_TRUE(s.lastIsam2Result().status.isOk());
  Eigen::VectorXd v;
  EXPECT_TRUE(s.calculateEstimate(x(3), &v).isOk());
  Pose3 wrong;
  EXPECT_EQ(s.calculateEstimate(x(3), &wrong).code(), StatusCode::kWrongType);
  EXPECT_EQ(s.calculateEstimate(x(0), &v).code(), StatusCode::kNotFound);
  Eigen::MatrixXd cov;
  EXPECT_EQ(s.marginalCovariance(x(0), &cov).code(), StatusCode::kNotFound);
  s.setLag(1000 * kMs);
  EXPECT_EQ(s.lag(), 1000 * kMs);
}

// The three marginal linearizations: with kFrozen the keys a marginal factor touches keep
// their linearization point; with kFree and kFej they relinearize, and under kFej their first
// estimate stays the point the first marginal took them at. C (no timestamp, poorly
// initialized) is linked to every pose, so every marginal factor touches it.
TEST(FixedLagCases, MarginalKeysKeepTheirLinearizationPoint) {
  for (MarginalLinearization policy : {MarginalLinearization::kFrozen,
                                       MarginalLinearization::kFree, MarginalLinearization::kFej}) {
    SCOPED_TRACE(toString(policy));
    FixedLagSmootherOptions o;
    o.lag_ns = 250 * kMs;
    o.marginal_linearization = policy;
    o.isam2.relinearize_threshold = 1e-9;
    FixedLagSmoother s(o);
    std::mt19937 rng(7);
    const NoiseModel odo = NoiseModel::isotropic(6, 0.05).value();
    const Key C('c', 0);
    Pose3 truth;
    std::vector<Pose3> theta_c;  // θ of C after each update with a marginal factor on it
    std::vector<Pose3> first_c;  // and its first estimate (kFej)
    for (int k = 0; k < 12; ++k) {
      FactorGraph g;
      Values v;
      Pose3::Tangent step;
      step << 0.1, 0.0, 0.05, 1.0, 0.0, 0.0;
      const Pose3 next = truth.boxplus(step);
      if (k == 0) {
        g.emplace<PriorFactor<Pose3>>(X(0), truth, NoiseModel::isotropic(6, 1e-3).value());
        g.emplace<PriorFactor<Pose3>>(C, Pose3(), NoiseModel::isotropic(6, 1.0).value());
        ASSERT_TRUE(v.insert(C, Pose3().boxplus(randomVector<6>(rng, 0.3))).isOk());
      } else {
        g.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), truth.inverse() * next, odo);
        truth = next;
      }
      g.emplace<BetweenFactor<Pose3>>(C, X(k), truth, odo);
      ASSERT_TRUE(v.insert(X(k), truth.boxplus(randomVector<6>(rng, 0.2))).isOk());
      const FixedLagResult r = s.update(std::move(g), v, {{X(k), k * 100 * kMs}});
      ASSERT_TRUE(r.status.isOk()) << r.status.toString();
      EXPECT_EQ(s.isam2().checkInvariants(), "");
      if (!r.marginal_factor_slots.empty() || !theta_c.empty()) {
        theta_c.push_back(s.isam2().linearizationPoint().at<Pose3>(C));
        if (policy == MarginalLinearization::kFej) {
          first_c.push_back(s.firstEstimates().at<Pose3>(C));
        } else {
          EXPECT_TRUE(s.firstEstimates().empty());
        }
      }
    }
    ASSERT_GE(theta_c.size(), 5u);
    double largest = 0.0;
    for (const Pose3& t : theta_c) largest = std::max(largest, t.boxminus(theta_c.front()).norm());
    if (policy == MarginalLinearization::kFrozen) {
      EXPECT_LT(largest, 1e-15) << "a key of a marginal factor was relinearized";
    } else {
      EXPECT_GT(largest, 1e-6) << "C never relinearized";
    }
    if (policy == MarginalLinearization::kFej) {
      // The first estimate is θ of the update that first marginalized onto C, bit for bit,
      // and it stays there while C moves.
      ASSERT_EQ(first_c.size(), theta_c.size());
      for (const Pose3& f : first_c) {
        EXPECT_TRUE(identical(Value(f), Value(theta_c.front())));
      }
    }
  }
}

}  // namespace
}  // namespace canopy::test
