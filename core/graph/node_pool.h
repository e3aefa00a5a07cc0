// NodePool: the nodes of erased elements of a node-based standard container (unordered_map,
// set, ...), kept for the elements inserted later (C++17 node handles). A container whose
// elements come and go every update (a sliding window's keys: θ, δ, the variable index, the
// timestamps; the back end's tracks) then allocates nothing once it has held its largest
// number of elements (STYLE.md §5, issue 14). Where a node comes from does not change where
// the container puts it, so iteration orders are those of plain insert and erase.
//
// A bounded pool keeps at most `capacity` nodes (reserved at construction, so that keeping
// one never allocates; the nodes beyond it are freed as erase() would free them); the
// default keeps every erased node.
#pragma once

#include <cstddef>
#include <iterator>
#include <limits>
#include <utility>
#include <vector>

namespace canopy {

template <class Container>
class NodePool {
 public:
  using Node = typename Container::node_type;
  using KeyType = typename Container::key_type;

  explicit NodePool(std::size_t capacity = std::numeric_limits<std::size_t>::max())
      : capacity_(capacity) {
    if (capacity != std::numeric_limits<std::size_t>::max()) spare_.reserve(capacity);
  }

  // Erases the element of `key` from *c (nothing when absent), keeping its node; the number
  // erased (0 or 1).
  std::size_t erase(Container* c, const KeyType& key) {
    Node node = c->extract(key);
    if (node.empty()) return 0;
    keep(std::move(node));
    return 1;
  }
  // Erases the element at `it`, keeping its node; the iterator to the element after it.
  typename Container::iterator erase(Container* c, typename Container::const_iterator it) {
    auto next = std::next(it);
    keep(c->extract(it));
    // A const_iterator to the same element as an iterator (no lookup: an empty-range erase).
    return c->erase(next, next);
  }
  // Erases every element, keeping their nodes.
  void clear(Container* c) {
    while (!c->empty()) keep(c->extract(c->begin()));
  }

  // Maps: the element of `key`, inserted when absent into a kept node (its mapped value is
  // then the erased element's: the caller overwrites it) or a new one (value-initialized).
  // Returns the element and whether it was inserted.
  std::pair<typename Container::iterator, bool> tryEmplace(Container* c, const KeyType& key) {
    auto it = c->find(key);
    if (it != c->end()) return {it, false};
    if (spare_.empty()) return c->try_emplace(key);
    Node node = std::move(spare_.back());
    spare_.pop_back();
    node.key() = key;
    return {c->insert(std::move(node)).position, true};
  }
  // Maps: the mapped value of `key`; one inserted now is first reset by reset(&value), which
  // must make it equal to a new one (keeping only storage, e.g. a vector's capacity).
  template <class Reset, class C = Container>
  typename C::mapped_type& findOrInsert(Container* c, const KeyType& key, Reset reset) {
    const auto [it, inserted] = tryEmplace(c, key);
    if (inserted) reset(&it->second);
    return it->second;
  }

  // Sets: inserts `value` (when absent) into a kept node or a new one.
  std::pair<typename Container::iterator, bool> insert(
      Container* c, const typename Container::value_type& value) {
    if (spare_.empty()) return c->insert(value);
    Node node = std::move(spare_.back());
    spare_.pop_back();
    node.value() = value;
    auto result = c->insert(std::move(node));
    if (!result.inserted) keep(std::move(result.node));  // it was present
    return {result.position, result.inserted};
  }

  // Nodes kept for the next inserts.
  std::size_t size() const { return spare_.size(); }

 private:
  void keep(Node node) {
    if (spare_.size() < capacity_) spare_.push_back(std::move(node));
  }

  std::size_t capacity_;
  std::vector<Node> spare_;
};

}  // namespace canopy
