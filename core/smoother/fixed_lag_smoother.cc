#include "core/smoother/fixed_lag_smoother.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>

#include "core/common/timing.h"

namespace canopy {
namespace {

using Clock = SteadyClock;

Isam2Options withSlotReuse(Isam2Options options) {
  options.find_unused_factor_slots = true;  // memory bounded by the window
  return options;
}

}  // namespace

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

std::vector<Key> FixedLagSmoother::keysLeaving(const KeyTimestamps& new_timestamps) const {
  std::int64_t latest = latest_;
  for (const auto& [key, t] : new_timestamps) latest = std::max(latest, t);
  std::vector<Key> keys;
  if (latest == std::numeric_limits<std::int64_t>::min()) return keys;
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
  return keys;
}

void FixedLagSmoother::setTimestamp(Key key, std::int64_t t) {
  auto [it, inserted] = timestamps_.try_emplace(key, t);
  if (!inserted) {
    by_time_.erase({it->second, key});
    it->second = t;
  }
  by_time_.insert({t, key});
}

void FixedLagSmoother::eraseTimestamp(Key key) {
  auto it = timestamps_.find(key);
  if (it == timestamps_.end()) return;
  by_time_.erase({it->second, key});
  timestamps_.erase(it);
}

void FixedLagSmoother::addMarginalSlot(FactorSlot slot) {
  const std::vector<Key>& keys = isam_.factors().at(slot)->keys();
  if (marginal_slot_.size() <= slot) {
    marginal_slot_.resize(slot + 1, 0);
    marginal_slot_keys_.resize(slot + 1);
  }
  marginal_slot_[slot] = 1;
  marginal_slot_keys_[slot].assign(keys.begin(), keys.end());
  ++num_marginal_slots_;
}

void FixedLagSmoother::referenceMarginalKeys(FactorSlot slot) {
  for (Key k : isam_.factors().at(slot)->keys()) {
    if (marginal_key_refs_[k]++ == 0) marginal_keys_.insert(k);
  }
}

void FixedLagSmoother::eraseMarginalSlot(FactorSlot slot) {
  if (slot >= marginal_slot_.size() || marginal_slot_[slot] == 0) return;
  for (Key k : marginal_slot_keys_[slot]) {
    auto r = marginal_key_refs_.find(k);
    if (--r->second == 0) {
      marginal_key_refs_.erase(r);
      marginal_keys_.erase(k);
    }
  }
  marginal_slot_[slot] = 0;
  marginal_slot_keys_[slot].clear();
  --num_marginal_slots_;
}

FixedLagResult FixedLagSmoother::update(FactorGraph&& new_factors, const Values& new_values,
                                        const KeyTimestamps& timestamps,
                                        const std::vector<FactorSlot>& remove_slots,
                                        const std::vector<std::pair<FactorSlot, Key>>& extended_factor_keys) {
  const auto t0 = Clock::now();
  FixedLagResult result;
  result.status = validate(new_values, timestamps);
  if (!result.status.isOk()) return result;

  // The window after this update, and the keys that fall out of it. The staged timestamps
  // are committed only if the update succeeds (undo holds what they replaced).
  std::int64_t latest = latest_;
  for (const auto& [key, t] : timestamps) latest = std::max(latest, t);
  const std::vector<Key> leaving = keysLeaving(timestamps);
  std::vector<std::pair<Key, std::optional<std::int64_t>>> undo;
  undo.reserve(timestamps.size());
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
  Isam2UpdateParams params;
  params.remove_factor_slots = remove_slots;
  params.extended_factor_keys = extended_factor_keys;
  params.order_by_time = &timestamps_;
  std::vector<Key> below;
  if (!leaving.empty() && !isam_.leafSubtreeKeys(leaving, &below)) {
    result.forced_leaves = true;
    for (Key k : leaving) params.constrained_keys[k] = 0;
    params.unconstrained_group = 1;
    params.extra_reelim_keys = below;
    for (Key k : leaving) {
      if (isam_.linearizationPoint().exists(k)) params.extra_reelim_keys.push_back(k);
    }
  }
  if (options_.fix_marginal_linearization) params.no_relin_keys = &marginal_keys_;
  // The update and the marginalization are one Isam2 transaction: the marginal factors are
  // built from the tree the update is about to leave, before anything is committed, so a
  // failure of either leaves the solver untouched.
  params.marginalize_keys = leaving;

  const auto t_update = Clock::now();
  result.isam2 = isam_.update(std::move(new_factors), new_values, params);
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
    return result;
  }
  // Committed: the smoother's own bookkeeping follows (nothing below can fail).
  latest_ = latest;
  result.new_factor_slots = result.isam2.new_factor_slots;
  result.factors_removed_by_user = static_cast<int>(remove_slots.size());
  result.marginalized_keys = result.isam2.marginalized_keys;
  result.marginal_factor_slots = result.isam2.marginal_factor_slots;
  result.removed_factor_slots = result.isam2.marginalized_factor_slots;
  // The new marginals' keys are counted before the replaced marginals release theirs: a key on
  // both (most are) keeps its entries instead of losing and regaining them every update.
  for (FactorSlot s : result.marginal_factor_slots) referenceMarginalKeys(s);
  for (FactorSlot s : remove_slots) eraseMarginalSlot(s);
  for (Key k : result.isam2.unused_keys) eraseTimestamp(k);
  for (FactorSlot s : result.removed_factor_slots) eraseMarginalSlot(s);
  for (FactorSlot s : result.marginal_factor_slots) addMarginalSlot(s);
  for (Key k : result.marginalized_keys) eraseTimestamp(k);
  last_isam2_ = result.isam2;
  result.cliques = isam_.bayesTree().numCliques();
  result.seconds_total = secondsSince(t0);
  return result;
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
  out << "marginal slots " << num_marginal_slots_ << "\n";
  for (FactorSlot slot = 0; slot < marginal_slot_.size(); ++slot) {
    if (marginal_slot_[slot] == 0) continue;
    out << "  " << slot;
    for (Key k : marginal_slot_keys_[slot]) out << " " << k;
    out << "\n";
  }
  const std::map<Key, int> refs(marginal_key_refs_.begin(), marginal_key_refs_.end());
  out << "marginal keys " << refs.size() << " " << marginal_keys_.size() << "\n";
  for (const auto& [key, n] : refs) {
    out << "  " << key << " " << n << (marginal_keys_.count(key) != 0 ? "" : " unfrozen") << "\n";
  }
  out << "last isam2 update " << last_isam2_.status.toString() << " "
      << last_isam2_.new_factor_slots.size() << " new, " << last_isam2_.cliques << " cliques\n";
}

}  // namespace canopy
