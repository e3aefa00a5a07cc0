// FactorGraph: owns nonlinear factors in numbered slots. A slot index is stable for the
// factor's lifetime, so other structures (the variable index, cached linearizations,
// the smoother's bookkeeping) can refer to factors by slot. Removing a factor empties its
// slot; add() fills the lowest empty slot first, so memory stays bounded by the largest
// number of live factors, however long the graph is used.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "core/common/status.h"
#include "core/graph/factor.h"

namespace canopy {

using FactorSlot = std::size_t;

class FactorGraph {
 public:
  FactorGraph() = default;
  FactorGraph(FactorGraph&&) = default;
  FactorGraph& operator=(FactorGraph&&) = default;

  // Takes ownership; returns the slot. A null factor is a check failure.
  FactorSlot add(std::unique_ptr<NonlinearFactor> factor);
  template <class F, class... Args>
  FactorSlot emplace(Args&&... args) {
    return add(std::make_unique<F>(std::forward<Args>(args)...));
  }
  // Empties `slot` and returns its factor; kNotFound when the slot is empty or out of range.
  Status remove(FactorSlot slot, std::unique_ptr<NonlinearFactor>* removed = nullptr);

  // nullptr for an empty or out-of-range slot.
  const NonlinearFactor* at(FactorSlot slot) const {
    return slot < slots_.size() ? slots_[slot].get() : nullptr;
  }
  NonlinearFactor* mutableAt(FactorSlot slot) {
    return slot < slots_.size() ? slots_[slot].get() : nullptr;
  }
  // Number of slots, empty ones included: valid slots are [0, numSlots()).
  std::size_t numSlots() const { return slots_.size(); }
  // Number of factors (non-empty slots).
  std::size_t size() const { return slots_.size() - free_.size() - dead_slots_; }
  bool empty() const { return size() == 0; }

  // Destroys every factor and empties the graph as a new one (slot reuse on), keeping the
  // slot list's storage: a graph refilled every update (a keyframe's new factors) then
  // allocates nothing for its slots once warm.
  void clear();

  // When false, add() always appends (slot numbers grow; GTSAM's findUnusedFactorSlots off).
  void setReuseSlots(bool reuse) { reuse_slots_ = reuse; }

  // Σ error over all factors; the first failing factor's status (naming its slot).
  Status error(const Values& values, double* total) const;

 private:
  std::vector<std::unique_ptr<NonlinearFactor>> slots_;
  std::vector<FactorSlot> free_;  // a min-heap of empty slots
  bool reuse_slots_ = true;
  std::size_t dead_slots_ = 0;  // emptied while reuse was off: never refilled
};

}  // namespace canopy
