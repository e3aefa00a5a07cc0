// RingQueue: a first-in first-out queue on a ring of slots that keep their storage, for the
// back end's queues of frames and outputs (std::deque allocates a block per few frames and
// one per KeyframeOutput, which is larger than its 512-byte blocks). push() copies or moves
// into the slot after the back (a copy assignment reuses the slot's vectors when they are
// large enough); popFront(out) swaps the front with *out, so the slot takes *out's storage
// for a later push. The ring doubles when full, so it stays at the largest size the queue
// reached: nothing allocates once it has, and pushes the queue has had room for before.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace canopy::vio {

template <class T>
class RingQueue {
 public:
  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  // The oldest element; the queue must not be empty.
  const T& front() const { return slots_[head_]; }

  template <class U>
  void push(U&& value) {
    if (size_ == slots_.size()) grow();
    slots_[(head_ + size_) % slots_.size()] = std::forward<U>(value);
    ++size_;
  }
  // Removes the oldest element into *out (swapped: the slot keeps what *out held).
  void popFront(T* out) {
    using std::swap;
    swap(*out, slots_[head_]);
    popFront();
  }
  // Removes the oldest element (its slot keeps it, to be overwritten by a push).
  void popFront() {
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }
  void clear() {
    head_ = 0;
    size_ = 0;
  }

 private:
  void grow() {
    std::vector<T> slots(slots_.empty() ? 4 : 2 * slots_.size());
    for (std::size_t i = 0; i < size_; ++i) slots[i] = std::move(slots_[(head_ + i) % slots_.size()]);
    slots_ = std::move(slots);
    head_ = 0;
  }

  std::vector<T> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace canopy::vio
