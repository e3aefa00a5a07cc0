// Freezing smart factors before marginalization (DESIGN.md, "Failure behaviour"): a smart
// factor's structure changes every time it is linearized (it re-triangulates), so the
// smoother must never marginalize a pose that a live smart factor uses (GTSAM #1976).
// Before an update that marginalizes keys, every smart factor on one of those keys is
// replaced, in that same update, by its linearization at the smoother's linearization point
// (SmartStereoFactor::freeze, a LinearizedFactor on the same poses).
//
//   std::vector<Key> leaving = keysLeavingWindow(smoother.timestamps(), new_timestamps,
//                                                smoother.lag());
//   FactorGraph new_factors = ...;
//   std::vector<FactorSlot> remove_slots;
//   FreezeSummary summary;
//   Status st = freezeBeforeMarginalization(smoother.factors(), leaving,
//                                           smoother.isam2().linearizationPoint(),
//                                           &new_factors, &remove_slots, &summary);
//   smoother.update(std::move(new_factors), new_values, new_timestamps, remove_slots);
//
// Freezing at the smoother's linearization point θ leaves its linear system unchanged by
// the swap: the frozen factor's model about θ is the smart factor's own linearization at θ.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/graph/factor_graph.h"
#include "core/graph/values.h"

namespace canopy {

struct FreezeSummary {
  std::vector<FactorSlot> frozen_slots;   // smart factors replaced by a frozen factor
  std::vector<FactorSlot> dropped_slots;  // smart factors removed with nothing in their place:
                                          // their landmark was not usable (no information)
};

// The keys with a timestamp that the smoother will marginalize after an update that adds
// `new_timestamps`: timestamp < newest - lag (core/smoother/fixed_lag_smoother.h), where
// newest is the largest timestamp of either map. Sorted.
std::vector<Key> keysLeavingWindow(const std::unordered_map<Key, std::int64_t>& timestamps,
                                   const std::unordered_map<Key, std::int64_t>& new_timestamps,
                                   std::int64_t lag_ns);

// For every SmartStereoFactor in `factors` that uses one of `leaving`: appends its slot to
// *remove_slots and its frozen factor (at `linearization_point`) to *new_factors. A smart
// factor whose landmark is not usable there is only removed. Other factors are not touched.
// An error (a pose missing from `linearization_point`) names the slot; then nothing was
// appended.
Status freezeBeforeMarginalization(const FactorGraph& factors, const std::vector<Key>& leaving,
                                   const Values& linearization_point, FactorGraph* new_factors,
                                   std::vector<FactorSlot>* remove_slots,
                                   FreezeSummary* summary = nullptr);

}  // namespace canopy
