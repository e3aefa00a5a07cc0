#include "core/common/status.h"

namespace canopy {

const char* toString(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "Ok";
    case StatusCode::kInvalidArgument:
      return "InvalidArgument";
    case StatusCode::kNotFound:
      return "NotFound";
    case StatusCode::kWrongType:
      return "WrongType";
    case StatusCode::kAlreadyExists:
      return "AlreadyExists";
    case StatusCode::kNotPositiveDefinite:
      return "NotPositiveDefinite";
    case StatusCode::kNonFinite:
      return "NonFinite";
    case StatusCode::kParseError:
      return "ParseError";
    case StatusCode::kIoError:
      return "IoError";
    case StatusCode::kFailedPrecondition:
      return "FailedPrecondition";
  }
  return "Unknown";
}

std::string Status::toString() const {
  if (isOk()) return "Ok";
  return std::string(canopy::toString(code_)) + ": " + message_;
}

}  // namespace canopy
