#include "core/smoother/fixed_lag_smoother.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include "core/common/reset_keeping_storage.h"
#include "core/common/timing.h"

namespace canopy {
namespace {

using Clock = SteadyClock;

Isam2Options withSlotReuse(Isam2Options options) {
  options.find_unused_factor_slots = true;  // memory bounded by the window
  return options;
}

}  // namespace

const char* toString(MarginalLinearization policy) {
  switch (policy) {
    case MarginalLinearization::kFree:
      return "free";
    case MarginalLinearization::kFrozen:
      return "frozen";
    case MarginalLinearization::kFej:
      return "fej";
  }
  return "unknown";
}

FixedLagSmoother::FixedLagSmoother(const FixedLagSmootherOptions& options)
    : options_(options),
      isam_(withSlotReuse(options.isam2)),
      latest_(std::numeric_limits<std::int64_t>::min()) {}

Status FixedLagSmoother::validate(const Values& new_values, const KeyTimestamps& timestamps) const {
  if (options_.lag_ns < 0) {
    return Status(StatusCode::kInvalidArgument,
                  "FixedLagSmoother: lag is negative (" + std::to_string(options_.lag_ns) + " ns)");
  }
  for (const auto& [key, t] : timestamps) {
    if (!new_values.exists(key) && !isam_.linearizationPoint().exists(key)) {
      return Status(StatusCode::kNotFound, "FixedLagSmoother: timestamp " + std::to_string(t) +
                                               " ns for key " + key.toString() +
                                               ", which is neither new nor in the smoother");
    }
  }
  return Status::ok();
}

void FixedLagResult::clear() {
  resetKeepingStorage(this, &FixedLagResult::isam2, &FixedLagResult::new_factor_slots,
                      &FixedLagResult::marginalized_keys, &FixedLagResult::marginal_factor_slots,
                      &FixedLagResult::removed_factor_slots);
}

std::vector<Key> FixedLagSmoother::keysLeaving(const KeyTimestamps& new_timestamps) const {
  std::vector<Key> keys;
  keysLeaving(new_timestamps, &keys);
  return keys;
}

void FixedLagSmoother::keysLeaving(const KeyTimestamps& new_timestamps,
                                   std::vector<Key>* keys_out) const {
  std::int64_t latest = latest_;
  for (const auto& [key, t] : new_timestamps) latest = std::max(latest, t);
  std::vector<Key>& keys = *keys_out;
  keys.clear();
  if (latest == std::numeric_limits<std::int64_t>::min()) return;
  const std::int64_t cutoff = latest - options_.lag_ns;
  // The recorded keys older than the cutoff, oldest first, unless re-stamped; then the new
  // and re-stamped ones (a new timestamp overrides the recorded one).
  for (auto it = by_time_.begin(); it != by_time_.end() && it->first < cutoff; ++it) {
    if (new_timestamps.count(it->second) == 0) keys.push_back(it->second);
  }
  for (const auto& [key, t] : new_timestamps) {
    if (t < cutoff) keys.push_back(key);
  }
  std::sort(keys.begin(), keys.end());
}

void FixedLagSmoother::setTimestamp(Key key, std::int64_t t) {
  auto [it, inserted] = timestamp_nodes_.tryEmplace(&timestamps_, key);
  if (!inserted) time_nodes_.erase(&by_time_, {it->second, key});
  it->second = t;
  time_nodes_.insert(&by_time_, {t, key});
}

void FixedLagSmoother::eraseTimestamp(Key key) {
  auto it = timestamps_.find(key);
  if (it == timestamps_.end()) return;
  time_nodes_.erase(&by_time_, {it->second, key});
  timestamp_nodes_.erase(&timestamps_, it);
}

void FixedLagSmoother::addMarginalSlot(FactorSlot slot) {
  const std::vector<Key>& keys = isam_.factors().at(slot)->keys();
  // A kept node's vector takes the keys into its storage.
  marginal_slot_nodes_.tryEmplace(&marginal_slots_, slot)
      .first->second.assign(keys.begin(), keys.end());
  for (Key k : keys) {
    const auto [ref, inserted] = key_ref_nodes_.tryEmplace(&marginal_key_refs_, k);
    if (inserted) ref->second = 0;
    if (ref->second++ != 0) continue;
    marginal_key_nodes_.insert(&marginal_keys_, k);
    // The marginal was taken at θ (Isam2 marginalization): its x₀ for k, and, for a key no
    // marginal touched before, the point every factor on k was last linearized at, so
    // cached linearizations stay valid.
    if (options_.marginal_linearization == MarginalLinearization::kFej) {
      first_estimates_.insertOrAssign(k, *isam_.linearizationPoint().findValue(k));
    }
  }
}

void FixedLagSmoother::releaseMarginalSlot(FactorSlot slot) {
  auto it = marginal_slots_.find(slot);
  if (it == marginal_slots_.end()) return;
  released_keys_.insert(released_keys_.end(), it->second.begin(), it->second.end());
  marginal_slot_nodes_.erase(&marginal_slots_, it);
}

void FixedLagSmoother::unrefReleasedKeys() {
  for (Key k : released_keys_) {
    auto r = marginal_key_refs_.find(k);
    if (--r->second == 0) {
      key_ref_nodes_.erase(&marginal_key_refs_, r);
      marginal_key_nodes_.erase(&marginal_keys_, k);
      first_estimates_.erase(k);
    }
  }
  released_keys_.clear();
}

FixedLagResult FixedLagSmoother::update(FactorGraph&& new_factors, const Values& new_values,
                                        const KeyTimestamps& timestamps,
                                        const std::vector<FactorSlot>& remove_slots,
                                        const std::vector<std::pair<FactorSlot, Key>>& extended_factor_keys) {
  FixedLagResult result;
  (void)update(std::move(new_factors), new_values, timestamps, remove_slots, extended_factor_keys,
               &result);
  return result;
}

Status FixedLagSmoother::update(FactorGraph&& new_factors, const Values& new_values,
                                const KeyTimestamps& timestamps,
                                const std::vector<FactorSlot>& remove_slots,
                                const std::vector<std::pair<FactorSlot, Key>>& extended_factor_keys,
                                FixedLagResult* result_ptr) {
  const auto t0 = Clock::now();
  FixedLagResult& result = *result_ptr;
  result.clear();
  result.status = validate(new_values, timestamps);
  if (!result.status.isOk()) return result.status;

  // The window after this update, and the keys that fall out of it. The staged timestamps
  // are committed only if the update succeeds (undo holds what they replaced).
  std::int64_t latest = latest_;
  for (const auto& [key, t] : timestamps) latest = std::max(latest, t);
  std::vector<Key>& leaving = leaving_;
  keysLeaving(timestamps, &leaving);
  std::vector<std::pair<Key, std::optional<std::int64_t>>>& undo = undo_;
  undo.clear();
  for (const auto& [key, t] : timestamps) {
    const auto it = timestamps_.find(key);
    undo.emplace_back(key, it == timestamps_.end() ? std::nullopt
                                                   : std::optional<std::int64_t>(it->second));
    setTimestamp(key, t);
  }

  // Keys are eliminated in time order and cliques never mix times (order_by_time), so the
  // leaving keys are normally leaves already and marginalizeLeaves prunes them without any
  // re-elimination. When they are not (a lag change, a re-stamped key), they are put in
  // constrained group 0 and forced into the re-eliminated top with everything below them,
  // whatever the new factors touch (GTSAM #1638), so that they end up in leaf cliques.
  // The parameters are a member, reused for their storage: every field the smoother uses is
  // set here.
  Isam2UpdateParams& params = params_;
  params.remove_factor_slots.assign(remove_slots.begin(), remove_slots.end());
  params.extended_factor_keys.assign(extended_factor_keys.begin(), extended_factor_keys.end());
  params.order_by_time = &timestamps_;
  params.constrained_keys.clear();
  params.unconstrained_group = 0;
  params.extra_reelim_keys.clear();
  params.no_relin_keys = nullptr;
  params.first_estimates = nullptr;
  std::vector<Key>& below = below_;
  below.clear();
  if (!leaving.empty() && !isam_.leafSubtreeKeys(leaving, &below)) {
    result.forced_leaves = true;
    for (Key k : leaving) params.constrained_keys[k] = 0;
    params.unconstrained_group = 1;
    params.extra_reelim_keys = below;
    for (Key k : leaving) {
      if (isam_.linearizationPoint().exists(k)) params.extra_reelim_keys.push_back(k);
    }
  }
  switch (options_.marginal_linearization) {
    case MarginalLinearization::kFree:
      break;
    case MarginalLinearization::kFrozen:
      params.no_relin_keys = &marginal_keys_;
      break;
    case MarginalLinearization::kFej:
      params.first_estimates = &first_estimates_;
      break;
  }
  // The update and the marginalization are one Isam2 transaction: the marginal factors are
  // built from the tree the update is about to leave, before anything is committed, so a
  // failure of either leaves the solver untouched.
  params.marginalize_keys.assign(leaving.begin(), leaving.end());

  const auto t_update = Clock::now();
  (void)isam_.update(std::move(new_factors), new_values, params, &result.isam2);
  result.seconds_update = secondsSince(t_update) - result.isam2.seconds_marginalize;
  result.seconds_marginalize = result.isam2.seconds_marginalize;
  if (!result.isam2.status.isOk()) {
    for (const auto& [key, t] : undo) {
      if (t) {
        setTimestamp(key, *t);
      } else {
        eraseTimestamp(key);
      }
    }
    result.status = result.isam2.status;
    return result.status;
  }
  // Committed: the smoother's own bookkeeping follows (nothing below can fail).
  latest_ = latest;
  result.new_factor_slots = result.isam2.new_factor_slots;
  result.factors_removed_by_user = static_cast<int>(remove_slots.size());
  result.marginalized_keys = result.isam2.marginalized_keys;
  result.marginal_factor_slots = result.isam2.marginal_factor_slots;
  result.removed_factor_slots = result.isam2.marginalized_factor_slots;
  // The removed marginals' slots go first (a new marginal may reuse one), their keys'
  // references after the new marginals' are counted: a key that passes from an old marginal
  // to a new one keeps its first estimate.
  for (FactorSlot s : remove_slots) releaseMarginalSlot(s);
  for (Key k : result.isam2.unused_keys) eraseTimestamp(k);
  for (FactorSlot s : result.removed_factor_slots) releaseMarginalSlot(s);
  for (FactorSlot s : result.marginal_factor_slots) addMarginalSlot(s);
  unrefReleasedKeys();
  for (Key k : result.marginalized_keys) eraseTimestamp(k);
  last_isam2_ = result.isam2;
  result.cliques = isam_.bayesTree().numCliques();
  result.seconds_total = secondsSince(t0);
  return result.status;
}

void FixedLagSmoother::writeState(std::ostream* out_ptr) const {
  std::ostream& out = *out_ptr;
  isam_.writeState(out_ptr);
  out << "lag " << options_.lag_ns << " latest " << latest_ << "\n";
  const std::map<Key, std::int64_t> stamps(timestamps_.begin(), timestamps_.end());
  out << "timestamps " << stamps.size() << "\n";
  for (const auto& [key, t] : stamps) out << "  " << key << " " << t << "\n";
  out << "by time " << by_time_.size() << "\n";
  for (const auto& [t, key] : by_time_) out << "  " << t << " " << key << "\n";
  const std::map<FactorSlot, std::vector<Key>> slots(marginal_slots_.begin(),
                                                     marginal_slots_.end());
  out << "marginal slots " << slots.size() << "\n";
  for (const auto& [slot, keys] : slots) {
    out << "  " << slot;
    for (Key k : keys) out << " " << k;
    out << "\n";
  }
  const std::map<Key, int> refs(marginal_key_refs_.begin(), marginal_key_refs_.end());
  out << "marginal keys " << refs.size() << " " << marginal_keys_.size() << "\n";
  for (const auto& [key, n] : refs) {
    out << "  " << key << " " << n << (marginal_keys_.count(key) != 0 ? "" : " unfrozen")
        << (first_estimates_.exists(key) ? " first estimate" : "") << "\n";
  }
  out << "last isam2 update " << last_isam2_.status.toString() << " "
      << last_isam2_.new_factor_slots.size() << " new, " << last_isam2_.cliques << " cliques\n";
}

}  // namespace canopy
