// NodePool: the nodes of erased elements of a node-based standard container (unordered_map,
// set, ...), kept for the elements inserted later (C++17 node handles). A container whose
// elements come and go every update (a sliding window's keys: θ, δ, the variable index, the
// timestamps) then allocates nothing once it has held its largest number of elements
// (STYLE.md §5, issue 14). Where a node comes from does not change where the container puts
// it, so iteration orders are those of plain insert and erase.
#pragma once

#include <utility>
#include <vector>

namespace canopy {

template <class Container>
class NodePool {
 public:
  using Node = typename Container::node_type;
  using KeyType = typename Container::key_type;

  // Erases the element of `key` from *c (nothing when absent), keeping its node.
  void erase(Container* c, const KeyType& key) {
    Node node = c->extract(key);
    if (!node.empty()) spare_.push_back(std::move(node));
  }
  // Erases the element at `it`, keeping its node.
  void erase(Container* c, typename Container::const_iterator it) {
    spare_.push_back(c->extract(it));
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

  // Sets: inserts `value` (when absent) into a kept node or a new one.
  std::pair<typename Container::iterator, bool> insert(Container* c,
                                                       const typename Container::value_type& value) {
    if (spare_.empty()) return c->insert(value);
    Node node = std::move(spare_.back());
    spare_.pop_back();
    node.value() = value;
    auto result = c->insert(std::move(node));
    if (!result.inserted) spare_.push_back(std::move(result.node));  // it was present
    return {result.position, result.inserted};
  }

  std::size_t size() const { return spare_.size(); }

 private:
  std::vector<Node> spare_;
};

}  // namespace canopy
