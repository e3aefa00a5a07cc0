// Expected<T>: a value, or the Status that explains why there is none. Used where a
// function both can fail and produces something (readers, factories).
#pragma once

#include <optional>
#include <utility>

#include "core/common/check.h"
#include "core/common/status.h"

namespace canopy {

template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  Expected(Status status) : status_(std::move(status)) {  // NOLINT
    CANOPY_CHECK(!status_.isOk()) << "an Expected without a value needs an error status";
  }

  bool isOk() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  const T& value() const& {
    CANOPY_CHECK(isOk()) << status_.toString();
    return *value_;
  }
  T& value() & {
    CANOPY_CHECK(isOk()) << status_.toString();
    return *value_;
  }
  T&& value() && {
    CANOPY_CHECK(isOk()) << status_.toString();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  const T* operator->() const { return &value(); }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace canopy
