#include "core/graph/factor_graph.h"

#include <algorithm>
#include <functional>
#include <string>

namespace canopy {

FactorSlot FactorGraph::add(std::unique_ptr<NonlinearFactor> factor) {
  CANOPY_CHECK(factor != nullptr) << "adding a null factor";
  if (!reuse_slots_ || free_.empty()) {
    slots_.push_back(std::move(factor));
    return slots_.size() - 1;
  }
  std::pop_heap(free_.begin(), free_.end(), std::greater<>());
  const FactorSlot slot = free_.back();
  free_.pop_back();
  slots_[slot] = std::move(factor);
  return slot;
}

Status FactorGraph::remove(FactorSlot slot, std::unique_ptr<NonlinearFactor>* removed) {
  if (slot >= slots_.size() || slots_[slot] == nullptr) {
    return Status(StatusCode::kNotFound, "factor slot " + std::to_string(slot) + " is empty");
  }
  if (removed != nullptr) {
    *removed = std::move(slots_[slot]);
  } else {
    slots_[slot].reset();
  }
  slots_[slot] = nullptr;
  if (reuse_slots_) {
    free_.push_back(slot);
    std::push_heap(free_.begin(), free_.end(), std::greater<>());
  } else {
    ++dead_slots_;
  }
  return Status::ok();
}

void FactorGraph::clear() {
  slots_.clear();
  free_.clear();
  reuse_slots_ = true;
  dead_slots_ = 0;
}

Status FactorGraph::error(const Values& values, double* total) const {
  double sum = 0.0;
  for (FactorSlot s = 0; s < slots_.size(); ++s) {
    if (slots_[s] == nullptr) continue;
    double e = 0.0;
    const Status st = slots_[s]->error(values, &e);
    if (!st.isOk())
      return Status(st.code(), "factor slot " + std::to_string(s) + ": " + st.message());
    sum += e;
  }
  *total = sum;
  return Status::ok();
}

}  // namespace canopy
