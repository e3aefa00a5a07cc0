#include "core/bayes_tree/symbolic_elimination.h"

#include <algorithm>
#include <iterator>

#include "core/common/check.h"

namespace canopy {

namespace {

// Resizes a vector of vectors to n, emptying each and keeping its capacity.
void resetLists(std::vector<std::vector<int>>* lists, int n) {
  if (static_cast<int>(lists->size()) < n) lists->resize(n);
  for (int i = 0; i < n; ++i) (*lists)[i].clear();
}

}  // namespace

SymbolicBayesTree eliminateSymbolic(int n, const std::vector<std::vector<int>>& factors,
                                    const std::vector<int>* merge_groups) {
  SymbolicWorkspace workspace;
  SymbolicBayesTree out;
  eliminateSymbolic(n, factors, merge_groups, &workspace, &out);
  return out;
}

void eliminateSymbolic(int n, const std::vector<std::vector<int>>& factors,
                       const std::vector<int>* merge_groups, SymbolicWorkspace* ws,
                       SymbolicBayesTree* out) {
  // Internal invariants: Isam2 and the batch solver build these inputs themselves from
  // validated factors (every factor has keys, every key a variable number).
  CANOPY_CHECK(merge_groups == nullptr || static_cast<int>(merge_groups->size()) == n)
      << "merge_groups has " << merge_groups->size() << " entries for " << n << " variables";
  // Cliques of the last call go back to the pool (with their vectors' capacity).
  for (SymbolicClique& c : out->cliques) ws->spare_cliques.push_back(std::move(c));
  out->cliques.clear();
  // Factors by first variable.
  std::vector<std::vector<int>>& factors_at = ws->factors_at;
  resetLists(&factors_at, n);
  out->clique_of_factor.assign(factors.size(), -1);
  std::vector<int>& first_of_factor = ws->first_of_factor;
  first_of_factor.assign(factors.size(), -1);
  for (std::size_t f = 0; f < factors.size(); ++f) {
    CANOPY_CHECK(!factors[f].empty()) << "factor " << f << " has no variables";
    const int first = *std::min_element(factors[f].begin(), factors[f].end());
    CANOPY_CHECK(first >= 0 && *std::max_element(factors[f].begin(), factors[f].end()) < n)
        << "factor " << f << " refers to a variable outside [0, " << n << ")";
    first_of_factor[f] = first;
    factors_at[first].push_back(static_cast<int>(f));
  }

  // Column structures S_j and elimination-tree parents.
  std::vector<std::vector<int>>& S = ws->S;
  resetLists(&S, n);
  std::vector<int>& parent = ws->parent;
  parent.assign(n, -1);
  std::vector<std::vector<int>>& children = ws->children;
  resetLists(&children, n);
  for (int j = 0; j < n; ++j) {
    std::vector<int>& s = S[j];
    for (int f : factors_at[j]) s.insert(s.end(), factors[f].begin(), factors[f].end());
    for (int c : children[j]) {
      // S_c \ {j}: j is min S_c, the first entry.
      s.insert(s.end(), S[c].begin() + 1, S[c].end());
    }
    std::sort(s.begin(), s.end());
    s.erase(std::unique(s.begin(), s.end()), s.end());
    if (!s.empty() && s.front() == j) s.erase(s.begin());
    if (!s.empty()) {
      parent[j] = s.front();
      children[s.front()].push_back(j);
    }
  }

  // Supernodes: j joins its parent p's clique when p = j + 1 (a clique's frontals are
  // consecutive in the elimination order, so the order, and the constraint groups that shaped
  // it, still hold clique by clique) and S_j = {p} ∪ S_p (S_j \ {p} ⊆ S_p always holds, so
  // comparing sizes suffices).
  std::vector<int>& merge_child = ws->merge_child;  // the child merged into p's clique
  merge_child.assign(n, -1);
  for (int j = 0; j + 1 < n; ++j) {
    const int p = parent[j];  // -1 for a root: test p first, it indexes merge_groups
    if (p != j + 1 || S[j].size() != S[p].size() + 1) continue;
    if (merge_groups == nullptr || (*merge_groups)[j] == (*merge_groups)[p]) merge_child[p] = j;
  }
  // A clique is identified by its last (highest) variable: a variable that is not merged
  // into its parent. Walk down the merge chain to collect the frontals.
  out->clique_of_variable.assign(n, -1);
  for (int j = 0; j < n; ++j) {
    const int p = parent[j];
    const bool merged_up = p >= 0 && merge_child[p] == j;
    if (merged_up) continue;
    if (ws->spare_cliques.empty()) {
      out->cliques.emplace_back();
    } else {
      out->cliques.push_back(std::move(ws->spare_cliques.back()));
      ws->spare_cliques.pop_back();
    }
    SymbolicClique& clique = out->cliques.back();
    clique.frontals.clear();
    clique.parent = -1;
    for (int v = j; v >= 0; v = merge_child[v]) clique.frontals.push_back(v);
    std::reverse(clique.frontals.begin(), clique.frontals.end());
    clique.separator.assign(S[j].begin(), S[j].end());
    const int id = static_cast<int>(out->cliques.size()) - 1;
    for (int v : clique.frontals) out->clique_of_variable[v] = id;
  }
  // Cliques were created in increasing order of their top variable, so every clique comes
  // before its parent (whose variables are all higher).
  for (auto& clique : out->cliques) {
    if (!clique.separator.empty()) {
      clique.parent = out->clique_of_variable[clique.separator.front()];
    }
  }
  for (std::size_t f = 0; f < factors.size(); ++f) {
    out->clique_of_factor[f] = out->clique_of_variable[first_of_factor[f]];
  }
}

}  // namespace canopy
