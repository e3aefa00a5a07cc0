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
#include <unordered_map>
#include <vector>

#include "core/bayes_tree/bayes_tree.h"
#include "core/graph/factor_graph.h"
#include "core/graph/values.h"
#include "core/isam2/isam2_options.h"

namespace canopy {

class Isam2 {
 public:
  explicit Isam2(const Isam2Options& options = Isam2Options());

  // Takes ownership of the factors in `new_factors` (its slots are read in order; the
  // result maps them to the solver's slots). On failure nothing changes and the factors
  // are dropped.
  Isam2Result update(FactorGraph&& new_factors, const Values& new_values,
                     const Isam2UpdateParams& params = Isam2UpdateParams());

  // θ ⊞ δ for every variable, or for one (kNotFound when absent).
  Values calculateEstimate() const;
  Status calculateEstimate(Key key, Value* out) const;
  // θ ⊞ δ with a full back-substitution (no wildfire), as batch elimination would give.
  Values calculateBestEstimate() const;
  // Marginal covariance of `key` in its tangent space at the linearization point (from the
  // conditionals on the path from the root to the key's clique).
  Status marginalCovariance(Key key, Eigen::MatrixXd* covariance) const;

  const Values& linearizationPoint() const { return theta_; }
  const BayesTree::DeltaMap& delta() const { return delta_; }
  const FactorGraph& factors() const { return graph_; }
  const BayesTree& bayesTree() const { return tree_; }
  const Isam2Options& options() const { return options_; }
  // Slots of the factors on `key` (empty when the key is unknown).
  const std::vector<FactorSlot>& factorsOf(Key key) const;

 private:
  struct Staged;
  Status validate(const FactorGraph& new_factors, const Values& new_values,
                  const Isam2UpdateParams& params) const;
  Status thresholdFor(Key key, int dim, Eigen::VectorXd* threshold) const;
  Status stageAndEliminate(Staged* staged);
  Status eliminateTop(Staged* staged);
  void commit(Staged* staged, Isam2Result* result);
  void rollback(Staged* staged);
  // Dogleg step from newton_ into delta_ (§C.12); returns the radius and trials in *result.
  void doglegStep(Isam2Result* result);

  Isam2Options options_;
  FactorGraph graph_;
  Values theta_;
  BayesTree::DeltaMap delta_;   // the step: Gauss-Newton, or the dogleg step
  BayesTree::DeltaMap newton_;  // dogleg only: the Gauss-Newton step (wildfire keeps it)
  double dogleg_delta_ = 0.0;
  std::unordered_map<Key, std::vector<FactorSlot>> variable_index_;
  std::vector<JacobianFactor> linear_cache_;  // by slot
  std::vector<char> linear_valid_;            // by slot
  BayesTree tree_;
  long update_count_ = 0;
};

}  // namespace canopy
