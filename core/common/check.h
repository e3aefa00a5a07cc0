// CANOPY_CHECK: for bugs (a broken invariant, an index out of range), not for outcomes the
// caller must handle (use Status). On failure it formats a message with the file and line,
// calls the installed handler (default: print to stderr and abort). Tests may install their
// own handler, e.g. one that throws, to assert that a check fires.
//
//   CANOPY_CHECK(t_ns > last_t_ns_) << "time went backwards at " << t_ns;
//   CANOPY_DCHECK(i < n);  // compiled out in release builds (NDEBUG)
#pragma once

#include <sstream>
#include <string>

namespace canopy {

using CheckFailureHandler = void (*)(const std::string& message);

// Installs `handler` and returns the previous one. nullptr restores the default.
CheckFailureHandler setCheckFailureHandler(CheckFailureHandler handler);

namespace detail {

// Collects the streamed message; its destructor reports the failure.
class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  CheckFailure(const CheckFailure&) = delete;
  CheckFailure& operator=(const CheckFailure&) = delete;
  ~CheckFailure() noexcept(false);
  template <class T>
  CheckFailure& operator<<(const T& value) {
    stream_ << value;
    return *this;
  }

 private:
  std::ostringstream stream_;
};

// Lets the macro be used as a statement with a trailing `<< ...`.
struct Voidify {
  void operator&(const CheckFailure&) {}
};

}  // namespace detail
}  // namespace canopy

#define CANOPY_CHECK(condition)               \
  (condition) ? (void)0                       \
              : ::canopy::detail::Voidify() & \
                    ::canopy::detail::CheckFailure(__FILE__, __LINE__, #condition)

#ifdef NDEBUG
#define CANOPY_DCHECK(condition)       \
  true ? (void)0                       \
       : ::canopy::detail::Voidify() & \
             ::canopy::detail::CheckFailure(__FILE__, __LINE__, #condition)
#else
#define CANOPY_DCHECK(condition) CANOPY_CHECK(condition)
#endif
