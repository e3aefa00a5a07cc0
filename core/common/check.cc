#include "core/common/check.h"

#include <cstdio>
#include <cstdlib>

namespace canopy {
namespace {

void defaultHandler(const std::string& message) {
  std::fprintf(stderr, "%s\n", message.c_str());
  std::fflush(stderr);
  std::abort();
}

CheckFailureHandler g_handler = &defaultHandler;

}  // namespace

CheckFailureHandler setCheckFailureHandler(CheckFailureHandler handler) {
  CheckFailureHandler previous = g_handler;
  g_handler = handler != nullptr ? handler : &defaultHandler;
  return previous;
}

namespace detail {

CheckFailure::CheckFailure(const char* file, int line, const char* condition) {
  stream_ << "Canopy check failed at " << file << ":" << line << ": " << condition << ". ";
}

CheckFailure::~CheckFailure() noexcept(false) {
  g_handler(stream_.str());
  // A handler that returns would let a broken invariant continue: never allow that.
  std::abort();
}

}  // namespace detail
}  // namespace canopy
