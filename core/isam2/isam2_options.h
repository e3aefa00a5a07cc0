// Options, per-update parameters and results of Isam2 (isam2.h). Names follow GTSAM's
// ISAM2Params / ISAM2UpdateParams / ISAM2Result where the meaning is the same.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "core/bayes_tree/clique_elimination.h"
#include "core/common/status.h"
#include "core/graph/factor_graph.h"
#include "core/graph/key.h"

namespace canopy {

// Powell's dogleg on the Bayes tree (Rosen, Kaess, Dellaert, "Incremental trust-region
// methods for robust SLAM", ICRA 2012; seed §C.12): the step is a combination of the
// Gauss-Newton step and the steepest-descent (Cauchy) step inside a trust region whose
// radius adapts to how well the linear model predicted the nonlinear error.
struct DoglegOptions {
  double initial_delta = 1.0;        // trust-region radius at the first update
  double wildfire_threshold = 1e-5;  // for the Gauss-Newton back-substitution under dogleg
  int max_trials = 10;               // radius reductions per update before giving up
};

struct Isam2Options {
  enum class Optimizer { kGaussNewton, kDogleg };
  Optimizer optimizer = Optimizer::kGaussNewton;
  DoglegOptions dogleg;

  // A variable is relinearized when its δ exceeds the threshold (fluid relinearization,
  // seed §C.9): with the scalar form when max |δ_i| > relinearize_threshold; with the
  // per-character form (used whenever it is non-empty) when any |δ_i| > thresholds[chr][i],
  // e.g. {'x': (rot, rot, rot, trans, trans, trans), 'v': ..., 'b': ...}. A key whose
  // character is missing from a non-empty map, or whose vector has the wrong size, makes
  // update() fail with kInvalidArgument (state unchanged).
  double relinearize_threshold = 0.1;
  std::map<char, Eigen::VectorXd> relinearize_thresholds;
  // Check for relinearization only every relinearize_skip-th update.
  int relinearize_skip = 10;
  bool enable_relinearization = true;
  // Back-substitution stops descending where δ changed by less than this (seed §C.10).
  double wildfire_threshold = 0.001;
  Factorization factorization = Factorization::kCholesky;
  // Keep the linearization of factors whose variables were not relinearized.
  bool cache_linearized_factors = true;
  // Put new factors into the slots of removed ones (bounded slot numbers).
  bool find_unused_factor_slots = true;
  // Compute the nonlinear error of the whole graph at the estimate θ ⊞ δ before and after
  // each update (O(N); the new factors count only after).
  bool evaluate_nonlinear_error = false;
  bool enable_detailed_results = false;
  // Re-eliminate the whole tree when the affected top holds more than this fraction of the
  // variables (1.0: only when it holds them all anyway).
  double full_reelimination_fraction = 1.0;
  // Threads for linearizing the top's factors and eliminating independent subtrees (seed
  // §C.18); 1 runs everything on the caller's thread. Results are bit-identical for any
  // count: each factor and clique is computed by the same arithmetic whichever thread runs
  // it, and results are combined in a fixed order.
  int threads = 1;
  // Fault injection, for tests only: when set, called with the keys an update is about to
  // marginalize, after their marginal factors are built and before anything is committed;
  // a non-ok status fails the update there, as a marginal that cannot be represented would.
  std::function<Status(const std::vector<Key>& marginalized)> marginalization_fault;
};

struct Isam2UpdateParams {
  std::vector<FactorSlot> remove_factor_slots;
  // Factors of the solver that gained keys in place since the last update (through
  // Isam2::mutableFactor, e.g. SmartStereoFactor::addObservation): (slot, new key), one entry
  // per new key, each key at the end of the factor's keys() and in θ or new. The update
  // treats such a factor as removed and added again in its slot (relinearized, its keys
  // re-eliminated), without a new factor. On failure the solver is unchanged, and the
  // caller takes the extension back.
  std::vector<std::pair<FactorSlot, Key>> extended_factor_keys;
  // key → group ≥ 0: inside the re-eliminated top, variables of a group are eliminated
  // before those of any higher group (higher groups end up nearer the root).
  std::unordered_map<Key, int> constrained_keys;
  // The group of every key not in constrained_keys. Cliques never mix variables of
  // different groups (given or implied), so a group eliminated first ends up in cliques of
  // its own: what marginalizeLeaves needs.
  int unconstrained_group = 0;
  // When set (a set that outlives the update): keys never relinearized in this update,
  // whatever their δ.
  const std::unordered_set<Key>* no_relin_keys = nullptr;
  // When set (values that outlive the update): first-estimate Jacobians (factor.h,
  // linearizeFej): every factor linearized in this update that touches a key held here has
  // its Jacobians taken at these values, its residual at θ. Cached linearizations are kept
  // as usual, so a key's first estimate should only ever be set to its θ (e.g. when a
  // marginal first takes it, FixedLagSmoother's kFej) or removed.
  const Values* first_estimates = nullptr;
  // Re-eliminated even if no new factor touches them.
  std::vector<Key> extra_reelim_keys;
  // Check every variable for relinearization now, ignoring relinearize_skip.
  bool force_relinearize = false;
  // No relinearization at all in this update (re-elimination only).
  bool skip_relinearization = false;
  // When set (a key -> time map that outlives the update, e.g. a fixed-lag smoother's key
  // timestamps): inside each group, variables are eliminated in the order of their times,
  // oldest first, keys without a time last, and cliques never mix variables of different
  // times. Old keys then always sit in leaf cliques of their own, so marginalizing them
  // needs no re-elimination; and new factors near the newest keys re-eliminate only the
  // path from their oldest key to the root.
  const std::unordered_map<Key, std::int64_t>* order_by_time = nullptr;
  // Marginalized out exactly (as Isam2::marginalizeLeaves does) in the same transaction as
  // the update: if the update or the marginalization fails, nothing changes. Each key is in
  // the solver or new, and must be a leaf of the tree the update leaves (e.g. constrained
  // into group 0 with everything below it re-eliminated); keys that the update leaves with
  // no factor are dropped as unused instead.
  std::vector<Key> marginalize_keys;
};

struct Isam2KeyDetail {
  bool is_new = false;
  bool above_relin_threshold = false;
  bool relinearized = false;
  bool reeliminated = false;
  bool observed = false;  // touched by a new factor
};

struct Isam2Result {
  Status status;
  // The slot of each new factor, in the order of the new graph's slots.
  std::vector<FactorSlot> new_factor_slots;
  int variables_relinearized = 0;
  int variables_reeliminated = 0;
  int factors_recalculated = 0;  // factors linearized anew in this update
  int cliques_reeliminated = 0;  // the affected top
  int cliques_solved = 0;        // by back-substitution
  int cliques = 0;               // in the tree after the update
  bool full_reelimination = false;
  std::vector<Key> keys_with_removed_factors;
  std::vector<Key> unused_keys;  // left with no factors, and removed from the system
  // Of params.marginalize_keys: the keys marginalized (sorted), the slots of the marginal
  // factors added, and the slots of the factors deleted with the keys.
  std::vector<Key> marginalized_keys;
  std::vector<FactorSlot> marginal_factor_slots;
  std::vector<FactorSlot> marginalized_factor_slots;
  std::optional<double> error_before;
  std::optional<double> error_after;
  std::unordered_map<Key, Isam2KeyDetail> detail;  // when enable_detailed_results
  double seconds_total = 0.0;
  double seconds_relinearize = 0.0;  // finding keys and relinearizing factors
  double seconds_ordering = 0.0;     // CCOLAMD + symbolic elimination
  double seconds_eliminate = 0.0;    // numeric elimination of the top
  double seconds_backsubstitute = 0.0;
  double seconds_marginalize = 0.0;  // building and committing the marginal factors
  // Dogleg only: the trust-region radius after the update and the steps tried.
  double dogleg_delta = 0.0;
  int dogleg_trials = 0;

  // Back to a default-constructed result, the vectors and the map keeping their storage (for
  // a caller that reuses one result for every update).
  void clear();
};

}  // namespace canopy
