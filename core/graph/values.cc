#include "core/graph/values.h"

namespace canopy {

namespace {

bool sameBits(const Pose3& a, const Pose3& b) {
  return a.rotation().matrix() == b.rotation().matrix() && a.translation() == b.translation();
}
bool sameBits(const Rot3& a, const Rot3& b) { return a.matrix() == b.matrix(); }
bool sameBits(const ImuBias& a, const ImuBias& b) { return a.acc == b.acc && a.gyro == b.gyro; }
bool sameBits(const NavState& a, const NavState& b) {
  return sameBits(a.pose(), b.pose()) && a.velocity() == b.velocity();
}
template <class V>
bool sameBits(const V& a, const V& b) {
  return a.size() == b.size() && a == b;
}

}  // namespace

bool identical(const Value& a, const Value& b) {
  return a.index() == b.index() &&
         std::visit([&](const auto& x) { return sameBits(x, std::get<std::decay_t<decltype(x)>>(b)); },
                    a);
}

int tangentDim(const Value& value) {
  return std::visit(
      [](const auto& v) -> int {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          return static_cast<int>(v.size());
        } else {
          return ManifoldTraits<T>::kDim;
        }
      },
      value);
}

const char* typeName(const Value& value) {
  return std::visit([](const auto& v) { return ManifoldTraits<std::decay_t<decltype(v)>>::name; },
                    value);
}

void boxplusInPlace(Value* value, const double* delta) {
  std::visit(
      [delta](auto& v) {
        using T = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          v += Eigen::Map<const Eigen::VectorXd>(delta, v.size());
        } else {
          using Tangent = typename ManifoldTraits<T>::Tangent;
          v = ManifoldTraits<T>::boxplus(v, Eigen::Map<const Tangent>(delta));
        }
      },
      *value);
}

bool boxminus(const Value& y, const Value& x, double* out) {
  if (y.index() != x.index()) return false;
  return std::visit(
      [&x, out](const auto& yv) {
        using T = std::decay_t<decltype(yv)>;
        const T& xv = std::get<T>(x);
        if constexpr (std::is_same_v<T, Eigen::VectorXd>) {
          if (xv.size() != yv.size()) return false;
          Eigen::Map<Eigen::VectorXd>(out, yv.size()) = yv - xv;
        } else {
          using Tangent = typename ManifoldTraits<T>::Tangent;
          Eigen::Map<Tangent> mapped(out);
          mapped = ManifoldTraits<T>::boxminus(yv, xv);
        }
        return true;
      },
      y);
}

const Value* Values::findValue(Key key) const {
  auto it = values_.find(key);
  return it == values_.end() ? nullptr : &it->second;
}

int Values::dim(Key key) const {
  const Value* v = findValue(key);
  return v == nullptr ? 0 : tangentDim(*v);
}

Status Values::boxplusInPlace(Key key, const double* delta) {
  auto it = values_.find(key);
  if (it == values_.end()) {
    return Status(StatusCode::kNotFound, "boxplus on key " + key.toString() + ", which has no value");
  }
  canopy::boxplusInPlace(&it->second, delta);
  return Status::ok();
}

Status Values::wrongType(Key key, const Value& stored, const char* wanted) const {
  return Status(StatusCode::kWrongType,
                "key " + key.toString() + " holds a " + typeName(stored) + ", not a " + wanted);
}

}  // namespace canopy
