// NodePool: the nodes of an std::unordered_map's erased entries, kept for its next inserts
// (C++17 node handles: extract() and insert(node_type)), so that a map whose entries come and
// go at a steady rate allocates nothing once it has held as many entries at once. The back
// end's tracks are such a map: about as many start as end per keyframe (STYLE.md §5, no
// allocation in steady-state updates).
//
// A reused node's value is reset by the caller's `reset` before it is handed out, which must
// leave it equal to a new Mapped() (keeping only storage, e.g. a vector's capacity). At most
// `capacity` nodes are kept, reserved at construction: keeping one never allocates, and the
// nodes beyond it are freed as erase() would.
#pragma once

#include <cstddef>
#include <iterator>
#include <utility>
#include <vector>

namespace canopy::vio {

template <class Map>
class NodePool {
 public:
  using Node = typename Map::node_type;
  using Key = typename Map::key_type;
  using Mapped = typename Map::mapped_type;

  explicit NodePool(std::size_t capacity = 0) { spare_.reserve(capacity); }

  // (*map)[key]: the entry of `key`, else a new one, in a kept node (its value reset by
  // reset(Mapped*)) when there is one.
  template <class Reset>
  Mapped& findOrInsert(Map* map, const Key& key, Reset reset) {
    auto it = map->find(key);
    if (it != map->end()) return it->second;
    if (spare_.empty()) return map->try_emplace(key).first->second;
    Node node = std::move(spare_.back());
    spare_.pop_back();
    node.key() = key;
    reset(&node.mapped());
    return map->insert(std::move(node)).position->second;
  }
  // The same with the value reset to Mapped() (for values without storage to keep).
  Mapped& findOrInsert(Map* map, const Key& key) {
    return findOrInsert(map, key, [](Mapped* value) { *value = Mapped(); });
  }

  // Erases the entry at `it` (keeping its node); the iterator to the entry after it.
  typename Map::iterator erase(Map* map, typename Map::iterator it) {
    auto next = std::next(it);
    keep(map->extract(it));
    return next;
  }
  // Erases the entry of `key`: the number erased (0 or 1).
  std::size_t erase(Map* map, const Key& key) {
    auto it = map->find(key);
    if (it == map->end()) return 0;
    keep(map->extract(it));
    return 1;
  }
  // Erases every entry.
  void clear(Map* map) {
    while (!map->empty()) keep(map->extract(map->begin()));
  }

  // Nodes kept for the next inserts.
  std::size_t spareNodes() const { return spare_.size(); }

 private:
  void keep(Node node) {
    if (spare_.size() < spare_.capacity()) spare_.push_back(std::move(node));
  }

  std::vector<Node> spare_;
};

}  // namespace canopy::vio
