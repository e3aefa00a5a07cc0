#include "core/smoother/fixed_lag_smoother.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <string>

namespace canopy {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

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

std::vector<Key> FixedLagSmoother::keysBefore(std::int64_t cutoff, const Values& new_values) const {
  std::vector<Key> keys;
  for (const auto& [key, t] : timestamps_) {
    if (t < cutoff && (isam_.linearizationPoint().exists(key) || new_values.exists(key)))
      keys.push_back(key);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

std::vector<Key> FixedLagSmoother::marginalKeys() const {
  std::vector<Key> keys;
  for (FactorSlot s : marginal_slots_) {
    const NonlinearFactor* f = isam_.factors().at(s);
    keys.insert(keys.end(), f->keys().begin(), f->keys().end());
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

FixedLagResult FixedLagSmoother::update(FactorGraph&& new_factors, const Values& new_values,
                                        const KeyTimestamps& timestamps,
                                        const std::vector<FactorSlot>& remove_slots) {
  const auto t0 = Clock::now();
  FixedLagResult result;
  result.status = validate(new_values, timestamps);
  if (!result.status.isOk()) return result;

  // The window after this update, and the keys that fall out of it. The staged timestamps
  // are committed only if the update succeeds.
  std::int64_t latest = latest_;
  for (const auto& [key, t] : timestamps) latest = std::max(latest, t);
  const KeyTimestamps saved_timestamps = timestamps_;
  for (const auto& [key, t] : timestamps) timestamps_[key] = t;
  const std::int64_t cutoff =
      latest == std::numeric_limits<std::int64_t>::min() ? latest : latest - options_.lag_ns;
  const std::vector<Key> leaving = keysBefore(cutoff, new_values);

  // Constrained ordering (seed §C.11): the leaving keys first, in cliques of their own, and
  // forced into the re-eliminated top together with everything below them, whatever the new
  // factors touch (GTSAM #1638), so that marginalizeLeaves finds them as leaves.
  Isam2UpdateParams params;
  params.remove_factor_slots = remove_slots;
  if (!leaving.empty()) {
    for (Key k : leaving) params.constrained_keys[k] = 0;
    params.unconstrained_group = 1;
    std::vector<Key> below;
    if (!isam_.leafSubtreeKeys(leaving, &below)) params.extra_reelim_keys = below;
    for (Key k : leaving) {
      if (isam_.linearizationPoint().exists(k)) params.extra_reelim_keys.push_back(k);
    }
  }
  if (options_.fix_marginal_linearization) params.no_relin_keys = marginalKeys();

  const auto t_update = Clock::now();
  result.isam2 = isam_.update(std::move(new_factors), new_values, params);
  result.seconds_update = secondsSince(t_update);
  if (!result.isam2.status.isOk()) {
    timestamps_ = saved_timestamps;
    result.status = result.isam2.status;
    return result;
  }
  latest_ = latest;
  result.new_factor_slots = result.isam2.new_factor_slots;
  result.factors_removed_by_user = static_cast<int>(remove_slots.size());
  for (FactorSlot s : remove_slots) marginal_slots_.erase(s);
  for (Key k : result.isam2.unused_keys) timestamps_.erase(k);

  // Marginalize what left the window (keys the update dropped as unused are already gone).
  const auto t_marg = Clock::now();
  for (Key k : leaving) {
    if (isam_.linearizationPoint().exists(k)) result.marginalized_keys.push_back(k);
  }
  result.status = isam_.marginalizeLeaves(result.marginalized_keys, &result.marginal_factor_slots,
                                          &result.removed_factor_slots);
  result.seconds_marginalize = secondsSince(t_marg);
  if (result.status.isOk()) {
    for (FactorSlot s : result.removed_factor_slots) marginal_slots_.erase(s);
    marginal_slots_.insert(result.marginal_factor_slots.begin(),
                           result.marginal_factor_slots.end());
    for (Key k : result.marginalized_keys) timestamps_.erase(k);
  } else {
    result.marginalized_keys.clear();
  }
  last_isam2_ = result.isam2;
  result.cliques = isam_.bayesTree().numCliques();
  result.seconds_total = secondsSince(t0);
  return result;
}

}  // namespace canopy
