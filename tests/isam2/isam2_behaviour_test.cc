// Isam2 behaviour beyond "equals batch": removing and re-adding factors, bounded slot
// numbers, locality of the re-eliminated top (chain and loop closure), constraint groups in
// the resulting tree, bad input that must leave the solver exactly as it was, and the
// contents of Isam2Result (detailed flags, counts, unused keys, nonlinear errors).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <unordered_set>

#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "tests/isam2/linear_reference.h"
#include "tests/isam2/pose_graph_feed.h"

namespace canopy {
namespace {

using test::LinearReference;
using test::LinearSpec;
using test::LinearStream;
using test::LinearStreamOptions;
using test::LinearUpdate;
using test::maxAbs;

// ---- helpers ------------------------------------------------------------------------------

bool sameValue(const Value& a, const Value& b) {
  if (a.index() != b.index()) return false;
  if (const auto* v = std::get_if<Eigen::VectorXd>(&a)) {
    const auto& w = std::get<Eigen::VectorXd>(b);
    return v->size() == w.size() && *v == w;
  }
  if (const auto* p = std::get_if<Pose3>(&a)) return p->matrix() == std::get<Pose3>(b).matrix();
  return false;
}

::testing::AssertionResult sameValues(const Values& a, const Values& b) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << a.size() << " vs " << b.size() << " values";
  for (const auto& [key, value] : a) {
    const Value* other = b.findValue(key);
    if (other == nullptr) return ::testing::AssertionFailure() << key << " missing";
    if (!sameValue(value, *other)) return ::testing::AssertionFailure() << key << " differs";
  }
  return ::testing::AssertionSuccess();
}

// Everything observable about a solver, to check that a failed update changed nothing.
struct Snapshot {
  Values estimate;
  Values theta;
  std::map<Key, Eigen::VectorXd> delta;
  std::size_t factors = 0;
  std::size_t slots = 0;
  int cliques = 0;
  std::map<Key, Eigen::MatrixXd> conditionals;  // by each clique's first frontal
  std::map<Key, const Clique*> clique_of;
};

Snapshot snapshot(const Isam2& isam) {
  Snapshot s;
  s.estimate = isam.calculateEstimate();
  s.theta = isam.linearizationPoint();
  for (const auto& [k, d] : isam.delta()) s.delta[k] = d;
  s.factors = isam.factors().size();
  s.slots = isam.factors().numSlots();
  s.cliques = isam.bayesTree().numCliques();
  for (const Clique* c : isam.bayesTree().cliquesTopDown()) {
    s.conditionals[c->frontal(0)] = c->conditional.matrix();
    for (int i = 0; i < c->numFrontals(); ++i) s.clique_of[c->frontal(i)] = c;
  }
  return s;
}

void expectUnchanged(const Snapshot& before, const Isam2& isam, const std::string& what) {
  SCOPED_TRACE(what);
  const Snapshot after = snapshot(isam);
  EXPECT_TRUE(sameValues(before.estimate, after.estimate));
  EXPECT_TRUE(sameValues(before.theta, after.theta));
  EXPECT_EQ(before.delta.size(), after.delta.size());
  for (const auto& [k, d] : before.delta) {
    auto it = after.delta.find(k);
    ASSERT_NE(it, after.delta.end()) << k;
    EXPECT_TRUE(it->second.size() == d.size() && it->second == d) << "δ of " << k;
  }
  EXPECT_EQ(before.factors, after.factors);
  EXPECT_EQ(before.slots, after.slots);
  EXPECT_EQ(before.cliques, after.cliques);
  EXPECT_EQ(before.clique_of, after.clique_of);
  EXPECT_EQ(before.conditionals.size(), after.conditionals.size());
  for (const auto& [k, C] : before.conditionals) {
    auto it = after.conditionals.find(k);
    ASSERT_NE(it, after.conditionals.end()) << k;
    EXPECT_TRUE(it->second.rows() == C.rows() && it->second.cols() == C.cols() && it->second == C) << k;
  }
  EXPECT_EQ(isam.bayesTree().checkInvariants(), "");
}

// A solver fed by a LinearStream, with its slot map, checked against the dense reference.
struct LinearRig {
  std::mt19937 rng{7};
  LinearStream stream;
  Isam2 isam;
  std::map<int, FactorSlot> slots;

  explicit LinearRig(const Isam2Options& options, LinearStreamOptions so = LinearStreamOptions())
      : stream(&rng, so), isam(options) {}

  Isam2Result step() {
    const LinearUpdate u = stream.next();
    return apply(u);
  }
  Isam2Result apply(const LinearUpdate& u, const Isam2UpdateParams* extra = nullptr) {
    Isam2UpdateParams params;
    if (extra != nullptr) params = *extra;
    for (int id : u.removed_ids) params.remove_factor_slots.push_back(slots.at(id));
    for (const auto& [k, g] : u.constrained) params.constrained_keys[k] = g;
    Isam2Result r = isam.update(stream.graphOf(u), u.new_values, params);
    EXPECT_TRUE(r.status.isOk()) << r.status.toString();
    if (r.status.isOk()) {
      for (int id : u.removed_ids) slots.erase(id);
      for (std::size_t i = 0; i < u.new_ids.size() && i < r.new_factor_slots.size(); ++i) {
        slots[u.new_ids[i]] = r.new_factor_slots[i];
      }
      stream.commit(u);
    }
    return r;
  }
  // calculateEstimate (or the best estimate) equals the least-squares solution.
  void expectMatchesReference(bool best, double tol = 1e-9) const {
    const LinearReference ref(stream.liveSpecs(), stream.dims());
    const Values est = best ? isam.calculateBestEstimate() : isam.calculateEstimate();
    EXPECT_EQ(est.size(), ref.keys().size());
    for (Key k : ref.keys()) EXPECT_LT(maxAbs(test::valueOf(est, k) - ref.solution(k)), tol) << k;
  }
};

Isam2Options exactOptions() {
  Isam2Options o;
  o.wildfire_threshold = 0.0;
  return o;
}

// ---- removal and re-adding ----------------------------------------------------------------

TEST(Isam2Behaviour, RemovingThenReAddingEquivalentFactorsRestoresTheEstimate) {
  for (bool exact : {true, false}) {
    SCOPED_TRACE(exact ? "wildfire 0" : "default options");
    LinearRig rig(exact ? exactOptions() : Isam2Options());
    for (int i = 0; i < 30; ++i) rig.step();
    const Values before = exact ? rig.isam.calculateEstimate() : rig.isam.calculateBestEstimate();
    // Remove up to six factors (keeping the problem well posed).
    LinearUpdate removal;
    std::vector<int> live(rig.stream.live().begin(), rig.stream.live().end());
    std::shuffle(live.begin(), live.end(), rig.rng);
    for (int id : live) {
      std::vector<int> trial = removal.removed_ids;
      trial.push_back(id);
      if (rig.stream.wellPosedWithout(trial, {})) removal.removed_ids = trial;
      if (removal.removed_ids.size() == 6) break;
    }
    ASSERT_GE(removal.removed_ids.size(), 3u);
    std::vector<LinearSpec> removed_specs;
    for (int id : removal.removed_ids) removed_specs.push_back(rig.stream.spec(id));
    ASSERT_TRUE(rig.apply(removal).status.isOk());
    rig.expectMatchesReference(!exact);
    const Values without = rig.isam.calculateBestEstimate();
    double moved = 0.0;
    for (const auto& [key, value] : before) {
      moved = std::max(moved, maxAbs(test::valueOf(without, key) - std::get<Eigen::VectorXd>(value)));
    }
    EXPECT_GT(moved, 1e-3) << "the removals should matter";
    // Re-add equivalent factors (new objects, same measurements and noise).
    LinearUpdate readd;
    for (const LinearSpec& s : removed_specs) readd.new_ids.push_back(rig.stream.registerSpec(s));
    ASSERT_TRUE(rig.apply(readd).status.isOk());
    const Values after = exact ? rig.isam.calculateEstimate() : rig.isam.calculateBestEstimate();
    ASSERT_EQ(after.size(), before.size());
    for (const auto& [key, value] : before) {
      EXPECT_LT(maxAbs(test::valueOf(after, key) - std::get<Eigen::VectorXd>(value)), 1e-9) << key;
    }
    EXPECT_EQ(rig.isam.bayesTree().checkInvariants(), "");
  }
}

// ---- slot reuse ---------------------------------------------------------------------------

TEST(Isam2Behaviour, SlotReuseKeepsSlotNumbersBounded) {
  for (bool reuse : {true, false}) {
    SCOPED_TRACE(reuse ? "find_unused_factor_slots" : "no slot reuse");
    Isam2Options options = exactOptions();
    options.find_unused_factor_slots = reuse;
    LinearStreamOptions so;
    so.p_remove = 0.0;
    so.p_loop = 0.0;
    so.p_constrain = 0.0;
    so.p_no_new = 0.0;
    LinearRig rig(options, so);
    for (int i = 0; i < 15; ++i) rig.step();
    // Loop closures: these are the factors that will be cycled.
    std::vector<int> loops;
    auto randomLoop = [&]() {
      for (;;) {
        const auto& vars = rig.stream.variables();
        const Key a = vars[rig.rng() % vars.size()], b = vars[rig.rng() % vars.size()];
        if (a != b && rig.stream.dims().at(a) == rig.stream.dims().at(b)) {
          return rig.stream.registerSpec(rig.stream.randomBetween(a, b));
        }
      }
    };
    LinearUpdate add;
    for (int i = 0; i < 10; ++i) add.new_ids.push_back(randomLoop());
    ASSERT_TRUE(rig.apply(add).status.isOk());
    loops = add.new_ids;
    const std::size_t slots0 = rig.isam.factors().numSlots();
    const std::size_t size0 = rig.isam.factors().size();
    for (int cycle = 0; cycle < 100; ++cycle) {
      LinearUpdate u;
      std::shuffle(loops.begin(), loops.end(), rig.rng);
      std::set<FactorSlot> freed;
      for (int r = 0; r < 3; ++r) {
        u.removed_ids.push_back(loops.back());
        freed.insert(rig.slots.at(loops.back()));
        loops.pop_back();
      }
      for (int r = 0; r < 3; ++r) u.new_ids.push_back(randomLoop());
      const Isam2Result res = rig.apply(u);
      ASSERT_TRUE(res.status.isOk());
      loops.insert(loops.end(), u.new_ids.begin(), u.new_ids.end());
      ASSERT_EQ(res.new_factor_slots.size(), 3u);
      if (reuse) {
        // The new factors take exactly the freed slots.
        EXPECT_EQ(std::set<FactorSlot>(res.new_factor_slots.begin(), res.new_factor_slots.end()), freed)
            << "cycle " << cycle;
      }
      EXPECT_EQ(rig.isam.factors().size(), size0);
    }
    if (reuse) {
      EXPECT_EQ(rig.isam.factors().numSlots(), slots0);
    } else {
      EXPECT_EQ(rig.isam.factors().numSlots(), slots0 + 300);
    }
    rig.expectMatchesReference(false);
    EXPECT_EQ(rig.isam.bayesTree().checkInvariants(), "");
  }
}

// ---- locality -----------------------------------------------------------------------------

struct PoseChain {
  std::mt19937 rng{7};
  Isam2 isam;
  std::vector<Pose3> odometry;  // odometry[k]: X(k) → X(k+1)
  long length = 0;              // poses so far
  NoiseModel noise = NoiseModel::diagonal((Eigen::VectorXd(6) << 0.01, 0.01, 0.01, 0.05, 0.05, 0.05).finished()).value();

  explicit PoseChain(const Isam2Options& o) : isam(o) {
    FactorGraph g;
    g.emplace<PriorFactor<Pose3>>(X(0), Pose3(), noise);
    Values v;
    EXPECT_TRUE(v.insert(X(0), Pose3()).isOk());
    EXPECT_TRUE(isam.update(std::move(g), v).status.isOk());
    length = 1;
  }
  // Appends one pose with an odometry factor, initialized by composing the measurement.
  Isam2Result append() {
    const Pose3 T = Pose3::exp((Eigen::Matrix<double, 6, 1>() << test::randomVector<3>(rng, 0.1),
                                test::randomVector<3>(rng, 1.0)).finished());
    FactorGraph g;
    g.emplace<BetweenFactor<Pose3>>(X(length - 1), X(length), T, noise);
    Values v;
    EXPECT_TRUE(v.insert(X(length), test::estimateOf(isam, X(length - 1)) * T).isOk());
    const Isam2Result r = isam.update(std::move(g), v);
    EXPECT_TRUE(r.status.isOk()) << r.status.toString();
    ++length;
    return r;
  }
};

// Cliques on the paths from the cliques of `keys` to their roots.
std::set<const Clique*> pathsToRoot(const BayesTree& tree, const std::vector<Key>& keys) {
  std::set<const Clique*> out;
  for (Key k : keys) {
    for (const Clique* c = tree.cliqueOf(k); c != nullptr; c = c->parent) out.insert(c);
  }
  return out;
}

TEST(Isam2Behaviour, AppendingToAChainReEliminatesABoundedTop) {
  PoseChain chain{Isam2Options()};
  double sum200 = 0.0, sum2000 = 0.0;
  int n200 = 0, n2000 = 0, worst = 0, worst_vars = 0;
  while (chain.length < 2000) {
    const Isam2Result r = chain.append();
    ASSERT_TRUE(r.status.isOk());
    worst = std::max(worst, r.cliques_reeliminated);
    worst_vars = std::max(worst_vars, r.variables_reeliminated);
    if (chain.length > 190 && chain.length <= 200) {
      sum200 += r.cliques_reeliminated;
      ++n200;
    }
    if (chain.length > 1990) {
      sum2000 += r.cliques_reeliminated;
      ++n2000;
    }
  }
  const double mean200 = sum200 / n200, mean2000 = sum2000 / n2000;
  std::cout << "  cliques re-eliminated per append: " << mean200 << " at length 200, " << mean2000
            << " at 2000 (worst " << worst << ", worst variables " << worst_vars << "), "
            << chain.isam.bayesTree().numCliques() << " cliques\n";
  EXPECT_LE(worst, 4);
  EXPECT_LE(worst_vars, 6);
  EXPECT_LE(std::abs(mean200 - mean2000), 0.5);
  EXPECT_GT(chain.isam.bayesTree().numCliques(), 500);
  EXPECT_EQ(chain.isam.bayesTree().checkInvariants(), "");
}

// A loop closure X(k) - newest must re-eliminate the cliques on the two paths to the root
// and nothing else: the other cliques survive untouched (same object, same conditional).
void closeLoopAndCheckLocality(PoseChain* chain, long k) {
  SCOPED_TRACE("loop closure x" + std::to_string(k) + " - newest");
  Isam2& isam = chain->isam;
  const Key a = X(k), b = X(chain->length - 1);
  const BayesTree& tree = isam.bayesTree();
  const std::set<const Clique*> top = pathsToRoot(tree, {a, b});
  std::set<Key> top_keys;
  for (const Clique* c : top)
    for (int i = 0; i < c->numFrontals(); ++i) top_keys.insert(c->frontal(i));
  std::map<Key, std::pair<const Clique*, Eigen::MatrixXd>> kept;  // first frontal → clique
  for (const Clique* c : tree.cliquesTopDown()) {
    if (top.count(c) == 0) kept[c->frontal(0)] = {c, c->conditional.matrix()};
  }
  const int cliques_before = tree.numCliques();
  // A measurement consistent with the estimate, so that no variable needs relinearizing.
  const Pose3 T = test::estimateOf(isam, a).inverse() * test::estimateOf(isam, b);
  FactorGraph g;
  g.emplace<BetweenFactor<Pose3>>(a, b, T, chain->noise);
  const Isam2Result r = isam.update(std::move(g), Values());
  ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  EXPECT_EQ(r.variables_relinearized, 0);
  EXPECT_EQ(r.variables_reeliminated, static_cast<int>(top_keys.size()));
  std::set<Key> reeliminated;
  for (const auto& [key, d] : r.detail)
    if (d.reeliminated) reeliminated.insert(key);
  EXPECT_EQ(reeliminated, top_keys);
  int survived = 0;
  for (const auto& [key, saved] : kept) {
    const Clique* now = tree.cliqueOf(key);
    EXPECT_EQ(now, saved.first) << "clique of " << key << " was rebuilt";
    if (now == saved.first) {
      ++survived;
      EXPECT_TRUE(now->conditional.matrix() == saved.second) << "conditional of " << key << " changed";
    }
  }
  EXPECT_EQ(survived, static_cast<int>(kept.size()));
  // The tree lost the old top and gained the new one.
  EXPECT_EQ(r.cliques, tree.numCliques());
  EXPECT_EQ(r.cliques, cliques_before - static_cast<int>(top.size()) + r.cliques_reeliminated);
  // The re-eliminated variables form a different number of cliques: the loop's variables are
  // re-ordered and eliminated afresh (a cycle gives cliques of three, merged where a
  // separator allows), so |new top| need not equal |old top|.
  std::cout << "  loop x" << k << ": old top " << top.size() << " cliques / " << top_keys.size()
            << " variables, re-eliminated into " << r.cliques_reeliminated << " cliques\n";
  EXPECT_LE(r.cliques_reeliminated, static_cast<int>(top_keys.size()));
  EXPECT_EQ(tree.checkInvariants(), "");
}

TEST(Isam2Behaviour, LoopClosureReEliminatesOnlyThePathsToTheRoot) {
  Isam2Options o;
  o.enable_detailed_results = true;
  PoseChain chain(o);
  while (chain.length < 2000) ASSERT_TRUE(chain.append().status.isOk());
  closeLoopAndCheckLocality(&chain, 1990);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(chain.append().status.isOk());
  closeLoopAndCheckLocality(&chain, 1900);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(chain.append().status.isOk());
  closeLoopAndCheckLocality(&chain, 1000);
}

// ---- constraint groups --------------------------------------------------------------------

// In the tree, no key of a lower group may be eliminated after a key of a higher group on
// the same root path: not in an ancestor clique, nor later among the same clique's frontals.
::testing::AssertionResult groupsRespected(const BayesTree& tree, const std::unordered_map<Key, int>& group) {
  for (const Clique* c : tree.cliquesTopDown()) {
    for (int i = 0; i < c->numFrontals(); ++i) {
      const auto gp = group.find(c->frontal(i));
      if (gp == group.end()) continue;
      auto check = [&](Key q, const char* where) -> ::testing::AssertionResult {
        const auto gq = group.find(q);
        if (gq != group.end() && gq->second < gp->second) {
          return ::testing::AssertionFailure() << q << " (group " << gq->second << ") is eliminated after "
                                               << c->frontal(i) << " (group " << gp->second << "): " << where;
        }
        return ::testing::AssertionSuccess();
      };
      for (int j = i + 1; j < c->numFrontals(); ++j) {
        auto r = check(c->frontal(j), "same clique");
        if (!r) return r;
      }
      for (const Clique* a = c->parent; a != nullptr; a = a->parent) {
        for (int j = 0; j < a->numFrontals(); ++j) {
          auto r = check(a->frontal(j), "ancestor clique");
          if (!r) return r;
        }
      }
    }
  }
  return ::testing::AssertionSuccess();
}

TEST(Isam2Behaviour, ConstrainedGroupsOrderTheWholeTreeWhenEverythingIsReEliminated) {
  // A whole random problem in one update, every key in group 0, 1 or 2.
  std::mt19937 rng(7);
  LinearStreamOptions so;
  so.p_remove = 0.0;
  so.p_constrain = 0.0;
  LinearStream stream(&rng, so);
  LinearUpdate all;
  for (int i = 0; i < 30; ++i) {
    const LinearUpdate u = stream.next();
    all.new_ids.insert(all.new_ids.end(), u.new_ids.begin(), u.new_ids.end());
    for (const auto& [k, v] : u.new_values) all.new_values.insertOrAssign(k, v);
    stream.commit(u);
  }
  std::unordered_map<Key, int> group;
  for (Key k : stream.variables()) group[k] = static_cast<int>(rng() % 3);
  Isam2 isam(exactOptions());
  Isam2UpdateParams params;
  params.constrained_keys = group;
  const Isam2Result r = isam.update(stream.graphOf(all), all.new_values, params);
  ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  EXPECT_TRUE(groupsRespected(isam.bayesTree(), group));
  // A later update re-eliminating everything with new groups (two groups only).
  for (Key k : stream.variables()) group[k] = static_cast<int>(rng() % 2);
  Isam2UpdateParams again;
  again.constrained_keys = group;
  again.extra_reelim_keys = stream.variables();
  const Isam2Result r2 = isam.update(FactorGraph(), Values(), again);
  ASSERT_TRUE(r2.status.isOk()) << r2.status.toString();
  EXPECT_EQ(r2.variables_reeliminated, static_cast<int>(stream.variables().size()));
  EXPECT_TRUE(groupsRespected(isam.bayesTree(), group));
  EXPECT_EQ(isam.bayesTree().checkInvariants(), "");
  // The ordering changes the factorization, not the answer.
  const LinearReference ref(stream.liveSpecs(), stream.dims());
  const Values est = isam.calculateEstimate();
  for (Key k : ref.keys()) EXPECT_LT(maxAbs(test::valueOf(est, k) - ref.solution(k)), 1e-9) << k;
}

TEST(Isam2Behaviour, ConstrainedGroupsOrderTheReEliminatedTop) {
  // Incremental updates with groups on a few keys: among the re-eliminated variables of
  // each update, the groups are respected.
  Isam2Options o = exactOptions();
  o.enable_detailed_results = true;
  LinearStreamOptions so;
  so.p_constrain = 0.8;
  LinearRig rig(o, so);
  int checked = 0;
  for (int step = 0; step < 60; ++step) {
    const LinearUpdate u = rig.stream.next();
    const Isam2Result r = rig.apply(u);
    ASSERT_TRUE(r.status.isOk());
    std::unordered_map<Key, int> in_top;
    for (const auto& [k, g] : u.constrained) {
      auto it = r.detail.find(k);
      if (it != r.detail.end() && it->second.reeliminated) in_top[k] = g;
    }
    if (in_top.size() >= 2) ++checked;
    EXPECT_TRUE(groupsRespected(rig.isam.bayesTree(), in_top)) << "update " << step;
  }
  EXPECT_GT(checked, 10);
  rig.expectMatchesReference(false);
}

// ---- bad input ----------------------------------------------------------------------------

NoiseModel randomNoise(std::mt19937& rng, int d) {
  return NoiseModel::fromInformation(test::randomSpd(rng, d)).value();
}

struct BadUpdate {
  std::string what;
  StatusCode expected;
  std::function<Isam2Result(Isam2&)> run;
  std::string must_name;  // a key or slot the message must mention ("" = no check)
};

TEST(Isam2Behaviour, BadInputLeavesTheSolverExactlyAsItWas) {
  for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
    SCOPED_TRACE(fac == Factorization::kCholesky ? "Cholesky" : "QR");
    // Relinearize everything at every update, so that a failing update has relinearized
    // variables (and new values) to undo.
    Isam2Options options = exactOptions();
    options.factorization = fac;
    options.relinearize_threshold = 0.0;
    options.relinearize_skip = 1;
    options.evaluate_nonlinear_error = true;
    LinearRig rig(options);
    for (int i = 0; i < 15; ++i) ASSERT_TRUE(rig.step().status.isOk());
    // Empty one slot (removal only), to have an empty slot inside the range.
    FactorSlot empty_slot = 0;
    {
      LinearUpdate u;
      for (int id : rig.stream.live()) {
        if (rig.stream.wellPosedWithout({id}, {})) {
          u.removed_ids.push_back(id);
          break;
        }
      }
      ASSERT_EQ(u.removed_ids.size(), 1u);
      empty_slot = rig.slots.at(u.removed_ids[0]);
      ASSERT_TRUE(rig.apply(u).status.isOk());
      ASSERT_EQ(rig.isam.factors().at(empty_slot), nullptr);
      ASSERT_LT(empty_slot, rig.isam.factors().numSlots());
    }
    const Key existing3 = [&] {
      for (Key k : rig.stream.variables())
        if (rig.stream.dims().at(k) == 3) return k;
      return Key();
    }();
    ASSERT_EQ(rig.stream.dims().at(existing3), 3);
    std::mt19937& rng = rig.rng;
    const FactorSlot live_slot = rig.slots.begin()->second;
    const Eigen::VectorXd zero3 = Eigen::VectorXd::Zero(3);
    auto prior = [&](Key k, const Eigen::VectorXd& z) {
      return std::make_unique<VectorPriorFactor>(k, z, randomNoise(rng, static_cast<int>(z.size())));
    };
    auto between = [&](Key a, Key b, const NoiseModel& n) {
      return std::make_unique<VectorBetweenFactor>(a, b, Eigen::VectorXd::Ones(n.dim()), n);
    };
    std::vector<BadUpdate> bad;
    bad.push_back({"a new factor on a key with no value", StatusCode::kNotFound, [&](Isam2& isam) {
                     FactorGraph g;
                     g.add(prior(Key('u', 2), zero3));  // valid, with its value
                     g.add(prior(Key('u', 1), zero3));  // u1 has no value
                     Values v;
                     EXPECT_TRUE(v.insert(Key('u', 2), zero3).isOk());
                     return isam.update(std::move(g), v);
                   }, "u1"});
    bad.push_back({"removing a slot out of range", StatusCode::kNotFound, [&](Isam2& isam) {
                     Isam2UpdateParams p;
                     p.remove_factor_slots = {isam.factors().numSlots() + 5};
                     return isam.update(FactorGraph(), Values(), p);
                   }, ""});
    bad.push_back({"removing an empty slot", StatusCode::kNotFound, [&](Isam2& isam) {
                     Isam2UpdateParams p;
                     p.remove_factor_slots = {empty_slot};
                     FactorGraph g;
                     g.add(prior(existing3, zero3));
                     return isam.update(std::move(g), Values(), p);
                   }, std::to_string(empty_slot)});
    bad.push_back({"removing a slot twice", StatusCode::kInvalidArgument, [&](Isam2& isam) {
                     Isam2UpdateParams p;
                     p.remove_factor_slots = {live_slot, live_slot};
                     return isam.update(FactorGraph(), Values(), p);
                   }, ""});
    bad.push_back({"a new value no factor uses", StatusCode::kInvalidArgument, [&](Isam2& isam) {
                     FactorGraph g;
                     g.add(prior(existing3, zero3));
                     Values v;
                     EXPECT_TRUE(v.insert(Key('u', 3), zero3).isOk());
                     return isam.update(std::move(g), v);
                   }, "u3"});
    bad.push_back({"a new value for a key the solver has", StatusCode::kAlreadyExists, [&](Isam2& isam) {
                     FactorGraph g;
                     g.add(prior(existing3, zero3));
                     Values v;
                     EXPECT_TRUE(v.insert(existing3, zero3).isOk());
                     return isam.update(std::move(g), v);
                   }, existing3.toString()});
    bad.push_back({"a negative constraint group", StatusCode::kInvalidArgument, [&](Isam2& isam) {
                     Isam2UpdateParams p;
                     p.constrained_keys[existing3] = -1;
                     FactorGraph g;
                     g.add(prior(existing3, zero3));
                     return isam.update(std::move(g), Values(), p);
                   }, ""});
    bad.push_back({"a non-finite measurement", StatusCode::kNonFinite, [&](Isam2& isam) {
                     FactorGraph g;
                     g.add(prior(existing3, Eigen::VectorXd::Constant(3, std::nan(""))));
                     return isam.update(std::move(g), Values());
                   }, ""});
    bad.push_back({"a factor of the wrong size for its key", StatusCode::kInvalidArgument, [&](Isam2& isam) {
                     FactorGraph g;
                     g.add(prior(existing3, Eigen::VectorXd::Zero(6)));
                     return isam.update(std::move(g), Values());
                   }, existing3.toString()});
    for (bool unit_noise : {true, false}) {
      bad.push_back({std::string("two new variables tied only to each other (") +
                         (unit_noise ? "unit" : "random") + " noise)",
                     StatusCode::kNotPositiveDefinite, [&, unit_noise](Isam2& isam) {
                       const Key a('u', 4), b('u', 5);
                       FactorGraph g;
                       g.add(between(a, b, unit_noise ? NoiseModel::unit(3) : randomNoise(rng, 3)));
                       g.add(prior(existing3, zero3));  // and a valid factor on an old key
                       Values v;
                       EXPECT_TRUE(v.insert(a, zero3).isOk());
                       EXPECT_TRUE(v.insert(b, Eigen::VectorXd::Ones(3).eval()).isOk());
                       return isam.update(std::move(g), v);
                     }, "u"});
    }
    for (const BadUpdate& b : bad) {
      const Snapshot before = snapshot(rig.isam);
      const Isam2Result r = b.run(rig.isam);
      EXPECT_EQ(r.status.code(), b.expected) << b.what << ": " << r.status.toString();
      if (!b.must_name.empty()) {
        EXPECT_NE(r.status.message().find(b.must_name), std::string::npos)
            << b.what << ": message does not name " << b.must_name << ": " << r.status.message();
      }
      EXPECT_TRUE(r.new_factor_slots.empty()) << b.what;
      expectUnchanged(before, rig.isam, b.what);
    }
    // A following valid update still works and is exact.
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(rig.step().status.isOk());
    rig.expectMatchesReference(false);
  }
}

TEST(Isam2Behaviour, UnanchoredCycleOfNewVariablesIsNotPositiveDefinite) {
  // Three new 3-vectors tied only by relative factors around a cycle (random noise): their
  // common translation is free. Rounding hides the zero pivot from a plain Cholesky now and
  // then (see clique_elimination_test.cc), so try many draws; every one must be refused and
  // leave the solver as it was.
  std::mt19937 rng(7);
  for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
    SCOPED_TRACE(fac == Factorization::kCholesky ? "Cholesky" : "QR");
    Isam2Options options = exactOptions();
    options.factorization = fac;
    Isam2 isam(options);
    {
      FactorGraph g;
      g.emplace<VectorPriorFactor>(Key('u', 0), Eigen::VectorXd::Zero(3), randomNoise(rng, 3));
      Values v;
      ASSERT_TRUE(v.insert(Key('u', 0), Eigen::VectorXd::Ones(3).eval()).isOk());
      ASSERT_TRUE(isam.update(std::move(g), v).status.isOk());
    }
    int undetected = 0;
    for (int trial = 0; trial < 150; ++trial) {
      const Snapshot before = snapshot(isam);
      const Key k[3] = {Key('c', 3 * trial), Key('c', 3 * trial + 1), Key('c', 3 * trial + 2)};
      FactorGraph g;
      Values v;
      for (int i = 0; i < 3; ++i) {
        const NoiseModel n = NoiseModel::fromInformation(test::randomSpd(rng, 3, 0.01, 100.0)).value();
        g.emplace<VectorBetweenFactor>(k[i], k[(i + 1) % 3], test::randomVectorX(rng, 3), n);
        EXPECT_TRUE(v.insert(k[i], test::randomVectorX(rng, 3)).isOk());
      }
      const Isam2Result r = isam.update(std::move(g), v);
      if (r.status.code() == StatusCode::kNotPositiveDefinite) {
        expectUnchanged(before, isam, "trial " + std::to_string(trial));
        continue;
      }
      ++undetected;
      if (r.status.isOk()) {
        double largest = 0.0;
        for (Key key : k) largest = std::max(largest, maxAbs(isam.delta().at(key)));
        Eigen::MatrixXd cov;
        const bool has_cov = isam.marginalCovariance(k[0], &cov).isOk();
        ADD_FAILURE() << "trial " << trial << ": a singular update was accepted; largest |δ| of the "
                      << "cycle " << largest << ", largest marginal variance of " << k[0] << " "
                      << (has_cov ? cov.diagonal().maxCoeff() : -1.0);
        break;  // the solver now holds the singular system
      }
      ADD_FAILURE() << "trial " << trial << ": " << r.status.toString();
    }
    EXPECT_EQ(undetected, 0);
  }
}

TEST(Isam2Behaviour, RemovingTheOnlyAnchorIsNotPositiveDefiniteAndChangesNothing) {
  std::mt19937 rng(7);
  for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
    for (bool unit_noise : {true, false}) {
      SCOPED_TRACE(std::string(fac == Factorization::kCholesky ? "Cholesky" : "QR") +
                   (unit_noise ? ", unit noise" : ", random noise"));
      // A chain of 3-vectors u0 - u1 - ... - u5 anchored by one prior on u0.
      Isam2Options options = exactOptions();
      options.factorization = fac;
      Isam2 isam(options);
      FactorGraph g;
      Values v;
      auto noise = [&] { return unit_noise ? NoiseModel::unit(3) : randomNoise(rng, 3); };
      g.emplace<VectorPriorFactor>(Key('u', 0), test::randomVectorX(rng, 3), noise());
      for (int i = 0; i < 6; ++i) {
        EXPECT_TRUE(v.insert(Key('u', i), test::randomVectorX(rng, 3)).isOk());
        if (i > 0) g.emplace<VectorBetweenFactor>(Key('u', i - 1), Key('u', i), test::randomVectorX(rng, 3), noise());
      }
      const Isam2Result first = isam.update(std::move(g), v);
      ASSERT_TRUE(first.status.isOk()) << first.status.toString();
      ASSERT_EQ(first.new_factor_slots.size(), 6u);
      const Snapshot before = snapshot(isam);
      Isam2UpdateParams p;
      p.remove_factor_slots = {first.new_factor_slots[0]};
      const Isam2Result r = isam.update(FactorGraph(), Values(), p);
      EXPECT_EQ(r.status.code(), StatusCode::kNotPositiveDefinite) << r.status.toString();
      expectUnchanged(before, isam, "removing the prior");
    }
  }
}

TEST(Isam2Behaviour, RemovingThePriorOfAPoseChainIsNotPositiveDefinite) {
  for (Factorization fac : {Factorization::kCholesky, Factorization::kQr}) {
    SCOPED_TRACE(fac == Factorization::kCholesky ? "Cholesky" : "QR");
    Isam2Options o;
    o.factorization = fac;
    PoseChain chain(o);
    for (int i = 0; i < 20; ++i) ASSERT_TRUE(chain.append().status.isOk());
    const std::vector<FactorSlot>& on_x0 = chain.isam.factorsOf(X(0));
    FactorSlot prior_slot = on_x0.front();
    for (FactorSlot s : on_x0)
      if (chain.isam.factors().at(s)->keys().size() == 1) prior_slot = s;
    const Snapshot before = snapshot(chain.isam);
    Isam2UpdateParams p;
    p.remove_factor_slots = {prior_slot};
    const Isam2Result r = chain.isam.update(FactorGraph(), Values(), p);
    EXPECT_EQ(r.status.code(), StatusCode::kNotPositiveDefinite) << r.status.toString();
    expectUnchanged(before, chain.isam, "removing the pose prior");
    EXPECT_TRUE(chain.append().status.isOk());
  }
}

TEST(Isam2Behaviour, RelinearizeThresholdsMissingACharacterAreInvalid) {
  Isam2Options options;
  options.relinearize_thresholds['v'] = Eigen::VectorXd::Constant(3, 0.1);
  Isam2 isam(options);
  std::mt19937 rng(7);
  {
    FactorGraph g;
    g.emplace<VectorPriorFactor>(Key('v', 0), Eigen::VectorXd::Zero(3), randomNoise(rng, 3));
    Values v;
    ASSERT_TRUE(v.insert(Key('v', 0), Eigen::VectorXd::Ones(3).eval()).isOk());
    ASSERT_TRUE(isam.update(std::move(g), v).status.isOk());
  }
  auto tryKey = [&](Key k, int dim, const std::string& what) {
    const Snapshot before = snapshot(isam);
    FactorGraph g;
    g.emplace<VectorBetweenFactor>(Key('v', 0), k, Eigen::VectorXd::Zero(3), randomNoise(rng, 3));
    if (dim != 3) g.emplace<VectorPriorFactor>(k, Eigen::VectorXd::Zero(dim), randomNoise(rng, dim));
    Values v;
    EXPECT_TRUE(v.insert(k, Eigen::VectorXd::Zero(dim).eval()).isOk());
    const Isam2Result r = isam.update(std::move(g), v);
    EXPECT_EQ(r.status.code(), StatusCode::kInvalidArgument) << what << ": " << r.status.toString();
    EXPECT_NE(r.status.message().find(k.toString()), std::string::npos) << what << ": " << r.status.message();
    expectUnchanged(before, isam, what);
  };
  tryKey(Key('w', 0), 3, "a key whose character has no threshold");
  tryKey(Key('v', 1), 6, "a key whose threshold has the wrong size");
  // A valid key still works.
  FactorGraph g;
  g.emplace<VectorBetweenFactor>(Key('v', 0), Key('v', 1), Eigen::VectorXd::Ones(3), randomNoise(rng, 3));
  Values v;
  ASSERT_TRUE(v.insert(Key('v', 1), Eigen::VectorXd::Zero(3).eval()).isOk());
  EXPECT_TRUE(isam.update(std::move(g), v).status.isOk());
}

// ---- results ------------------------------------------------------------------------------

TEST(Isam2Behaviour, ResultCountsAndDetailedFlags) {
  Isam2Options o = exactOptions();
  o.enable_detailed_results = true;
  LinearRig rig(o);
  for (int step = 0; step < 40; ++step) {
    const LinearUpdate u = rig.stream.next();
    std::set<Key> observed;
    for (int id : u.new_ids)
      for (Key k : rig.stream.spec(id).keys) observed.insert(k);
    const Isam2Result r = rig.apply(u);
    ASSERT_TRUE(r.status.isOk());
    SCOPED_TRACE("update " + std::to_string(step));
    EXPECT_GE(r.variables_reeliminated, static_cast<int>(u.new_values.size()));
    EXPECT_EQ(r.new_factor_slots.size(), u.new_ids.size());
    std::set<FactorSlot> distinct(r.new_factor_slots.begin(), r.new_factor_slots.end());
    EXPECT_EQ(distinct.size(), r.new_factor_slots.size());
    for (std::size_t i = 0; i < r.new_factor_slots.size(); ++i) {
      const NonlinearFactor* f = rig.isam.factors().at(r.new_factor_slots[i]);
      ASSERT_NE(f, nullptr);
      EXPECT_EQ(f->keys(), rig.stream.spec(u.new_ids[i]).keys);
    }
    EXPECT_EQ(r.cliques, rig.isam.bayesTree().numCliques());
    EXPECT_GE(r.factors_recalculated, static_cast<int>(u.new_ids.size()));
    EXPECT_FALSE(r.full_reelimination);
    EXPECT_FALSE(r.error_before.has_value());
    EXPECT_FALSE(r.error_after.has_value());
    // Flags.
    int reelim = 0, relin = 0;
    for (const auto& [key, d] : r.detail) {
      EXPECT_EQ(d.is_new, u.new_values.exists(key)) << key;
      EXPECT_EQ(d.observed, observed.count(key) != 0) << key;
      if (d.is_new || d.observed) {
        EXPECT_TRUE(d.reeliminated) << key;
      }
      if (d.relinearized) {
        EXPECT_TRUE(d.above_relin_threshold) << key;
      }
      reelim += d.reeliminated ? 1 : 0;
      relin += d.relinearized ? 1 : 0;
    }
    for (const auto& [key, value] : u.new_values) EXPECT_TRUE(r.detail.count(key)) << key;
    for (Key k : observed) EXPECT_TRUE(r.detail.count(k)) << k;
    EXPECT_EQ(reelim, r.variables_reeliminated);
    EXPECT_EQ(relin, r.variables_relinearized);
    // Keys of removed factors.
    std::set<Key> removed_keys;
    for (int id : u.removed_ids)
      for (Key k : rig.stream.spec(id).keys) removed_keys.insert(k);
    EXPECT_EQ(std::set<Key>(r.keys_with_removed_factors.begin(), r.keys_with_removed_factors.end()), removed_keys);
    EXPECT_TRUE(r.unused_keys.empty());
  }
}

TEST(Isam2Behaviour, RelinearizationFlagsSkipAndNoRelinKeys) {
  Isam2Options o = exactOptions();
  o.enable_detailed_results = true;
  o.relinearize_threshold = 0.0;
  o.relinearize_skip = 3;
  LinearRig rig(o);
  for (int i = 0; i < 12; ++i) ASSERT_TRUE(rig.step().status.isOk());
  // Skip: relinearization is checked on one update in three.
  int with_relin = 0;
  for (int i = 0; i < 9; ++i) {
    const Isam2Result r = rig.step();
    ASSERT_TRUE(r.status.isOk());
    with_relin += r.variables_relinearized > 0 ? 1 : 0;
  }
  EXPECT_GE(with_relin, 1);
  EXPECT_LE(with_relin, 3);
  // force_relinearize with no_relin_keys: every other variable whose δ is non-zero moves
  // θ ← θ ⊞ δ, the listed ones keep θ.
  const Values theta = rig.isam.linearizationPoint();
  const BayesTree::DeltaMap delta = rig.isam.delta();
  const std::unordered_set<Key> frozen(rig.stream.variables().begin(),
                                       rig.stream.variables().begin() + 3);
  Isam2UpdateParams p;
  p.force_relinearize = true;
  p.no_relin_keys = &frozen;
  const Isam2Result r = rig.isam.update(FactorGraph(), Values(), p);
  ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  int expected_relin = 0;
  for (const auto& [key, d] : delta) {
    const bool is_frozen = frozen.count(key) != 0;
    const bool should = !is_frozen && d.cwiseAbs().maxCoeff() > 0.0;
    expected_relin += should ? 1 : 0;
    auto it = r.detail.find(key);
    const bool relinearized = it != r.detail.end() && it->second.relinearized;
    EXPECT_EQ(relinearized, should) << key;
    const Eigen::VectorXd now = test::valueOf(rig.isam.linearizationPoint(), key);
    const Eigen::VectorXd was = test::valueOf(theta, key);
    if (should) {
      EXPECT_LT(maxAbs(now - (was + d)), 1e-12) << key;
    } else {
      EXPECT_TRUE(now == was) << key;
    }
  }
  EXPECT_GT(expected_relin, 0);
  EXPECT_EQ(r.variables_relinearized, expected_relin);
  rig.expectMatchesReference(false);
}

TEST(Isam2Behaviour, ExtraReelimKeysAndFullReelimination) {
  Isam2Options o = exactOptions();
  o.enable_detailed_results = true;
  o.enable_relinearization = false;
  LinearRig rig(o);
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(rig.step().status.isOk());
  const Key far = rig.stream.variables().front();
  Isam2UpdateParams p;
  p.extra_reelim_keys = {far};
  const Isam2Result r = rig.isam.update(FactorGraph(), Values(), p);
  ASSERT_TRUE(r.status.isOk());
  ASSERT_TRUE(r.detail.count(far));
  EXPECT_TRUE(r.detail.at(far).reeliminated);
  EXPECT_GE(r.variables_reeliminated, 1);
  rig.expectMatchesReference(false);
  // full_reelimination_fraction 0: every update re-eliminates the whole tree.
  Isam2Options full = exactOptions();
  full.full_reelimination_fraction = 0.0;
  LinearRig frig(full);
  for (int i = 0; i < 20; ++i) {
    const LinearUpdate u = frig.stream.next();
    const Isam2Result fr = frig.apply(u);
    ASSERT_TRUE(fr.status.isOk());
    // An update that changes nothing has an empty top, which is not "more than" 0%.
    if (u.new_ids.empty() && u.removed_ids.empty()) continue;
    EXPECT_TRUE(fr.full_reelimination) << "update " << i;
    EXPECT_EQ(fr.cliques_reeliminated, fr.cliques) << "update " << i;
    EXPECT_EQ(fr.variables_reeliminated, static_cast<int>(frig.stream.variables().size())) << "update " << i;
    frig.expectMatchesReference(false);
  }
}

TEST(Isam2Behaviour, EvaluateNonlinearError) {
  Isam2Options o;
  o.evaluate_nonlinear_error = true;
  PoseChain chain(o);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(chain.append().status.isOk());
  // A loop closure that disagrees with the chain: the error is positive after it.
  // Both errors are at the estimate θ ⊞ δ (before: without the new factor).
  const double before = test::graphError(chain.isam.factors(), chain.isam.calculateEstimate());
  FactorGraph g;
  g.emplace<BetweenFactor<Pose3>>(X(0), X(10), Pose3(), chain.noise);
  const Isam2Result r = chain.isam.update(std::move(g), Values());
  ASSERT_TRUE(r.status.isOk());
  ASSERT_TRUE(r.error_before.has_value());
  ASSERT_TRUE(r.error_after.has_value());
  EXPECT_NEAR(*r.error_before, before, 1e-9 * std::max(1.0, before));
  const double after = test::graphError(chain.isam.factors(), chain.isam.calculateEstimate());
  EXPECT_NEAR(*r.error_after, after, 1e-9 * std::max(1.0, after));
  EXPECT_GT(after, 1.0);
}

TEST(Isam2Behaviour, RemovingEveryFactorOfAKeyMakesItUnused) {
  Isam2Options o = exactOptions();
  LinearRig rig(o);
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rig.step().status.isOk());
  // u0 with a prior and a between to u1 (which also has a prior); w0 with only a prior.
  const Key u0('u', 0), u1('u', 1), w0('w', 0);
  rig.stream.registerVariable(u0, 3);
  rig.stream.registerVariable(u1, 3);
  rig.stream.registerVariable(w0, 6);
  LinearUpdate add;
  const int p0 = rig.stream.registerSpec(rig.stream.randomPrior(u0));
  const int b01 = rig.stream.registerSpec(rig.stream.randomBetween(u0, u1));
  const int p1 = rig.stream.registerSpec(rig.stream.randomPrior(u1));
  const int pw = rig.stream.registerSpec(rig.stream.randomPrior(w0));
  add.new_ids = {p0, b01, p1, pw};
  EXPECT_TRUE(add.new_values.insert(u0, Eigen::VectorXd::Zero(3).eval()).isOk());
  EXPECT_TRUE(add.new_values.insert(u1, Eigen::VectorXd::Zero(3).eval()).isOk());
  EXPECT_TRUE(add.new_values.insert(w0, Eigen::VectorXd::Zero(6).eval()).isOk());
  ASSERT_TRUE(rig.apply(add).status.isOk());
  rig.expectMatchesReference(false);
  // Remove every factor of u0 and w0's only prior.
  LinearUpdate remove;
  remove.removed_ids = {p0, b01, pw};
  rig.stream.forgetVariable(u0);
  rig.stream.forgetVariable(w0);
  const Isam2Result r = rig.apply(remove);
  ASSERT_TRUE(r.status.isOk()) << r.status.toString();
  EXPECT_EQ(std::set<Key>(r.unused_keys.begin(), r.unused_keys.end()), (std::set<Key>{u0, w0}));
  EXPECT_EQ(std::set<Key>(r.keys_with_removed_factors.begin(), r.keys_with_removed_factors.end()),
            (std::set<Key>{u0, u1, w0}));
  for (Key k : {u0, w0}) {
    EXPECT_FALSE(rig.isam.calculateEstimate().exists(k)) << k;
    EXPECT_FALSE(rig.isam.calculateBestEstimate().exists(k)) << k;
    EXPECT_FALSE(rig.isam.linearizationPoint().exists(k)) << k;
    EXPECT_EQ(rig.isam.delta().count(k), 0u) << k;
    Value value;
    EXPECT_EQ(rig.isam.calculateEstimate(k, &value).code(), StatusCode::kNotFound) << k;
    Eigen::MatrixXd cov;
    EXPECT_EQ(rig.isam.marginalCovariance(k, &cov).code(), StatusCode::kNotFound) << k;
    EXPECT_TRUE(rig.isam.factorsOf(k).empty()) << k;
    EXPECT_EQ(rig.isam.bayesTree().cliqueOf(k), nullptr) << k;
  }
  EXPECT_TRUE(rig.isam.calculateEstimate().exists(u1));
  EXPECT_EQ(rig.isam.bayesTree().checkInvariants(), "");
  rig.expectMatchesReference(false);
  // The key can come back as a new variable.
  rig.stream.registerVariable(u0, 3);
  LinearUpdate back;
  back.new_ids = {rig.stream.registerSpec(rig.stream.randomBetween(u1, u0))};
  EXPECT_TRUE(back.new_values.insert(u0, Eigen::VectorXd::Ones(3).eval()).isOk());
  ASSERT_TRUE(rig.apply(back).status.isOk());
  rig.expectMatchesReference(false);
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(rig.step().status.isOk());
  rig.expectMatchesReference(false);
}

TEST(Isam2Behaviour, SingleKeyEstimateAndCovarianceOfUnknownKey) {
  LinearRig rig(exactOptions());
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rig.step().status.isOk());
  const Values all = rig.isam.calculateEstimate();
  for (const auto& [key, value] : all) {
    Value one;
    ASSERT_TRUE(rig.isam.calculateEstimate(key, &one).isOk());
    EXPECT_TRUE(sameValue(one, value)) << key;
  }
  Value v;
  EXPECT_EQ(rig.isam.calculateEstimate(Key('z', 9), &v).code(), StatusCode::kNotFound);
  Eigen::MatrixXd cov;
  EXPECT_EQ(rig.isam.marginalCovariance(Key('z', 9), &cov).code(), StatusCode::kNotFound);
  EXPECT_TRUE(rig.isam.factorsOf(Key('z', 9)).empty());
}

}  // namespace
}  // namespace canopy
