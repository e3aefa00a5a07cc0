// VectorValues: a tangent-space vector per key (a linear update δ, a gradient).
#pragma once

#include <Eigen/Core>
#include <unordered_map>

#include "core/graph/key.h"

namespace canopy {

class VectorValues {
 public:
  using Map = std::unordered_map<Key, Eigen::VectorXd>;

  void insertOrAssign(Key key, const Eigen::Ref<const Eigen::VectorXd>& v) { map_[key] = v; }
  // nullptr when the key is missing.
  const Eigen::VectorXd* find(Key key) const {
    auto it = map_.find(key);
    return it == map_.end() ? nullptr : &it->second;
  }
  bool exists(Key key) const { return map_.count(key) != 0; }
  std::size_t size() const { return map_.size(); }
  Map::const_iterator begin() const { return map_.begin(); }
  Map::const_iterator end() const { return map_.end(); }

 private:
  Map map_;
};

}  // namespace canopy
