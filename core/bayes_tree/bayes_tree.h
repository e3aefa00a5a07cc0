// BayesTree: the square-root information matrix of a linearized factor graph, organized
// as a tree of cliques (Kaess et al., "iSAM2", IJRR 2012; seed §C.3–C.6). Each clique holds
// the Gaussian conditional p(F | S) of its frontal variables F given its separator S
// (a subset of its parent's variables) and the marginal factor on S that its elimination
// passed up, cached so that an unchanged subtree (an orphan) need not be re-eliminated.
//
// Ownership: the tree owns its roots, every clique owns its children.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <unordered_map>
#include <unordered_set>
#include <variant>
#include <vector>

#include "core/bayes_tree/clique_elimination.h"
#include "core/common/status.h"
#include "core/graph/key.h"
#include "core/graph/key_table.h"
#include "core/graph/node_pool.h"

namespace canopy {

struct Clique {
  CliqueLayout layout;          // frontals then separator
  GrowMatrix conditional;       // [R_FF R_FS | d], frontalDim() rows (storage only grows)
  CliqueMarginal marginal;      // on the separator, passed to the parent
  Clique* parent = nullptr;
  std::vector<std::unique_ptr<Clique>> children;

  int numFrontals() const { return layout.num_frontals; }
  Key frontal(int i) const { return layout.keys[i]; }
};

struct BayesTreeStats {
  int cliques = 0;
  int max_clique_frontals = 0;  // most frontal variables in one clique
  int max_clique_dim = 0;       // largest frontal + separator dimension
  int height = 0;               // longest root-to-leaf path, in cliques
};

class BayesTree {
 public:
  using DeltaMap = std::unordered_map<Key, Eigen::VectorXd>;

  bool empty() const { return roots_.empty(); }
  const std::vector<std::unique_ptr<Clique>>& roots() const { return roots_; }
  // The clique in which `key` is frontal, or nullptr.
  Clique* cliqueOf(Key key) const;
  std::size_t numKeys() const { return num_keys_; }
  int numCliques() const { return num_cliques_; }

  // Detaches every clique on a path from a clique holding one of `keys` to its root.
  // Returns the detached cliques' frontal keys (the "top") in *top_keys and the subtrees
  // hanging off the removed cliques (the orphans, which keep their cached marginals).
  // Keys not in the tree are ignored. The top keys stay in the key map (as in no clique) so
  // that registering them again allocates nothing; forget() drops one that does not return.
  void removeTop(const std::vector<Key>& keys, std::vector<Key>* top_keys,
                 std::vector<std::unique_ptr<Clique>>* orphans);
  // Lists the keys removeTop(keys) would detach, without changing anything.
  void collectTop(const std::vector<Key>& keys, std::vector<Key>* top_keys) const;

  // Adds `clique` (with its subtree) as a child of `parent`, or as a root when nullptr.
  // Its subtree's keys must already be registered (an orphan's are); a new clique's
  // frontals are registered with registerFrontals().
  Clique* attach(std::unique_ptr<Clique> clique, Clique* parent);
  void registerFrontals(Clique* clique);
  // Drops `key`, in no clique since a removeTop(), from the key map.
  void forget(Key key);
  // A clique for a new part of the tree: one that removeTop() or recycle() let go (its
  // layout, conditional and marginal keep their storage for the caller to overwrite, its
  // child list is empty and keeps its capacity), else a new one.
  std::unique_ptr<Clique> takeSpareClique();
  // `subtree` (detached, not in the tree) kept for takeSpareClique().
  void recycle(std::unique_ptr<Clique> subtree);
  // Removes `clique` and its subtree from the tree (its parent's children or the roots) and
  // unregisters their frontals; returns the subtree.
  std::unique_ptr<Clique> detach(Clique* clique);

  // Back-substitution δ_F = R_FF⁻¹(d - R_FS·δ_S), from the roots down. Cliques in
  // `replaced` (distinct) are always solved; others only when a separator variable changed by more
  // than `threshold` (wildfire, §C.10); threshold 0 with an empty set of replaced cliques
  // still recomputes everything that any change reaches. Returns the number of cliques
  // solved; the frontal keys of the solved cliques (whose δ was rewritten, whether or not by
  // more than the threshold; each once) are appended to *solved_keys when non-null.
  int backSubstitute(const std::vector<Clique*>& replaced, double threshold,
                     DeltaMap* delta, std::vector<Key>* solved_keys = nullptr) const;
  // Full back-substitution of every clique.
  void solveAll(DeltaMap* delta) const;

  // Marginal covariance of `key`'s tangent, computed down the path from the root to the
  // key's clique (only the variables that later cliques on the path need are kept).
  // kNotFound when the key is in no clique.
  Status marginalCovariance(Key key, Eigen::MatrixXd* covariance) const;
  // The joint marginal covariance of `keys` (distinct), blocks in the order given. Keys in
  // different trees are independent (zero cross blocks); within one tree their cliques must
  // lie on one path from the root (the keys of the newest state do, being eliminated last):
  // kInvalidArgument otherwise, kNotFound for a key not in the tree.
  Status jointMarginalCovariance(const std::vector<Key>& keys, Eigen::MatrixXd* covariance) const;

  BayesTreeStats stats() const;
  // Structural invariants (for tests): every key frontal in exactly one clique, separators
  // contained in the parent's variables, the key map consistent. Empty string when valid.
  std::string checkInvariants() const;
  // Every clique, parents before children.
  std::vector<const Clique*> cliquesTopDown() const;

  void clear() {
    roots_.clear();
    clique_of_.clear();
    num_keys_ = 0;
    num_cliques_ = 0;
  }

 private:
  // The cliques on the paths from the cliques of `keys` to their roots, each once, in the
  // order the walks first reach them, into scratch_.top; scratch_.seen then holds their
  // first frontal keys (a clique's identity: a key is frontal in one clique only).
  void topOf(const std::vector<Key>& keys) const;
  std::vector<std::unique_ptr<Clique>> roots_;
  using KeyMap = std::unordered_map<Key, Clique*>;
  KeyMap clique_of_;  // null: in no clique since removeTop()
  NodePool<KeyMap> key_nodes_;  // of keys dropped from clique_of_, for the next new keys
  std::size_t num_keys_ = 0;                    // the non-null entries of clique_of_
  int num_cliques_ = 0;
  // Scratch of topOf, removeTop and backSubstitute, kept so that a steady-state update
  // allocates nothing for it (the tree is used from one thread at a time).
  struct Scratch {
    KeyTable seen, moved;
    std::vector<Clique*> top;
    std::vector<const Clique*> stack;
    Eigen::VectorXd before, rhs;  // the frontals' δ before a clique is solved; solveClique's
    std::vector<int> before_size;
  };
  mutable Scratch scratch_;
  // Cliques removed from the tree, for takeSpareClique(); at most the largest top removed.
  std::vector<std::unique_ptr<Clique>> spare_;
};

// δ_F of one clique from its conditional and the separator's δ (in `delta`); *rhs is its
// workspace.
void solveClique(const Clique& clique, BayesTree::DeltaMap* delta, Eigen::VectorXd* rhs);

}  // namespace canopy
