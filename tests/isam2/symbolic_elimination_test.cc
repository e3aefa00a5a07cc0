// eliminateSymbolic: the clique structure of small hand-made graphs (chain, star, loop,
// disconnected parts, a variable no factor uses), and on random graphs the properties that
// make it a Bayes tree: separators inside the parent's variables, every variable frontal
// once, children before parents, factors in the clique of their first variable, and each
// variable's conditional parents equal to its column structure from brute-force elimination.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "core/bayes_tree/symbolic_elimination.h"

namespace canopy {
namespace {

using Vars = std::vector<int>;

// A clique described by its variables, so that the test does not depend on clique numbering.
struct Shape {
  Vars frontals;
  Vars separator;
  Vars parent_frontals;  // empty for a root
  bool operator==(const Shape& o) const {
    return frontals == o.frontals && separator == o.separator && parent_frontals == o.parent_frontals;
  }
};

std::string str(const Vars& v) {
  std::string s = "{";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + std::to_string(v[i]);
  return s + "}";
}

std::ostream& operator<<(std::ostream& os, const Shape& s) {
  return os << str(s.frontals) << "|" << str(s.separator) << " parent " << str(s.parent_frontals);
}

// Shapes keyed by the first frontal.
std::map<int, Shape> shapes(const SymbolicBayesTree& t) {
  std::map<int, Shape> out;
  for (const SymbolicClique& c : t.cliques) {
    Shape s{c.frontals, c.separator, {}};
    if (c.parent >= 0) s.parent_frontals = t.cliques[c.parent].frontals;
    EXPECT_FALSE(c.frontals.empty());
    if (!c.frontals.empty()) out[c.frontals.front()] = s;
  }
  return out;
}

// The clique index holding variable v as a frontal.
int cliqueHolding(const SymbolicBayesTree& t, int v) { return t.clique_of_variable.at(v); }

void expectShapes(const SymbolicBayesTree& t, const std::vector<Shape>& expected) {
  const std::map<int, Shape> got = shapes(t);
  EXPECT_EQ(got.size(), expected.size());
  for (const Shape& e : expected) {
    auto it = got.find(e.frontals.front());
    ASSERT_NE(it, got.end()) << "no clique starting with " << e.frontals.front();
    EXPECT_EQ(it->second, e);
  }
}

TEST(SymbolicElimination, Chain) {
  // 0 - 1 - 2 - 3 with a prior on 0: the last two variables form the root, then one clique
  // per variable, each conditioned on the next.
  const std::vector<Vars> factors = {{0}, {0, 1}, {1, 2}, {2, 3}};
  const SymbolicBayesTree t = eliminateSymbolic(4, factors);
  expectShapes(t, {{{0}, {1}, {1}}, {{1}, {2}, {2, 3}}, {{2, 3}, {}, {}}});
  EXPECT_EQ(t.clique_of_factor[0], cliqueHolding(t, 0));
  EXPECT_EQ(t.clique_of_factor[1], cliqueHolding(t, 0));
  EXPECT_EQ(t.clique_of_factor[2], cliqueHolding(t, 1));
  EXPECT_EQ(t.clique_of_factor[3], cliqueHolding(t, 2));
  EXPECT_EQ(cliqueHolding(t, 2), cliqueHolding(t, 3));
}

TEST(SymbolicElimination, ChainGivenInAnyFactorOrder) {
  // The variables listed in each factor in any order, factors in any order.
  const std::vector<Vars> factors = {{3, 2}, {1, 0}, {0}, {2, 1}};
  const SymbolicBayesTree t = eliminateSymbolic(4, factors);
  expectShapes(t, {{{0}, {1}, {1}}, {{1}, {2}, {2, 3}}, {{2, 3}, {}, {}}});
  EXPECT_EQ(t.clique_of_factor[0], cliqueHolding(t, 2));
  EXPECT_EQ(t.clique_of_factor[1], cliqueHolding(t, 0));
  EXPECT_EQ(t.clique_of_factor[3], cliqueHolding(t, 1));
}

TEST(SymbolicElimination, Star) {
  // Leaves 0..3 on a hub 4 eliminated last: each leaf's conditional is p(leaf | 4). A leaf may
  // share the hub's clique only if it is eliminated right before the hub (a supernode is a
  // run of consecutive variables), so leaves 0, 1 and 2 get cliques of their own; leaf 3 may
  // be merged into the root (as a fundamental supernode it would not be, since the hub has
  // other children; the relaxed merge would take it).
  const std::vector<Vars> factors = {{4}, {0, 4}, {1, 4}, {2, 4}, {3, 4}};
  const SymbolicBayesTree t = eliminateSymbolic(5, factors);
  for (int leaf = 0; leaf < 3; ++leaf) {
    EXPECT_NE(cliqueHolding(t, leaf), cliqueHolding(t, 4))
        << "leaf " << leaf << " shares the hub's clique, got " << shapes(t).at(leaf);
  }
  if (::testing::Test::HasFailure()) return;
  const bool merged = cliqueHolding(t, 3) == cliqueHolding(t, 4);
  const Vars root = merged ? Vars{3, 4} : Vars{4};
  if (merged) {
    expectShapes(t, {{{0}, {4}, root}, {{1}, {4}, root}, {{2}, {4}, root}, {root, {}, {}}});
  } else {
    expectShapes(t, {{{0}, {4}, root}, {{1}, {4}, root}, {{2}, {4}, root}, {{3}, {4}, root}, {root, {}, {}}});
  }
  for (int f = 1; f < 5; ++f) EXPECT_EQ(t.clique_of_factor[f], cliqueHolding(t, f - 1));
  EXPECT_EQ(t.clique_of_factor[0], cliqueHolding(t, 4));
}

TEST(SymbolicElimination, SupernodesAreRunsOfConsecutiveVariables) {
  // 0 and 3 both hang off 4 with the same separator as 4's; 1 - 2 is a chain into 4 too.
  // Merging 0 into 4's clique would put 0 (eliminated first) in the root, above 1 and 2
  // (eliminated later): the tree would no longer reflect the elimination order, which is
  // what constrained orderings (iSAM2 groups, the fixed-lag smoother) rely on.
  const std::vector<Vars> factors = {{4}, {0, 4}, {1, 2}, {2, 4}, {3, 4}};
  const SymbolicBayesTree t = eliminateSymbolic(5, factors);
  EXPECT_NE(cliqueHolding(t, 0), cliqueHolding(t, 4)) << "0 merged into the root clique";
  for (const SymbolicClique& c : t.cliques) {
    for (std::size_t i = 0; i + 1 < c.frontals.size(); ++i) {
      EXPECT_EQ(c.frontals[i + 1], c.frontals[i] + 1) << "clique " << str(c.frontals) << "|" << str(c.separator);
    }
  }
  // Every ancestor of a clique holds only variables eliminated after all of its frontals.
  for (const SymbolicClique& c : t.cliques) {
    for (int a = c.parent; a >= 0; a = t.cliques[a].parent) {
      EXPECT_GT(t.cliques[a].frontals.front(), c.frontals.back())
          << "ancestor " << str(t.cliques[a].frontals) << " of " << str(c.frontals);
    }
  }
}

TEST(SymbolicElimination, Loop) {
  // The cycle 0-1-2-3-0: eliminating 0 fills in 1-3, so 0 is conditioned on {1, 3} and the
  // rest (1 on {2, 3}, 2 on {3}) forms one root clique.
  const std::vector<Vars> factors = {{0}, {0, 1}, {1, 2}, {2, 3}, {3, 0}};
  const SymbolicBayesTree t = eliminateSymbolic(4, factors);
  expectShapes(t, {{{0}, {1, 3}, {1, 2, 3}}, {{1, 2, 3}, {}, {}}});
  EXPECT_EQ(t.clique_of_factor[4], cliqueHolding(t, 0));
  EXPECT_EQ(t.clique_of_factor[2], cliqueHolding(t, 1));
}

TEST(SymbolicElimination, DisconnectedPartsAndUnusedVariableAreRoots) {
  // {0, 1} and {2, 3} are separate components; 4 appears in no factor.
  const std::vector<Vars> factors = {{0, 1}, {2, 3}, {1}};
  const SymbolicBayesTree t = eliminateSymbolic(5, factors);
  expectShapes(t, {{{0, 1}, {}, {}}, {{2, 3}, {}, {}}, {{4}, {}, {}}});
  int roots = 0;
  for (const SymbolicClique& c : t.cliques) roots += c.parent < 0 ? 1 : 0;
  EXPECT_EQ(roots, 3);
}

TEST(SymbolicElimination, SingleFactorOnEverythingIsOneClique) {
  const SymbolicBayesTree t = eliminateSymbolic(4, {{2, 0, 3, 1}});
  expectShapes(t, {{{0, 1, 2, 3}, {}, {}}});
  EXPECT_EQ(t.clique_of_factor[0], 0);
}

// ---- random graphs ------------------------------------------------------------------------

// Column structures by brute-force elimination on a dense adjacency matrix: S_j is the set
// of neighbours of j, later in the order, when j is eliminated (the filled graph).
std::vector<std::set<int>> bruteForceStructure(int n, const std::vector<Vars>& factors) {
  std::vector<std::vector<char>> adj(n, std::vector<char>(n, 0));
  for (const Vars& f : factors)
    for (int a : f)
      for (int b : f)
        if (a != b) adj[a][b] = 1;
  std::vector<std::set<int>> S(n);
  for (int j = 0; j < n; ++j) {
    for (int k = j + 1; k < n; ++k)
      if (adj[j][k]) S[j].insert(k);
    for (int a : S[j])
      for (int b : S[j])
        if (a != b) adj[a][b] = 1;
  }
  return S;
}

std::vector<Vars> randomFactors(std::mt19937& rng, int n, int m, int max_arity) {
  std::vector<Vars> factors;
  for (int v = 0; v < n; ++v) factors.push_back({v});  // every variable in some factor
  for (int f = 0; f < m; ++f) {
    const int arity = 1 + static_cast<int>(rng() % max_arity);
    Vars vars;
    for (int a = 0; a < arity; ++a) vars.push_back(static_cast<int>(rng() % n));
    factors.push_back(vars);  // in any order, possibly with a variable listed twice
  }
  std::shuffle(factors.begin(), factors.end(), rng);
  return factors;
}

void checkBayesTree(int n, const std::vector<Vars>& factors, const SymbolicBayesTree& t) {
  ASSERT_EQ(static_cast<int>(t.clique_of_variable.size()), n);
  ASSERT_EQ(t.clique_of_factor.size(), factors.size());
  const int num_cliques = static_cast<int>(t.cliques.size());
  // Every variable frontal exactly once, and clique_of_variable agrees.
  std::vector<int> seen(n, 0);
  for (int c = 0; c < num_cliques; ++c) {
    const SymbolicClique& q = t.cliques[c];
    ASSERT_FALSE(q.frontals.empty()) << "clique " << c;
    EXPECT_TRUE(std::is_sorted(q.frontals.begin(), q.frontals.end())) << "clique " << c;
    EXPECT_TRUE(std::adjacent_find(q.separator.begin(), q.separator.end(),
                                   [](int a, int b) { return a >= b; }) == q.separator.end())
        << "separator of clique " << c << " not increasing: " << str(q.separator);
    for (int v : q.frontals) {
      ASSERT_GE(v, 0);
      ASSERT_LT(v, n);
      ++seen[v];
      EXPECT_EQ(t.clique_of_variable[v], c) << "variable " << v;
    }
    // A supernode is a run of consecutive variables, so that every ancestor clique holds
    // only variables eliminated after this clique's frontals.
    for (std::size_t i = 0; i + 1 < q.frontals.size(); ++i) {
      EXPECT_EQ(q.frontals[i + 1], q.frontals[i] + 1) << "clique " << c << " frontals " << str(q.frontals);
    }
    // The separator is eliminated after every frontal.
    if (!q.separator.empty()) {
      EXPECT_GT(q.separator.front(), q.frontals.back()) << "clique " << c;
    }
    // Children before parents; a root has no separator, every other clique has one.
    if (q.parent < 0) {
      EXPECT_TRUE(q.separator.empty()) << "root clique " << c << " has separator " << str(q.separator);
    } else {
      ASSERT_LT(q.parent, num_cliques);
      EXPECT_GT(q.parent, c) << "clique " << c << " comes after its parent";
      EXPECT_FALSE(q.separator.empty()) << "non-root clique " << c;
      // separator ⊂ parent's frontals ∪ separator
      const SymbolicClique& p = t.cliques[q.parent];
      std::set<int> pv(p.frontals.begin(), p.frontals.end());
      pv.insert(p.separator.begin(), p.separator.end());
      for (int s : q.separator) EXPECT_TRUE(pv.count(s)) << "separator " << s << " of clique " << c;
      // The parent holds the first separator variable (the elimination-tree parent).
      EXPECT_EQ(t.clique_of_variable[q.separator.front()], q.parent) << "clique " << c;
    }
  }
  for (int v = 0; v < n; ++v) EXPECT_EQ(seen[v], 1) << "variable " << v << " frontal " << seen[v] << " times";
  // Each factor sits in the clique of its smallest variable.
  for (std::size_t f = 0; f < factors.size(); ++f) {
    const int first = *std::min_element(factors[f].begin(), factors[f].end());
    EXPECT_EQ(t.clique_of_factor[f], t.clique_of_variable[first]) << "factor " << f;
  }
  // The conditional of each frontal f_i is on the later frontals and the separator: exactly
  // its column structure in the filled graph.
  const std::vector<std::set<int>> S = bruteForceStructure(n, factors);
  for (const SymbolicClique& q : t.cliques) {
    for (std::size_t i = 0; i < q.frontals.size(); ++i) {
      std::set<int> parents(q.frontals.begin() + i + 1, q.frontals.end());
      parents.insert(q.separator.begin(), q.separator.end());
      EXPECT_EQ(parents, S[q.frontals[i]]) << "variable " << q.frontals[i];
    }
  }
}

TEST(SymbolicElimination, RandomGraphsAreBayesTrees) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(rng() % 40);
    const int m = static_cast<int>(rng() % (2 * n + 1));
    const std::vector<Vars> factors = randomFactors(rng, n, m, 1 + trial % 4);
    const SymbolicBayesTree t = eliminateSymbolic(n, factors);
    SCOPED_TRACE("trial " + std::to_string(trial));
    checkBayesTree(n, factors, t);
    if (::testing::Test::HasFailure()) return;  // one failing graph is enough to read
  }
}

TEST(SymbolicElimination, RandomSparseChainsWithLoopsAreBayesTrees) {
  // Pose-graph-like structure: a chain with a few long loops, in a random elimination order.
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 10 + static_cast<int>(rng() % 90);
    std::vector<int> perm(n);
    for (int i = 0; i < n; ++i) perm[i] = i;
    if (trial % 2 == 1) std::shuffle(perm.begin(), perm.end(), rng);
    std::vector<Vars> factors = {{perm[0]}};
    for (int i = 0; i + 1 < n; ++i) factors.push_back({perm[i], perm[i + 1]});
    for (int l = 0; l < n / 10; ++l) {
      const int a = static_cast<int>(rng() % n), b = static_cast<int>(rng() % n);
      if (a != b) factors.push_back({perm[a], perm[b]});
    }
    const SymbolicBayesTree t = eliminateSymbolic(n, factors);
    SCOPED_TRACE("trial " + std::to_string(trial));
    checkBayesTree(n, factors, t);
    if (::testing::Test::HasFailure()) return;  // one failing graph is enough to read
  }
}

}  // namespace
}  // namespace canopy
