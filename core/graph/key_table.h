// KeyTable: a Key -> int hash map for the scratch work of one solver update (open addressing
// with linear probing, cleared in O(1) by a generation stamp). Unlike std::unordered_map it
// keeps its storage between updates: once it has grown to the largest update's size, clear()
// and insert() allocate nothing. Values are >= 0; find() returns -1 for an absent key.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <utility>
#include <vector>

#include "core/graph/key.h"

namespace canopy {

class KeyTable {
 public:
  // Empties the table and makes room for `expected` keys without growing.
  void clear(std::size_t expected = 0) {
    size_ = 0;
    if (slots_.size() < 2 * expected || slots_.empty()) {
      std::size_t capacity = 16;
      while (capacity < 2 * expected) capacity *= 2;
      slots_.assign(capacity, Slot());
      stamp_ = 1;
      return;
    }
    if (++stamp_ == 0) {  // the stamp wrapped: every slot must read as empty again
      for (Slot& s : slots_) s.stamp = 0;
      stamp_ = 1;
    }
  }

  // Inserts key -> value when the key is absent. Returns the stored value (the existing one
  // when present) and whether it was inserted.
  std::pair<int, bool> insert(Key key, int value) {
    if (slots_.empty()) clear();
    if (2 * (size_ + 1) > slots_.size()) grow();
    std::size_t i = home(key);
    while (slots_[i].stamp == stamp_) {
      if (slots_[i].key == key) return {slots_[i].value, false};
      i = (i + 1) & (slots_.size() - 1);
    }
    slots_[i] = {key, value, stamp_};
    ++size_;
    return {value, true};
  }

  int find(Key key) const {
    if (slots_.empty()) return -1;
    for (std::size_t i = home(key); slots_[i].stamp == stamp_; i = (i + 1) & (slots_.size() - 1)) {
      if (slots_[i].key == key) return slots_[i].value;
    }
    return -1;
  }
  bool contains(Key key) const { return find(key) >= 0; }
  std::size_t size() const { return size_; }

 private:
  struct Slot {
    Key key;
    int value = -1;
    std::uint32_t stamp = 0;  // the slot is used when it equals stamp_
  };

  std::size_t home(Key key) const { return std::hash<Key>()(key) & (slots_.size() - 1); }

  void grow() {
    std::vector<Slot> old;
    old.swap(slots_);
    const std::uint32_t old_stamp = stamp_;
    slots_.assign(2 * old.size(), Slot());
    stamp_ = 1;
    size_ = 0;
    for (const Slot& s : old) {
      if (s.stamp == old_stamp) insert(s.key, s.value);
    }
  }

  std::vector<Slot> slots_;  // a power of two long, at most half full
  std::uint32_t stamp_ = 1;
  std::size_t size_ = 0;
};

}  // namespace canopy
