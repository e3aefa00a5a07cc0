// Isam2::Staged: what an update computes before it changes the solver (isam2.cc), and the
// marginalization committed with it (isam2_marginalize.cc). Internal to the Isam2 sources.
#pragma once

#include <memory>
#include <unordered_set>
#include <utility>
#include <vector>

#include "core/inference/ordering.h"
#include "core/isam2/isam2.h"

namespace canopy {

// Everything an update computes before it changes the solver, so that a failure can be
// undone: θ of relinearized variables (with their old values), the new variables, the
// linear factors of the top, and the new cliques.
struct Isam2::Staged {
  const Isam2UpdateParams* params = nullptr;
  const Values* new_values = nullptr;
  std::vector<std::unique_ptr<NonlinearFactor>> new_factors;
  std::vector<Key> new_keys;
  std::unordered_set<FactorSlot> removed;
  std::vector<FactorSlot> extended;  // params->extended_factor_keys' slots, sorted, unique
  std::vector<Key> relin;  // in δ's order
  KeyTable relin_set;       // relin, as a set
  std::vector<std::pair<Key, Value>> theta_undo;
  std::vector<Key> observed;  // keys of new factors
  std::vector<Key> marked;
  std::vector<Key> affected;
  std::vector<Key> top_keys;  // frontals of the affected top (stageAndEliminate's)
  KeyTable top_cliques;       // its cliques, by first frontal key
  bool full = false;

  // Linear factors of the top: existing slots (cached or relinearized) and new factors.
  std::vector<FactorSlot> top_slots;
  std::vector<CachedLinearization> top_slot_linear;  // parallel to top_slots, where fresh
  std::vector<char> top_slot_fresh;
  std::vector<CachedLinearization> new_linear;  // parallel to new_factors

  std::vector<const Clique*> orphans;  // subtrees that survive
  std::vector<Key> order;              // eliminated variables, in elimination order
  std::vector<Key> unused_keys;
  std::vector<std::unique_ptr<Clique>> cliques;  // new cliques, children before parents
  std::vector<int> clique_parent;                // index into cliques, -1 for a root
  std::vector<int> orphan_parent;                // index into cliques, per orphan
  int factors_recalculated = 0;

  // The marginalization committed with the update: params->marginalize_keys without the
  // keys the update drops as unused, sorted; the tops of the subtrees to prune (a staged
  // clique by index, or a clique of the current tree that the update keeps); the marginal
  // factors of those with a parent, and their linearizations.
  struct MargRoot {
    int fresh = -1;
    const Clique* kept = nullptr;
  };
  std::vector<Key> marg;
  std::vector<MargRoot> marg_roots;
  std::vector<std::unique_ptr<NonlinearFactor>> marginals;
  std::vector<CachedLinearization> marginal_linear;
  double seconds_marginalize = 0.0;
  // stageMarginalization's scratch (capacity kept across updates): the keys to
  // marginalize, the staged clique of each, the orphans' staged parents (orphans by their
  // first frontal key), the cliques walked (by first frontal key: a key is frontal in one
  // clique of the tree the update leaves), the walk's stack, each staged clique's children.
  KeyTable marg_set, marg_fresh_of, marg_orphan_parent, marg_seen;
  std::vector<MargRoot> marg_walked, marg_stack;
  std::vector<std::vector<MargRoot>> marg_fresh_children;

  double seconds_relinearize = 0.0;
  double seconds_ordering = 0.0;
  double seconds_eliminate = 0.0;

  // eliminateTop's ordering scratch (by variable of the top problem): the ordering groups,
  // the user's, the distinct ones, CCOLAMD's order and arrays, each variable's position in
  // the order, the groups by position.
  std::vector<int> groups, user_groups, distinct_groups, ccolamd_order, position, merge_groups;
  OrderingWorkspace ordering_ws;

  // validate()'s scratch: the new keys a new factor uses, the keys to marginalize, the
  // removed slots (by slot, all 0 between uses).
  KeyTable used_new, marg_check;
  std::vector<char> remove_seen;
  std::vector<FactorSlot> marg_dead;  // commitMarginalization's: the factors it deletes

  // Back to the state of a fresh Staged, the vectors keeping their capacity (Isam2 reuses
  // one Staged for every update, so that staging allocates nothing in a steady state).
  void clear() {
    params = nullptr;
    new_values = nullptr;
    new_factors.clear();
    new_keys.clear();
    removed.clear();
    extended.clear();
    relin.clear();
    relin_set.clear();
    theta_undo.clear();
    observed.clear();
    marked.clear();
    affected.clear();
    top_keys.clear();
    full = false;
    top_slots.clear();
    top_slot_linear.clear();
    top_slot_fresh.clear();
    new_linear.clear();
    orphans.clear();
    order.clear();
    unused_keys.clear();
    cliques.clear();
    clique_parent.clear();
    orphan_parent.clear();
    factors_recalculated = 0;
    marg.clear();
    marg_roots.clear();
    marginals.clear();
    marginal_linear.clear();
    seconds_marginalize = 0.0;
    seconds_relinearize = 0.0;
    seconds_ordering = 0.0;
    seconds_eliminate = 0.0;
  }
};

}  // namespace canopy
