// Symbolic elimination of a set of variables into the structure of a Bayes tree whose
// cliques are supernodes (Kaess et al., IJRR 2012, Alg. 2–3; seed §C.3–C.5).
//
// Variables are local indices 0..n-1, numbered in elimination order. Each factor lists its
// variables. Optional "external" factors (the cached marginals of orphan subtrees, seed
// §C.8) are factors too; the result says which clique each one attaches to.
//
// Column structures are computed by symbolic elimination: S_j = (keys of the factors whose
// first variable is j) ∪ (S_c \ {c} over the children c) \ {j}; the elimination-tree parent
// of j is min S_j. A variable merges into its parent's clique (a supernode) when the parent
// is the next variable, p = j + 1, and S_j = {p} ∪ S_p, i.e. its conditional's separator is
// everything its parent has. A clique's frontals are therefore consecutive variables.
#pragma once

#include <vector>

namespace canopy {

struct SymbolicClique {
  std::vector<int> frontals;   // increasing (elimination order)
  std::vector<int> separator;  // increasing
  int parent = -1;             // index into SymbolicBayesTree::cliques, -1 for a root
};

struct SymbolicBayesTree {
  // Children before parents: eliminating cliques in this order is bottom-up.
  std::vector<SymbolicClique> cliques;
  std::vector<int> clique_of_variable;  // n entries
  std::vector<int> clique_of_factor;    // one per factor: the clique of its first variable
};

// `factors[f]` lists the variables of factor f (any order, no duplicates needed).
// Every variable must appear in at least one factor; variables that do not are their own
// root cliques with an empty separator. When `merge_groups` is given (one entry per
// variable), a variable only merges into its parent's clique when both have the same
// group: the fixed-lag smoother uses this so that keys about to be marginalized never
// share a clique with kept keys.
SymbolicBayesTree eliminateSymbolic(int num_variables, const std::vector<std::vector<int>>& factors,
                                    const std::vector<int>* merge_groups = nullptr);

// Scratch space of eliminateSymbolic, reusable between calls.
struct SymbolicWorkspace {
  std::vector<std::vector<int>> S, children, factors_at;
  std::vector<int> parent, first_of_factor, merge_child;
  std::vector<SymbolicClique> spare_cliques;
};

// The same into *out, reusing the storage of *out and *workspace from earlier calls (an
// incremental solver calls it every update): after a few calls of similar size it allocates
// nothing.
void eliminateSymbolic(int num_variables, const std::vector<std::vector<int>>& factors,
                       const std::vector<int>* merge_groups, SymbolicWorkspace* workspace,
                       SymbolicBayesTree* out);

}  // namespace canopy
