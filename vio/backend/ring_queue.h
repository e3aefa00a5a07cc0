// RingQueue: a first-in first-out queue on a ring of slots that keep their storage, for the
// back end's queues of frames and outputs (Backend, Pipeline; std::deque allocates a block
// per few frames and one per KeyframeOutput, which is larger than its 512-byte blocks).
// push() copies or moves into the slot after the back (a copy assignment reuses the slot's
// vectors when they are large enough); popFront(out) swaps the front with *out, so the slot
// takes *out's storage for a later push. A full ring doubles on push (a caller that wants a
// bounded queue checks full() first, as Pipeline does), so it stays at the largest size the
// queue reached: nothing allocates once it has, for pushes the queue has had room for.
#pragma once

#include <cstddef>
#include <utility>
#include <vector>

namespace canopy::vio {

template <class T>
class RingQueue {
 public:
  // `capacity` slots allocated now.
  explicit RingQueue(std::size_t capacity = 0) : slots_(capacity) {}

  bool empty() const { return size_ == 0; }
  std::size_t size() const { return size_; }
  std::size_t capacity() const { return slots_.size(); }
  bool full() const { return size_ == slots_.size(); }
  // The i-th oldest element (i < size()).
  T& at(std::size_t i) { return slots_[(head_ + i) % slots_.size()]; }
  const T& at(std::size_t i) const { return slots_[(head_ + i) % slots_.size()]; }
  const T& front() const { return at(0); }

  // The slot after the back, now the newest element (with what the slot held before).
  T& pushSlot() {
    if (full()) grow();
    ++size_;
    return at(size_ - 1);
  }
  template <class U>
  void push(U&& value) {
    pushSlot() = std::forward<U>(value);
  }
  // Removes the oldest element into *out (swapped: the slot keeps what *out held).
  void popFront(T* out) {
    using std::swap;
    swap(*out, at(0));
    popFront();
  }
  // Removes the oldest element (its slot keeps it, to be overwritten by a push).
  void popFront() {
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }
  // Removes the i-th oldest element, keeping the order (slots swapped: storage kept).
  void erase(std::size_t i) {
    using std::swap;
    for (std::size_t j = i; j > 0; --j) swap(at(j), at(j - 1));
    popFront();
  }
  void clear() {
    head_ = 0;
    size_ = 0;
  }
  // f(T&) on every slot, e.g. to reserve storage ahead.
  template <class F>
  void forEachSlot(F f) {
    for (T& slot : slots_) f(slot);
  }

 private:
  void grow() {
    std::vector<T> slots(slots_.empty() ? 4 : 2 * slots_.size());
    for (std::size_t i = 0; i < size_; ++i) slots[i] = std::move(at(i));
    slots_ = std::move(slots);
    head_ = 0;
  }

  std::vector<T> slots_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace canopy::vio
