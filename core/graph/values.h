// Values: the current estimate of every variable, keyed by Key. Heterogeneous: each key
// holds one of Pose3, Rot3, Vector3 (Eigen::Vector3d), a vector of any size
// (Eigen::VectorXd), ImuBias or NavState.
//
// Typed access never has undefined behaviour: find<T>() returns nullptr, get<T>() a Status
// naming the key and both types, and at<T>() is for callers that know the key is there
// (a CANOPY_CHECK failure otherwise: a broken precondition of the caller's own code, which
// find<T>() or get<T>() check first when the key may be absent).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <variant>

#include "core/common/check.h"
#include "core/common/status.h"
#include "core/graph/key.h"
#include "core/graph/node_pool.h"
#include "core/manifold/manifold_traits.h"

namespace canopy {

using Value = std::variant<Pose3, Rot3, Eigen::Vector3d, Eigen::VectorXd, ImuBias, NavState>;

// Tangent dimension of a stored value.
int tangentDim(const Value& value);
// "Pose3", "Vector3", ...
const char* typeName(const Value& value);
// value ⊞ delta, in place; `delta` must have tangentDim(value) entries.
void boxplusInPlace(Value* value, const double* delta);
// y ⊟ x into out[0, tangentDim) when both hold the same type (and, for vectors, size);
// false otherwise.
bool boxminus(const Value& y, const Value& x, double* out);
// Whether a and b hold the same type with exactly the same bits (a ⊟ b is no test of that:
// it is not exactly zero for a == b, since Rᵀ·R rounds).
bool identical(const Value& a, const Value& b);

class Values {
 public:
  using Map = std::unordered_map<Key, Value>;
  using const_iterator = Map::const_iterator;

  Values() = default;
  // A copy holds the values, not the kept nodes.
  Values(const Values& other) : values_(other.values_) {}
  Values& operator=(const Values& other) {
    values_ = other.values_;
    return *this;
  }
  Values(Values&&) noexcept = default;
  Values& operator=(Values&&) noexcept = default;

  // kAlreadyExists when `key` has a value. A new key takes the node of an erased one, as in
  // insertOrAssign.
  template <class T>
  Status insert(Key key, const T& value);
  // Replaces an existing value of the same type: kNotFound / kWrongType otherwise.
  template <class T>
  Status update(Key key, const T& value);
  // Inserts or replaces, whatever was there.
  // A new key takes the node of an erased one (erase() keeps them): a sliding window's
  // values come and go without allocating.
  template <class T>
  void insertOrAssign(Key key, const T& value) {
    Value& slot = spare_.tryEmplace(&values_, key).first->second;
    if (T* same = std::get_if<T>(&slot)) {
      *same = value;  // in place (a vector keeps its storage)
    } else {
      slot.template emplace<T>(value);
    }
  }

  void insertOrAssign(Key key, const Value& value) {
    spare_.tryEmplace(&values_, key).first->second = value;
  }

  // nullptr when the key is missing or holds another type.
  template <class T>
  const T* find(Key key) const;
  // kNotFound or kWrongType with a message naming the key and the types.
  template <class T>
  Status get(Key key, T* out) const;
  // For keys known to exist with this type: a check failure otherwise.
  template <class T>
  const T& at(Key key) const;

  // Status of a lookup of `key` as a T, without copying the value.
  template <class T>
  Status check(Key key) const;

  const Value* findValue(Key key) const;
  bool exists(Key key) const { return values_.count(key) != 0; }
  // Keeps the node for the next new key.
  bool erase(Key key) {
    const std::size_t before = values_.size();
    spare_.erase(&values_, key);
    return values_.size() != before;
  }
  std::size_t size() const { return values_.size(); }
  bool empty() const { return values_.empty(); }
  // Erases every value, keeping the nodes for the next new keys (as erase() does): values
  // refilled every update (a keyframe's new values) allocate nothing once warm.
  void clear() { spare_.clear(&values_); }
  void reserve(std::size_t n) { values_.reserve(n); }

  // Tangent dimension of the value at `key`; 0 when the key is missing.
  int dim(Key key) const;
  // values[key] ⊞ delta in place; `delta` has dim(key) entries. kNotFound on a missing key.
  Status boxplusInPlace(Key key, const double* delta);

  const_iterator begin() const { return values_.begin(); }
  const_iterator end() const { return values_.end(); }

 private:
  template <class T>
  static constexpr void assertStorable() {
    static_assert(std::is_constructible_v<Value, std::in_place_type_t<T>, const T&>,
                  "Values stores Pose3, Rot3, Eigen::Vector3d, Eigen::VectorXd, ImuBias, NavState");
  }
  Status wrongType(Key key, const Value& stored, const char* wanted) const;

  Map values_;
  NodePool<Map> spare_;  // nodes of erased keys
};

// ---- implementation ---------------------------------------------------------------------

template <class T>
Status Values::insert(Key key, const T& value) {
  assertStorable<T>();
  if (const auto it = values_.find(key); it != values_.end()) {
    return Status(StatusCode::kAlreadyExists,
                  "key " + key.toString() + " already has a value (" + typeName(it->second) + ")");
  }
  insertOrAssign(key, value);
  return Status::ok();
}

template <class T>
Status Values::update(Key key, const T& value) {
  assertStorable<T>();
  auto it = values_.find(key);
  if (it == values_.end()) {
    return Status(StatusCode::kNotFound, "key " + key.toString() + " has no value to update");
  }
  if (!std::holds_alternative<T>(it->second)) {
    return wrongType(key, it->second, ManifoldTraits<T>::name);
  }
  std::get<T>(it->second) = value;
  return Status::ok();
}

template <class T>
const T* Values::find(Key key) const {
  assertStorable<T>();
  auto it = values_.find(key);
  if (it == values_.end()) return nullptr;
  return std::get_if<T>(&it->second);
}

template <class T>
Status Values::check(Key key) const {
  assertStorable<T>();
  auto it = values_.find(key);
  if (it == values_.end()) {
    return Status(StatusCode::kNotFound, "key " + key.toString() + " has no value");
  }
  if (!std::holds_alternative<T>(it->second)) {
    return wrongType(key, it->second, ManifoldTraits<T>::name);
  }
  return Status::ok();
}

template <class T>
Status Values::get(Key key, T* out) const {
  CANOPY_RETURN_IF_ERROR(check<T>(key));
  *out = std::get<T>(values_.find(key)->second);
  return Status::ok();
}

template <class T>
const T& Values::at(Key key) const {
  const T* v = find<T>(key);
  CANOPY_CHECK(v != nullptr) << check<T>(key).toString();
  return *v;
}

}  // namespace canopy
