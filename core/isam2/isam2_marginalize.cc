// Isam2::marginalizeLeaves and the leaf-subtree search it needs (isam2.h).
#include <algorithm>
#include <memory>
#include <unordered_set>
#include <utility>
#include <variant>

#include "core/graph/linearized_factor.h"
#include "core/isam2/isam2.h"
#include "core/isam2/linearize_for.h"

namespace canopy {

bool Isam2::findLeafSubtrees(const std::unordered_set<Key>& keys, std::vector<Clique*>* roots,
                             std::vector<Key>* subtree_keys) const {
  // Every clique in the subtree of a marginalized key's clique must hold only marginalized
  // frontals. Each subtree is walked once.
  std::unordered_set<const Clique*> seen;
  bool leaves = true;
  for (Key k : keys) {
    Clique* top = tree_.cliqueOf(k);
    if (seen.count(top) != 0) continue;
    std::vector<Clique*> stack = {top};
    while (!stack.empty()) {
      Clique* c = stack.back();
      stack.pop_back();
      if (c != top && seen.count(c) != 0) continue;  // walked with its subtree already
      seen.insert(c);
      for (int i = 0; i < c->numFrontals(); ++i) {
        subtree_keys->push_back(c->frontal(i));
        leaves = leaves && keys.count(c->frontal(i)) != 0;
      }
      for (const auto& child : c->children) stack.push_back(child.get());
    }
  }
  if (!leaves) return false;
  for (const Clique* c : seen) {
    if (c->parent == nullptr || seen.count(c->parent) == 0)
      roots->push_back(const_cast<Clique*>(c));
  }
  // Deterministic order: by the first frontal key.
  std::sort(roots->begin(), roots->end(),
            [](const Clique* a, const Clique* b) { return a->frontal(0) < b->frontal(0); });
  return true;
}

bool Isam2::leafSubtreeKeys(const std::vector<Key>& keys, std::vector<Key>* subtree_keys) const {
  std::unordered_set<Key> set;
  for (Key k : keys) {
    if (theta_.exists(k)) set.insert(k);
  }
  std::vector<Clique*> roots;
  return findLeafSubtrees(set, &roots, subtree_keys);
}

Status Isam2::marginalizeLeaves(const std::vector<Key>& keys,
                                std::vector<FactorSlot>* marginal_factor_slots,
                                std::vector<FactorSlot>* deleted_factor_slots) {
  std::unordered_set<Key> marg;
  for (Key k : keys) {
    if (!theta_.exists(k)) {
      return Status(StatusCode::kNotFound,
                    "cannot marginalize " + k.toString() + ": it is not in the solver");
    }
    if (!marg.insert(k).second) {
      return Status(StatusCode::kInvalidArgument,
                    "cannot marginalize " + k.toString() + " twice in one call");
    }
  }
  if (marg.empty()) return Status::ok();

  std::vector<Clique*> roots;
  std::vector<Key> subtree_keys;
  if (!findLeafSubtrees(marg, &roots, &subtree_keys)) {
    // Make them leaves: re-eliminate their subtrees and the paths above with the keys in
    // group 0, everything else after (seed §C.11; the case GTSAM #1101/#1638 got wrong).
    Isam2UpdateParams params;
    params.extra_reelim_keys = subtree_keys;
    for (Key k : marg) params.constrained_keys[k] = 0;
    params.unconstrained_group = 1;
    params.skip_relinearization = true;
    const Isam2Result r = update(FactorGraph(), Values(), params);
    if (!r.status.isOk()) return r.status;
    roots.clear();
    subtree_keys.clear();
    CANOPY_CHECK(findLeafSubtrees(marg, &roots, &subtree_keys))
        << "re-elimination with the marginalized keys first did not make them leaves";
  }

  // The marginal on each pruned subtree's separator, as the subtree passed it to its
  // parent. Built before anything changes, so that a failure leaves the solver intact.
  std::vector<std::unique_ptr<NonlinearFactor>> marginals;
  for (const Clique* r : roots) {
    if (r->parent == nullptr) continue;  // a whole tree of marginalized keys: no separator
    Expected<std::unique_ptr<LinearizedFactor>> f =
        std::holds_alternative<HessianFactor>(r->marginal)
            ? LinearizedFactor::fromHessian(std::get<HessianFactor>(r->marginal), theta_)
            : LinearizedFactor::fromJacobian(std::get<JacobianFactor>(r->marginal), theta_);
    if (!f.isOk()) {
      return Status(f.status().code(), "marginal of the subtree of " + r->frontal(0).toString() +
                                           ": " + f.status().message());
    }
    marginals.push_back(std::move(f).value());
  }

  // Delete every factor on a marginalized key (their information is in the marginals).
  std::vector<FactorSlot> dead;
  for (Key k : marg) {
    for (FactorSlot s : factorsOf(k)) dead.push_back(s);
  }
  std::sort(dead.begin(), dead.end());
  dead.erase(std::unique(dead.begin(), dead.end()), dead.end());
  for (FactorSlot s : dead) {
    for (Key k : graph_.at(s)->keys()) {
      if (marg.count(k) != 0) continue;
      auto& slots = variable_index_[k];
      slots.erase(std::remove(slots.begin(), slots.end(), s), slots.end());
    }
    linear_valid_[s] = 0;
    (void)graph_.remove(s);
  }
  for (Clique* r : roots) tree_.detach(r);
  for (Key k : marg) {
    theta_.erase(k);
    estimate_.erase(k);
    delta_.erase(k);
    newton_.erase(k);
    variable_index_.erase(k);
  }

  // The marginals join the graph, their linearization cached: the tree already holds their
  // information (each parent eliminated its child's marginal).
  std::vector<FactorSlot> added;
  for (auto& f : marginals) {
    const FactorSlot s = graph_.add(std::move(f));
    for (Key k : graph_.at(s)->keys()) variable_index_[k].push_back(s);
    if (linear_cache_.size() <= s) {
      linear_cache_.resize(s + 1);
      linear_valid_.resize(s + 1, 0);
    }
    CANOPY_CHECK(
        detail::linearizeFor(*graph_.at(s), theta_, options_.factorization, &linear_cache_[s]).isOk())
        << "a marginal factor does not linearize at its own linearization point";
    linear_valid_[s] = 1;
    added.push_back(s);
  }
  if (marginal_factor_slots != nullptr) *marginal_factor_slots = std::move(added);
  if (deleted_factor_slots != nullptr) *deleted_factor_slots = std::move(dead);
  return Status::ok();
}

}  // namespace canopy
