#include "smart_factors/freeze.h"

#include <algorithm>
#include <limits>
#include <memory>
#include <string>
#include <unordered_set>
#include <utility>

#include "smart_factors/smart_stereo_factor.h"

namespace canopy {

std::vector<Key> keysLeavingWindow(const std::unordered_map<Key, std::int64_t>& timestamps,
                                   const std::unordered_map<Key, std::int64_t>& new_timestamps,
                                   std::int64_t lag_ns) {
  std::int64_t newest = std::numeric_limits<std::int64_t>::min();
  for (const auto& [key, t] : timestamps) newest = std::max(newest, t);
  for (const auto& [key, t] : new_timestamps) newest = std::max(newest, t);
  std::vector<Key> leaving;
  if (newest == std::numeric_limits<std::int64_t>::min()) return leaving;
  const std::int64_t cutoff = newest - lag_ns;
  // A new timestamp overrides a recorded one of the same key.
  for (const auto& [key, t] : timestamps) {
    const auto it = new_timestamps.find(key);
    if ((it != new_timestamps.end() ? it->second : t) < cutoff) leaving.push_back(key);
  }
  for (const auto& [key, t] : new_timestamps) {
    if (timestamps.count(key) == 0 && t < cutoff) leaving.push_back(key);
  }
  std::sort(leaving.begin(), leaving.end());
  return leaving;
}

Status freezeBeforeMarginalization(const FactorGraph& factors, const std::vector<Key>& leaving,
                                   const Values& linearization_point, FactorGraph* new_factors,
                                   std::vector<FactorSlot>* remove_slots, FreezeSummary* summary) {
  const std::unordered_set<Key> leaving_set(leaving.begin(), leaving.end());
  std::vector<FactorSlot> slots;
  std::vector<std::unique_ptr<NonlinearFactor>> frozen;
  FreezeSummary local;
  for (FactorSlot s = 0; s < factors.numSlots(); ++s) {
    // The graph holds factors by their base class; freezing is the one place that needs to
    // know which of them are smart factors.
    const auto* smart = dynamic_cast<const SmartStereoFactor*>(factors.at(s));
    if (smart == nullptr) continue;
    const bool touches = std::any_of(smart->keys().begin(), smart->keys().end(),
                                     [&](Key k) { return leaving_set.count(k) != 0; });
    if (!touches) continue;
    Expected<std::unique_ptr<LinearizedFactor>> f = smart->freeze(linearization_point);
    slots.push_back(s);
    if (f.isOk()) {
      frozen.push_back(std::move(f).value());
      local.frozen_slots.push_back(s);
    } else if (f.status().code() == StatusCode::kFailedPrecondition) {
      local.dropped_slots.push_back(s);
    } else {
      return Status(f.status().code(),
                    "freezing factor slot " + std::to_string(s) + ": " + f.status().message());
    }
  }
  remove_slots->insert(remove_slots->end(), slots.begin(), slots.end());
  for (std::unique_ptr<NonlinearFactor>& f : frozen) new_factors->add(std::move(f));
  if (summary != nullptr) *summary = std::move(local);
  return Status::ok();
}

}  // namespace canopy
