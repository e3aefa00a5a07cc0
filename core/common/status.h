// Status: the outcome of an operation that can fail for reasons the caller must handle
// (bad input, a singular system, a missing file). Bugs use CANOPY_CHECK instead (check.h).
// No exception crosses Canopy's API; functions that can fail return a Status.
#pragma once

#include <string>
#include <utility>

namespace canopy {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,      // malformed input: NaN, wrong size, bad option
  kNotFound,             // a key, file or slot that does not exist
  kWrongType,            // a value of another type is stored under the key
  kAlreadyExists,        // inserting a key that is already there
  kNotPositiveDefinite,  // an information matrix or a linear system that is not SPD
  kNonFinite,            // a residual or Jacobian became NaN or infinite
  kParseError,           // a file line that cannot be read (message names file and line)
  kIoError,              // a file that cannot be opened
  kFailedPrecondition,   // the call is not valid in the current state
};

const char* toString(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // ok
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status ok() { return {}; }

  bool isOk() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "NotFound: key x3 has no value".
  std::string toString() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

}  // namespace canopy

// Return early from the enclosing function when `expr` is not ok.
#define CANOPY_RETURN_IF_ERROR(expr)                   \
  do {                                                 \
    ::canopy::Status canopy_status_ = (expr);          \
    if (!canopy_status_.isOk()) return canopy_status_; \
  } while (false)
