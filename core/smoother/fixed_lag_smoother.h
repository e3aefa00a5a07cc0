// FixedLagSmoother: incremental fixed-lag smoothing on Isam2 (seed §C.11).
//
// Every key may carry a timestamp (int64 nanoseconds). The keys whose timestamp is older
// than (newest timestamp - lag) are marginalized out exactly in the same Isam2 transaction
// as the update (Isam2UpdateParams::marginalize_keys, as Isam2::marginalizeLeaves does),
// which leaves linear marginal factors on the keys they were connected to. Isam2 eliminates the keys in the order of their timestamps, and its
// cliques never mix timestamps, so the leaving keys are already leaf cliques and each
// update re-eliminates only the path from what changed to the root, not the window (when
// they are not leaves, after a lag change or a re-stamp, the same update first makes them
// leaves: constrained group 0, forced into the re-eliminated top). Keys without a
// timestamp are never marginalized and are eliminated last.
//
// Memory is bounded by the window: factor slots are reused, and nothing of a marginalized
// key is kept. Failures are statuses and leave the smoother as it was: the update and its
// marginalization commit together or not at all.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <ostream>
#include <set>
#include <utility>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "core/graph/factor_graph.h"
#include "core/graph/node_pool.h"
#include "core/graph/values.h"
#include "core/isam2/isam2.h"

namespace canopy {

using KeyTimestamps = std::unordered_map<Key, std::int64_t>;

// How the keys a marginal factor touches (its linearization point x₀ for them) are
// linearized afterwards. The marginal itself is a LinearizedFactor, evaluated through its
// first-order model b - A·(x ⊟ x₀) wherever x is.
enum class MarginalLinearization {
  // They relinearize like any key, every factor on them at the current estimate: the
  // marginal's Jacobians (at x₀) and the other factors' (at x) then disagree, and the prior
  // can claim information it does not have about a moved state (e.g. about unobservable
  // directions: Huang et al., IJRR 2010).
  kFree,
  // They are never relinearized (GTSAM's fixed variables): every factor on them stays
  // linearized at x₀, residuals included, however far the estimate moves from it.
  kFrozen,
  // First-estimate Jacobians (Basalt): they relinearize, every factor on them is linearized
  // with its Jacobians at the key's first estimate (the x₀ of the first marginal that took
  // the key, kept while a marginal touches it) and its residual at the current estimate
  // (NonlinearFactor::linearizeFej).
  kFej,
};
const char* toString(MarginalLinearization policy);

struct FixedLagSmootherOptions {
  std::int64_t lag_ns = 0;  // keys older than (newest - lag_ns) are marginalized
  Isam2Options isam2;       // find_unused_factor_slots is forced on
  // kFej by measurement (issue 16 §2, vio/backend/backend_params.h).
  MarginalLinearization marginal_linearization = MarginalLinearization::kFej;
};

struct FixedLagResult {
  Status status;
  Isam2Result isam2;                         // of the update and its marginalization
  std::vector<FactorSlot> new_factor_slots;  // the smoother's slot of each new factor, in order
  std::vector<Key> marginalized_keys;
  std::vector<FactorSlot> marginal_factor_slots;  // linear marginal factors added
  std::vector<FactorSlot> removed_factor_slots;   // removed by marginalization
  int factors_removed_by_user = 0;
  // The leaving keys were not leaves before the update (after a lag change or a re-stamp)
  // and had to be forced into its re-eliminated top.
  bool forced_leaves = false;
  int cliques = 0;
  double seconds_update = 0.0;
  double seconds_marginalize = 0.0;
  double seconds_total = 0.0;

  // Back to a default-constructed result, the vectors keeping their storage.
  void clear();
};

class FixedLagSmoother {
 public:
  explicit FixedLagSmoother(const FixedLagSmootherOptions& options = FixedLagSmootherOptions());

  // Adds `new_factors` and `new_values`, records `timestamps` (new keys, or updates of
  // existing ones), removes `remove_slots`, then marginalizes the keys that fell out of the
  // window. `extended_factor_keys` names the factors extended in place since the last
  // update (mutableFactor; Isam2UpdateParams::extended_factor_keys). On failure the status
  // says why and nothing changed (the caller takes back its extensions).
  FixedLagResult update(FactorGraph&& new_factors, const Values& new_values,
                        const KeyTimestamps& timestamps,
                        const std::vector<FactorSlot>& remove_slots = {},
                        const std::vector<std::pair<FactorSlot, Key>>& extended_factor_keys = {});
  // The same, into *result (cleared first, its storage reused: a steady-state update with a
  // reused result allocates nothing for it). Returns result->status.
  Status update(FactorGraph&& new_factors, const Values& new_values,
                const KeyTimestamps& timestamps, const std::vector<FactorSlot>& remove_slots,
                const std::vector<std::pair<FactorSlot, Key>>& extended_factor_keys,
                FixedLagResult* result);

  // The keys that an update with `new_timestamps` (new keys, or re-stamps of existing
  // ones) will marginalize: those older than (newest - lag), the newest over the recorded
  // and the new timestamps; sorted. The smoother's one window rule, for callers that
  // prepare for it (e.g. a back end that stops extending factors on leaving keys).
  std::vector<Key> keysLeaving(const KeyTimestamps& new_timestamps) const;
  // The same into *keys (cleared first, its storage reused).
  void keysLeaving(const KeyTimestamps& new_timestamps, std::vector<Key>* keys) const;

  std::int64_t lag() const { return options_.lag_ns; }
  void setLag(std::int64_t lag_ns) { options_.lag_ns = lag_ns; }
  const KeyTimestamps& timestamps() const { return timestamps_; }
  // The newest timestamp seen (INT64_MIN before any).
  std::int64_t latestTimestamp() const { return latest_; }

  Values calculateEstimate() const { return isam_.calculateEstimate(); }
  // θ ⊞ δ of the window, maintained by each update (no copy).
  const Values& estimate() const { return isam_.estimate(); }
  Status calculateEstimate(Key key, Value* out) const { return isam_.calculateEstimate(key, out); }
  template <class T>
  Status calculateEstimate(Key key, T* out) const;
  Status marginalCovariance(Key key, Eigen::MatrixXd* covariance) const {
    return isam_.marginalCovariance(key, covariance);
  }
  Status jointMarginalCovariance(const std::vector<Key>& keys, Eigen::MatrixXd* covariance) const {
    return isam_.jointMarginalCovariance(keys, covariance);
  }

  // The live factors by slot (user factors and marginal factors).
  const FactorGraph& factors() const { return isam_.factors(); }
  // See Isam2::mutableFactor.
  NonlinearFactor* mutableFactor(FactorSlot slot) { return isam_.mutableFactor(slot); }
  // See Isam2::setRemovedFactorSink (removed slots and marginalized factors alike).
  void setRemovedFactorSink(Isam2::FactorSink sink) { isam_.setRemovedFactorSink(std::move(sink)); }
  const Isam2& isam2() const { return isam_; }
  const Isam2Result& lastIsam2Result() const { return last_isam2_; }
  // The first estimates of the keys a marginal touches (kFej; empty otherwise).
  const Values& firstEstimates() const { return first_estimates_; }
  // An exact text image of the whole state (Isam2::writeState, then the timestamps and their
  // time index, the marginal slots and key counts, the lag): for tests that compare states
  // bit for bit.
  void writeState(std::ostream* out) const;

 private:
  Status validate(const Values& new_values, const KeyTimestamps& timestamps) const;
  // timestamps_ and by_time_ together.
  void setTimestamp(Key key, std::int64_t t);
  void eraseTimestamp(Key key);
  // marginal_slots_, marginal_key_refs_, marginal_keys_ and first_estimates_ together: a
  // slot's keys are counted when it is added; when it is released its keys wait in
  // released_keys_ until unrefReleasedKeys().
  void addMarginalSlot(FactorSlot slot);
  void releaseMarginalSlot(FactorSlot slot);
  void unrefReleasedKeys();

  FixedLagSmootherOptions options_;
  Isam2 isam_;
  using TimeIndex = std::set<std::pair<std::int64_t, Key>>;
  KeyTimestamps timestamps_;
  TimeIndex by_time_;  // timestamps_ ordered by time
  std::int64_t latest_;
  Isam2Result last_isam2_;
  // Slots holding marginal factors, with their keys; and each key a marginal factor touches,
  // with the number of marginal factors on it (the keys kFrozen freezes), and under kFej its
  // first estimate (its θ when the first of them was added).
  using MarginalSlots = std::unordered_map<FactorSlot, std::vector<Key>>;
  using KeyRefs = std::unordered_map<Key, int>;
  MarginalSlots marginal_slots_;
  KeyRefs marginal_key_refs_;
  std::unordered_set<Key> marginal_keys_;
  Values first_estimates_;
  std::vector<Key> released_keys_;
  // The nodes of erased entries (and a marginal slot's key storage), for the next ones: the
  // window's keys and marginals come and go every update without allocating.
  NodePool<KeyTimestamps> timestamp_nodes_;
  NodePool<TimeIndex> time_nodes_;
  NodePool<MarginalSlots> marginal_slot_nodes_;
  NodePool<KeyRefs> key_ref_nodes_;
  NodePool<std::unordered_set<Key>> marginal_key_nodes_;
  // update()'s scratch, kept for its storage: the leaving keys, the timestamps a failure
  // restores, the keys below the leaving ones, the Isam2 parameters.
  std::vector<Key> leaving_;
  std::vector<std::pair<Key, std::optional<std::int64_t>>> undo_;
  std::vector<Key> below_;
  Isam2UpdateParams params_;
};

template <class T>
Status FixedLagSmoother::calculateEstimate(Key key, T* out) const {
  Value value;
  CANOPY_RETURN_IF_ERROR(isam_.calculateEstimate(key, &value));
  if (const T* typed = std::get_if<T>(&value)) {
    *out = *typed;
    return Status::ok();
  }
  return Status(StatusCode::kWrongType,
                "FixedLagSmoother: " + key.toString() + " holds a " + typeName(value));
}

}  // namespace canopy
