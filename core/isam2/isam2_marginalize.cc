// Isam2::marginalizeLeaves and the leaf-subtree search it needs (isam2.h).
#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <variant>

#include "core/common/timing.h"
#include "core/graph/linearized_factor.h"
#include "core/isam2/isam2.h"
#include "core/isam2/isam2_staged.h"
#include "core/isam2/linearize_for.h"

namespace canopy {
namespace {

// The marginal `m` a pruned subtree passed up, as a LinearizedFactor at θ into *out: a spare
// factor re-filled in place when there is one (it goes back to *spare if that fails), else
// a new one.
template <class M>
Status marginalFactor(const M& m, const Values& theta,
                      std::vector<std::unique_ptr<LinearizedFactor>>* spare,
                      std::unique_ptr<LinearizedFactor>* out) {
  if constexpr (std::is_same_v<M, std::monostate>) {
    return Status(StatusCode::kFailedPrecondition, "the clique passed up no marginal");
  } else {
    if (!spare->empty()) {
      std::unique_ptr<LinearizedFactor> f = std::move(spare->back());
      spare->pop_back();
      const Status st = f->assign(m, theta);
      if (!st.isOk()) {
        spare->push_back(std::move(f));
        return st;
      }
      *out = std::move(f);
      return Status::ok();
    }
    Expected<std::unique_ptr<LinearizedFactor>> made = [&] {
      if constexpr (std::is_same_v<M, HessianFactor>) {
        return LinearizedFactor::fromHessian(m, theta);
      } else {
        return LinearizedFactor::fromJacobian(m, theta);
      }
    }();
    if (!made.isOk()) return made.status();
    *out = std::move(made).value();
    return Status::ok();
  }
}

}  // namespace

void Isam2::keepMarginal(std::unique_ptr<NonlinearFactor> factor) {
  if (spare_marginals_.size() >= kSpareMarginals) return;
  // A slot of own_marginal_ holds a LinearizedFactor this solver made (commitMarginalization);
  // checked all the same (one cast per leaving marginal), so that a stale mark can never
  // turn another factor into one.
  if (dynamic_cast<LinearizedFactor*>(factor.get()) == nullptr) return;
  if (spare_marginals_.capacity() == 0) spare_marginals_.reserve(kSpareMarginals);
  spare_marginals_.emplace_back(static_cast<LinearizedFactor*>(factor.release()));
}

bool Isam2::findLeafSubtrees(const std::vector<Key>& keys, const KeyTable& key_set,
                             std::vector<Clique*>* roots,
                             std::vector<Key>* subtree_keys) const {
  // Every clique in the subtree of a marginalized key's clique must hold only marginalized
  // frontals. Each subtree is walked once. Cliques are known by their first frontal key (a
  // key is frontal in one clique only).
  KeyTable& seen = leaf_ws_.seen;
  seen.clear(keys.size());
  std::vector<Clique*>& walked = leaf_ws_.walked;
  walked.clear();
  std::vector<Clique*>& stack = leaf_ws_.stack;
  bool leaves = true;
  for (Key k : keys) {
    Clique* top = tree_.cliqueOf(k);
    if (seen.contains(top->frontal(0))) continue;
    stack.assign(1, top);
    while (!stack.empty()) {
      Clique* c = stack.back();
      stack.pop_back();
      // Walked with its subtree already.
      if (!seen.insert(c->frontal(0), 0).second && c != top) continue;
      walked.push_back(c);
      for (int i = 0; i < c->numFrontals(); ++i) {
        subtree_keys->push_back(c->frontal(i));
        leaves = leaves && key_set.contains(c->frontal(i));
      }
      for (const auto& child : c->children) stack.push_back(child.get());
    }
  }
  if (!leaves) return false;
  for (Clique* c : walked) {
    if (c->parent == nullptr || !seen.contains(c->parent->frontal(0))) roots->push_back(c);
  }
  // Deterministic order: by the first frontal key.
  std::sort(roots->begin(), roots->end(),
            [](const Clique* a, const Clique* b) { return a->frontal(0) < b->frontal(0); });
  return true;
}

bool Isam2::leafSubtreeKeys(const std::vector<Key>& keys, std::vector<Key>* subtree_keys) const {
  KeyTable& set = leaf_ws_.keys;
  set.clear(keys.size());
  std::vector<Key>& in_solver = leaf_ws_.key_list;  // `keys` in the solver, each once
  in_solver.clear();
  for (Key k : keys) {
    if (theta_.exists(k) && set.insert(k, 0).second) in_solver.push_back(k);
  }
  std::vector<Clique*>& roots = leaf_ws_.roots;
  roots.clear();
  return findLeafSubtrees(in_solver, set, &roots, subtree_keys);
}

Status Isam2::marginalizeLeaves(const std::vector<Key>& keys,
                                std::vector<FactorSlot>* marginal_factor_slots,
                                std::vector<FactorSlot>* deleted_factor_slots) {
  KeyTable marg;
  marg.clear(keys.size());
  for (Key k : keys) {
    if (!theta_.exists(k)) {
      return Status(StatusCode::kNotFound,
                    "cannot marginalize " + k.toString() + ": it is not in the solver");
    }
    if (!marg.insert(k, 0).second) {
      return Status(StatusCode::kInvalidArgument,
                    "cannot marginalize " + k.toString() + " twice in one call");
    }
  }
  if (keys.empty()) return Status::ok();

  Isam2Result result;
  std::vector<Clique*> roots;
  std::vector<Key> subtree_keys;
  if (findLeafSubtrees(keys, marg, &roots, &subtree_keys)) {
    Staged staged;
    staged.marg = keys;
    std::sort(staged.marg.begin(), staged.marg.end());
    const Status st = stageMarginalization(&staged);
    if (st.isOk()) commitMarginalization(&staged, {}, &result);
    recycleLinear(&staged);
    CANOPY_RETURN_IF_ERROR(st);
  } else {
    // Make them leaves in the same transaction: re-eliminate their subtrees and the paths
    // above with the keys in group 0, everything else after (seed §C.11; the case GTSAM
    // #1101/#1638 got wrong), and marginalize them from the tree that leaves.
    Isam2UpdateParams params;
    params.extra_reelim_keys = subtree_keys;
    for (Key k : keys) params.constrained_keys[k] = 0;
    params.unconstrained_group = 1;
    params.skip_relinearization = true;
    params.marginalize_keys.assign(keys.begin(), keys.end());
    result = update(FactorGraph(), Values(), params);
    if (!result.status.isOk()) return result.status;
  }
  if (marginal_factor_slots != nullptr) *marginal_factor_slots = result.marginal_factor_slots;
  if (deleted_factor_slots != nullptr) *deleted_factor_slots = result.marginalized_factor_slots;
  return Status::ok();
}

Status Isam2::stageMarginalization(Staged* st) {
  if (st->marg.empty()) return Status::ok();
  const auto t0 = std::chrono::steady_clock::now();
  using Node = Staged::MargRoot;  // a clique of the tree the update leaves
  KeyTable& marg = st->marg_set;
  marg.clear(2 * st->marg.size());
  for (Key k : st->marg) marg.insert(k, 0);
  // What the update changes of the tree: its new cliques (those holding a marginalized key,
  // and the children of each: new cliques and orphans) and the orphans' new parents. Every
  // other clique keeps its place, its parent and its children.
  KeyTable& fresh_of = st->marg_fresh_of;
  fresh_of.clear(2 * st->marg.size());
  std::vector<std::vector<Node>>& fresh_children = st->marg_fresh_children;
  if (fresh_children.size() < st->cliques.size()) fresh_children.resize(st->cliques.size());
  for (std::size_t c = 0; c < st->cliques.size(); ++c) fresh_children[c].clear();
  KeyTable& orphan_parent = st->marg_orphan_parent;
  orphan_parent.clear(2 * st->orphans.size());
  for (int c = 0; c < static_cast<int>(st->cliques.size()); ++c) {
    const Clique& clique = *st->cliques[c];
    for (int i = 0; i < clique.numFrontals(); ++i) {
      if (marg.contains(clique.frontal(i))) fresh_of.insert(clique.frontal(i), c);
    }
    if (st->clique_parent[c] >= 0) fresh_children[st->clique_parent[c]].push_back({c, nullptr});
  }
  for (std::size_t o = 0; o < st->orphans.size(); ++o) {
    fresh_children[st->orphan_parent[o]].push_back({-1, st->orphans[o]});
    orphan_parent.insert(st->orphans[o]->frontal(0), st->orphan_parent[o]);
  }
  auto cliqueOf = [&](const Node& n) -> const Clique& {
    return n.kept != nullptr ? *n.kept : *st->cliques[n.fresh];
  };
  auto parentOf = [&](const Node& n) -> Node {  // {-1, nullptr} for a root
    if (n.kept == nullptr) return {st->clique_parent[n.fresh], nullptr};
    const int p = orphan_parent.find(n.kept->frontal(0));
    if (p >= 0) return {p, nullptr};
    return {-1, n.kept->parent};
  };
  // A clique's identity: its first frontal key.
  auto id = [&](const Node& n) { return cliqueOf(n).frontal(0); };

  // Every clique in the subtree of a marginalized key's clique must hold only marginalized
  // frontals (each subtree is walked once).
  KeyTable& seen = st->marg_seen;
  seen.clear(2 * (st->cliques.size() + st->marg.size()));
  std::vector<Node>& walked = st->marg_walked;
  walked.clear();
  std::vector<Node>& stack = st->marg_stack;
  for (Key k : st->marg) {
    const int f = fresh_of.find(k);
    const Node top = f >= 0 ? Node{f, nullptr} : Node{-1, tree_.cliqueOf(k)};
    if (top.fresh < 0 && top.kept == nullptr) {
      return Status(StatusCode::kFailedPrecondition,
                    "cannot marginalize " + k.toString() + ": it is in no clique");
    }
    stack.assign(1, top);
    while (!stack.empty()) {
      const Node n = stack.back();
      stack.pop_back();
      if (!seen.insert(id(n), 0).second) continue;
      walked.push_back(n);
      const Clique& c = cliqueOf(n);
      for (int i = 0; i < c.numFrontals(); ++i) {
        if (!marg.contains(c.frontal(i))) {
          return Status(StatusCode::kFailedPrecondition,
                        "cannot marginalize " + k.toString() + ": " + c.frontal(i).toString() +
                            ", which is kept, is in its clique or below it");
        }
      }
      if (n.kept != nullptr) {
        for (const auto& child : n.kept->children) stack.push_back({-1, child.get()});
      } else {
        for (const Node& child : fresh_children[n.fresh]) stack.push_back(child);
      }
    }
  }
  for (const Node& n : walked) {
    const Node p = parentOf(n);
    if ((p.fresh < 0 && p.kept == nullptr) || !seen.contains(id(p))) st->marg_roots.push_back(n);
  }
  // Deterministic order: by the first frontal key.
  std::sort(st->marg_roots.begin(), st->marg_roots.end(), [&](const Node& a, const Node& b) {
    return cliqueOf(a).frontal(0) < cliqueOf(b).frontal(0);
  });

  // The marginal on each pruned subtree's separator, as the subtree passed it to its
  // parent, and its linearization at θ (where the marginal was taken).
  for (const Node& r : st->marg_roots) {
    const Node p = parentOf(r);
    if (p.fresh < 0 && p.kept == nullptr) continue;  // a whole tree of marginalized keys
    const Clique& c = cliqueOf(r);
    auto where = [&] { return "the marginal of the subtree of " + c.frontal(0).toString(); };
    std::unique_ptr<LinearizedFactor> f;
    const Status made = std::visit(
        [&](const auto& m) { return marginalFactor(m, theta_, &spare_marginals_, &f); },
        c.marginal);
    if (!made.isOk()) return Status(made.code(), where() + ": " + made.message());
    // Into a spare buffer (recycleLinear takes it back whether or not the update commits).
    st->marginal_linear.push_back(takeSpareLinear(*f));
    const Status ls = detail::linearizeFor(*f, theta_, nullptr, options_.factorization,
                                           &st->marginal_linear.back());
    if (!ls.isOk()) return Status(ls.code(), where() + " does not linearize: " + ls.message());
    st->marginals.push_back(std::move(f));
  }
  if (options_.marginalization_fault) {
    CANOPY_RETURN_IF_ERROR(options_.marginalization_fault(st->marg));
  }
  st->seconds_marginalize = secondsSince(t0);
  return Status::ok();
}

void Isam2::commitMarginalization(Staged* st, const std::vector<Clique*>& fresh,
                                  Isam2Result* result) {
  if (st->marg.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const KeyTable& marg = st->marg_set;  // st->marg, as stageMarginalization left it
  // Delete every factor on a marginalized key (their information is in the marginals).
  std::vector<FactorSlot>& dead = st->marg_dead;
  dead.clear();
  for (Key k : st->marg) {
    for (FactorSlot s : factorsOf(k)) dead.push_back(s);
  }
  std::sort(dead.begin(), dead.end());
  dead.erase(std::unique(dead.begin(), dead.end()), dead.end());
  for (FactorSlot s : dead) {
    for (Key k : graph_.at(s)->keys()) {
      if (marg.contains(k)) continue;
      auto& slots = variable_index_[k];
      slots.erase(std::remove(slots.begin(), slots.end(), s), slots.end());
    }
    linear_valid_[s] = 0;
    deleteFactor(s);
  }
  for (const Staged::MargRoot& r : st->marg_roots) {
    tree_.recycle(tree_.detach(r.kept != nullptr ? const_cast<Clique*>(r.kept) : fresh[r.fresh]));
  }
  for (Key k : st->marg) {
    theta_.erase(k);
    estimate_.erase(k);
    eraseKeyNodes(k);
  }

  // The marginals join the graph, their linearization cached: the tree already holds their
  // information (each parent eliminated its child's marginal).
  std::vector<FactorSlot>& added = result->marginal_factor_slots;
  added.clear();
  for (std::size_t i = 0; i < st->marginals.size(); ++i) {
    const FactorSlot s = graph_.add(std::move(st->marginals[i]));
    for (Key k : graph_.at(s)->keys()) indexedSlots(k).push_back(s);
    if (linear_cache_.size() <= s) {
      linear_cache_.resize(s + 1);
      linear_valid_.resize(s + 1, 0);
    }
    if (own_marginal_.size() <= s) own_marginal_.resize(s + 1, 0);
    own_marginal_[s] = 1;
    // Swapped: the slot's previous buffer goes back to the spare buffers (recycleLinear).
    std::swap(linear_cache_[s], st->marginal_linear[i]);
    linear_valid_[s] = 1;
    added.push_back(s);
  }
  result->marginalized_keys = st->marg;
  result->marginalized_factor_slots = dead;
  result->seconds_marginalize = st->seconds_marginalize + secondsSince(t0);
}

}  // namespace canopy
