// Isam2: incremental smoothing and mapping on a Bayes tree (Kaess, Johannsson, Roberts,
// Ila, Leonard, Dellaert, "iSAM2: Incremental smoothing and mapping using the Bayes tree",
// IJRR 31(2), 2012; seed §C.8–C.15, §C.27–C.29).
//
// Each update adds factors and variables, removes factors, relinearizes variables whose δ
// moved too far from their linearization point, and re-eliminates only the top of the tree
// that those changes affect: the cliques on the paths from the touched variables to the
// root. The subtrees below (orphans) keep their conditionals and cached marginals. A
// partial (wildfire) back-substitution then updates δ where it changes.
//
// Failures are statuses and leave the solver exactly as it was before the call: a key used
// by a new factor without a value, a removed slot that is not there, a new value no factor
// uses, or a system that the update would leave singular.
#pragma once

#include <Eigen/Core>
#include <array>
#include <functional>
#include <map>
#include <memory>
#include <ostream>
#include <tuple>
#include <unordered_map>
#include <vector>

#include "core/bayes_tree/bayes_tree.h"
#include "core/bayes_tree/symbolic_elimination.h"
#include "core/common/thread_pool.h"
#include "core/graph/factor_graph.h"
#include "core/graph/key_table.h"
#include "core/graph/linearized_factor.h"
#include "core/graph/node_pool.h"
#include "core/graph/values.h"
#include "core/isam2/isam2_options.h"

namespace canopy {

// One factor's linearization, in the form the clique eliminator consumes: a
// JacobianFactor; under Cholesky a SchurFactor for factors that have that form (smart
// factors), else a HessianFactor for factors of LinearForm::kHessian.
struct CachedLinearization {
  enum class Form { kJacobian, kHessian, kSchur };
  Form form = Form::kJacobian;
  JacobianFactor jacobian;
  HessianFactor hessian;
  SchurFactor schur;
  GatheredFactor gathered() const {
    GatheredFactor g;
    switch (form) {
      case Form::kJacobian:
        g.jacobian = &jacobian;
        break;
      case Form::kHessian:
        g.hessian = &hessian;
        break;
      case Form::kSchur:
        g.schur = &schur;
        break;
    }
    return g;
  }
};

class Isam2 {
 public:
  explicit Isam2(const Isam2Options& options = Isam2Options());
  ~Isam2();
  Isam2(Isam2&&) noexcept;
  Isam2& operator=(Isam2&&) noexcept;

  // Takes ownership of the factors in `new_factors` (its slots are read in order; the
  // result maps them to the solver's slots). On failure nothing changes and the factors
  // are dropped.
  Isam2Result update(FactorGraph&& new_factors, const Values& new_values,
                     const Isam2UpdateParams& params = Isam2UpdateParams());
  // The same, into *result (cleared first, its storage reused: a steady-state update with a
  // reused result allocates nothing for it). Returns result->status.
  Status update(FactorGraph&& new_factors, const Values& new_values,
                const Isam2UpdateParams& params, Isam2Result* result);

  // Marginalizes `keys` out exactly (seed §C.6, §C.11; GTSAM's marginalizeLeaves without
  // its failure modes). The keys must form leaves of the tree: every clique holding one of
  // them holds only such keys, and so do the cliques below it. When they do not (a key
  // behind kept keys in a clique, a kept subtree below), the affected part of the tree is
  // first re-eliminated with the keys ordered first (no relinearization), which makes them
  // leaves. The pruned subtrees' information on the kept variables becomes one linear
  // marginal factor (LinearizedFactor, at the current linearization point) per pruned
  // subtree; every factor on a marginalized key is deleted. Afterwards no marginalized key
  // remains in θ, δ, the variable index, the factors or the tree. Unknown or duplicate keys:
  // kNotFound / kInvalidArgument; a marginal that cannot be represented (not finite):
  // its status. On failure nothing changes, the re-elimination included.
  Status marginalizeLeaves(const std::vector<Key>& keys,
                           std::vector<FactorSlot>* marginal_factor_slots = nullptr,
                           std::vector<FactorSlot>* deleted_factor_slots = nullptr);

  // The frontal keys of the subtrees below the cliques of `keys` (theirs included) in
  // *subtree_keys; true when all of those are in `keys`, i.e. marginalizeLeaves(keys)
  // needs no re-elimination. Keys not in the solver are ignored.
  bool leafSubtreeKeys(const std::vector<Key>& keys, std::vector<Key>* subtree_keys) const;

  // Consistency of θ, δ, the variable index, the factors, the linear cache and the tree
  // (for tests). Empty when consistent, else what is wrong.
  std::string checkInvariants() const;
  // An exact text image of the whole state (θ, δ, the estimate, the factors by slot with
  // their addresses, the variable index, the linear cache, the tree with its conditionals
  // and marginals, the counters), numbers in hexfloat: for tests that compare states bit
  // for bit. Proportional to the window.
  void writeState(std::ostream* out) const;

  // θ ⊞ δ for every variable (a copy of estimate()), or for one (kNotFound when absent).
  Values calculateEstimate() const { return estimate_; }
  Status calculateEstimate(Key key, Value* out) const;
  // θ ⊞ δ, kept up to date by each update for the keys whose θ or δ changed (no copy).
  const Values& estimate() const { return estimate_; }
  // θ ⊞ δ with a full back-substitution (no wildfire), as batch elimination would give.
  Values calculateBestEstimate() const;
  // Marginal covariance of `key` in its tangent space at the linearization point (from the
  // conditionals on the path from the root to the key's clique).
  Status marginalCovariance(Key key, Eigen::MatrixXd* covariance) const;
  // Joint marginal covariance of several keys (see BayesTree::jointMarginalCovariance).
  Status jointMarginalCovariance(const std::vector<Key>& keys, Eigen::MatrixXd* covariance) const {
    return tree_.jointMarginalCovariance(keys, covariance);
  }

  const Values& linearizationPoint() const { return theta_; }
  const BayesTree::DeltaMap& delta() const { return delta_; }
  const FactorGraph& factors() const { return graph_; }
  // The factor in `slot` (null when empty), for extending it in place: a factor given new
  // keys must be named in the next update's Isam2UpdateParams::extended_factor_keys, and
  // nothing else about it may change (until then the solver's state does not match it).
  NonlinearFactor* mutableFactor(FactorSlot slot) { return graph_.mutableAt(slot); }
  const BayesTree& bayesTree() const { return tree_; }
  const Isam2Options& options() const { return options_; }
  // Slots of the factors on `key` (empty when the key is unknown).
  const std::vector<FactorSlot>& factorsOf(Key key) const;

  // Where the factors this solver deletes go (removed slots, the factors on marginalized
  // keys) once the update or marginalization that deletes them has committed (a failed one
  // hands nothing over): e.g. a pool that reuses their storage (SmartStereoFactor::recycle).
  // Without a sink (the default) they are destroyed. The marginal factors the solver made
  // itself (marginal_factor_slots) are not handed over: it keeps them, and re-fills them
  // with the next marginals (LinearizedFactor::assign).
  using FactorSink = std::function<void(std::unique_ptr<NonlinearFactor>)>;
  void setRemovedFactorSink(FactorSink sink) { removed_factor_sink_ = std::move(sink); }

 private:
  struct Staged;
  Status validate(const FactorGraph& new_factors, const Values& new_values,
                  const Isam2UpdateParams& params) const;
  // kInvalidArgument when relinearize_thresholds has no entry of `dim` for the key's character.
  Status checkThreshold(Key key, int dim) const;
  // Whether δ of `key` exceeds its relinearization threshold (the key was checked).
  bool aboveThreshold(Key key, const Eigen::VectorXd& d) const;
  // True when `keys` are leaves in the sense of marginalizeLeaves; *roots gets the tops of
  // the subtrees to prune. Otherwise *outside gets the frontals of the subtrees below the
  // keys' cliques (what a re-elimination must include).
  // `keys` are distinct and in the tree; `key_set` holds them.
  bool findLeafSubtrees(const std::vector<Key>& keys, const KeyTable& key_set,
                        std::vector<Clique*>* roots, std::vector<Key>* subtree_keys) const;
  Status stageAndEliminate(Staged* staged);
  Status eliminateTop(Staged* staged);
  // Runs eliminate_one(c) for every new clique on the thread pool, children before parents.
  Status eliminateInParallel(int num_cliques, const std::function<Status(int)>& eliminate_one);
  // Ordering groups of the top's variables (top_ws_.vars) by (user group, time).
  void timeGroups(const std::unordered_map<Key, std::int64_t>& times,
                  const std::vector<int>& user_groups, std::vector<int>* groups);
  void commit(Staged* staged, Isam2Result* result);
  // Drops `slots` from the variable index; *keys gets the keys they were on, sorted.
  void removeFromVariableIndex(const std::unordered_set<FactorSlot>& slots, std::vector<Key>* keys);
  void rollback(Staged* staged);
  // A buffer from linear_spare_ for the linearization of `factor` (a new one when there is
  // none of its form).
  CachedLinearization takeSpareLinear(const NonlinearFactor& factor);
  // The staged update's buffers (the replaced linearizations after a commit, the new ones
  // after a failure) back into linear_spare_.
  void recycleLinear(Staged* staged);
  // The marginalization of staged->marg on the tree the staged update will leave (with
  // nothing staged: on the current tree): the tops of the subtrees to prune, their marginal
  // factors and the factors' linearizations. Changes nothing. Fails when a key is not a
  // leaf there or a marginal cannot be represented.
  Status stageMarginalization(Staged* staged);
  // Applies a staged marginalization (it cannot fail); `fresh` holds the tree's cliques made
  // from staged->cliques, by index.
  void commitMarginalization(Staged* staged, const std::vector<Clique*>& fresh,
                             Isam2Result* result);
  // estimate_[k] = θ_k ⊞ δ_k for `keys` (present in θ).
  template <class Keys>
  void refreshEstimate(const Keys& keys);
  // Dogleg step from newton_ into delta_ (§C.12); returns the radius and trials in *result.
  void doglegStep(Isam2Result* result);
  // Empties `slot` of graph_ (it holds a factor), its factor to removed_factor_sink_ (one of
  // the solver's marginal factors to spare_marginals_).
  void deleteFactor(FactorSlot slot);
  // A deleted marginal factor of this solver into spare_marginals_ (destroyed when full).
  void keepMarginal(std::unique_ptr<NonlinearFactor> factor);
  // The slot list of `key` in the variable index, a new (empty) one when the key had none.
  std::vector<FactorSlot>& indexedSlots(Key key);
  // Drops `key` from δ, the Gauss-Newton step and the variable index, keeping their nodes.
  void eraseKeyNodes(Key key);

  Isam2Options options_;
  FactorGraph graph_;
  Values theta_;
  Values estimate_;  // θ ⊞ δ (refreshEstimate)
  // Scratch of commit(): the keys whose δ the back-substitution rewrote (capacity kept, so a
  // steady-state update does not allocate for it).
  std::vector<Key> solved_keys_;
  BayesTree::DeltaMap delta_;   // the step: Gauss-Newton, or the dogleg step
  BayesTree::DeltaMap newton_;  // dogleg only: the Gauss-Newton step (wildfire keeps it)
  double dogleg_delta_ = 0.0;
  using VariableIndex = std::unordered_map<Key, std::vector<FactorSlot>>;
  VariableIndex variable_index_;
  // The nodes of keys that left δ, the Gauss-Newton step and the variable index (with their
  // vectors' storage), for the keys that come next: a sliding window's keys then allocate
  // no hash nodes.
  NodePool<BayesTree::DeltaMap> delta_nodes_, newton_nodes_;
  NodePool<VariableIndex> index_nodes_;
  // leafSubtreeKeys' scratch: its keys (as a list and a set), the cliques walked (by first
  // frontal key, and in order), the walk's stack, the roots found.
  struct LeafWorkspace {
    KeyTable seen, keys;
    std::vector<Key> key_list;
    std::vector<Clique*> stack, walked, roots;
  };
  mutable LeafWorkspace leaf_ws_;
  std::vector<CachedLinearization> linear_cache_;  // by slot
  // Linearization buffers between updates, by CachedLinearization::Form: an update
  // linearizes into buffers taken from here and swaps them with the cache on commit, so the
  // storage circulates instead of being allocated for every relinearized factor. Kept apart
  // by form, so that a buffer holds the storage of one form only (not, after circulating,
  // an IMU factor's Jacobian beside a smart factor's Schur blocks), and only as many as one
  // update relinearizes. The Schur-form ones, whose sizes differ as the tracks' lengths do,
  // are kept by capacity (a best fit in O(log n), takeSpareLinear), with the emptied map
  // nodes kept for the buffers returned later.
  std::array<std::vector<CachedLinearization>, 3> linear_spare_;
  using SchurSpares = std::multimap<int, CachedLinearization>;
  SchurSpares schur_spare_;
  std::vector<SchurSpares::node_type> schur_spare_nodes_;
  std::vector<char> linear_valid_;                 // by slot
  BayesTree tree_;
  long update_count_ = 0;

  // Scratch of eliminateTop, kept between updates so that its buffers are not allocated
  // anew each time.
  struct TopWorkspace {
    KeyTable observed, marked, affected;  // the Staged key lists, as sets
    KeyTable local;                       // key -> variable number in the top problem
    std::vector<Key> vars;                // by variable number
    std::vector<std::vector<int>> lists;  // the factors as variable numbers
    std::vector<std::vector<int>> spare_lists;
    std::vector<int> parents, factors_begin, factors, children_begin, children;  // per clique
    SymbolicWorkspace symbolic_ws;
    SymbolicBayesTree symbolic;
    std::vector<std::tuple<int, std::int64_t, int>> time_rank;  // (group, time, variable)
    std::vector<char> clique_state;        // eliminateInParallel's progress, by clique
    std::vector<Status> clique_status;
    std::vector<int> linearize;            // the factors an update linearizes
    std::vector<Status> linearize_status;  // parallel to linearize
    std::vector<char> slot_removed;  // by slot, all 0 between uses
    KeyTable removed_keys;           // keys of the removed factors
    // commit's: the removed top's keys and orphans, the new cliques in the tree, orphan
    // numbers by first frontal key.
    std::vector<Key> top_keys;
    std::vector<std::unique_ptr<Clique>> orphan_trees;
    std::vector<Clique*> fresh;
    KeyTable orphan_index;
  };
  TopWorkspace top_ws_;
  std::unique_ptr<Staged> staged_;    // update()'s, empty between updates
  std::unique_ptr<ThreadPool> pool_;  // with options_.threads > 1
  FactorSink removed_factor_sink_;
  // By slot: whether the slot holds a marginal factor this solver made. The deleted ones
  // wait in spare_marginals_ (at most kSpareMarginals) for stageMarginalization to re-fill
  // them: a sliding window deletes the marginal of one update in the next.
  std::vector<char> own_marginal_;
  static constexpr std::size_t kSpareMarginals = 4;
  std::vector<std::unique_ptr<LinearizedFactor>> spare_marginals_;
};

}  // namespace canopy
