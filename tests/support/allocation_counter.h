// The heap-allocation counter of the tests and benchmarks that check "no allocation in a
// steady-state update" (STYLE.md §5): linking the canopy_allocation_counter library into an
// executable replaces its global operator new (the throwing, aligned forms; libstdc++'s array
// and nothrow forms forward to them) and, with glibc, malloc, calloc and realloc (Eigen's
// dynamic matrices and C code such as CHOLMOD allocate with malloc, not operator new). Only
// with glibc (the replacement calls its __libc_malloc): elsewhere nothing is counted.
//
// Every operator new call is counted from start-up on (operatorNewCalls()); between
// beginSpan() and endSpan() the operator new calls, their bytes and every malloc-family call
// (operator new's own included) are counted as well (span()), from any thread.
//
// A sanitizer's runtime (ASan, TSan, MSan) owns malloc and operator new: replacing them there
// breaks the runtime's start-up (ASan: "CHECK failed: asan_posix.cpp tsd_key_inited") and with
// it the executable, test discovery included. There nothing is replaced, active() is false and
// every count stays 0: a test skips with CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER().
#pragma once

namespace canopy::test {

struct AllocationSpan {
  long long operator_new_calls = 0;
  long long operator_new_bytes = 0;
  long long malloc_calls = 0;
};

// True when allocations are counted (glibc, no sanitizer runtime).
bool allocationCounterActive();
// operator new calls of this process so far (0 when not active).
long long operatorNewCalls();
// Clears the span's counts and starts counting them.
void beginSpan();
// Stops counting the span (its counts are kept; beginSpan() again clears them).
void endSpan();
// Resumes counting without clearing: spans that add up (e.g. only inside some calls).
void resumeSpan();
AllocationSpan span();

}  // namespace canopy::test

// In a GoogleTest body: skips the test (with the reason) where allocations are not counted.
#define CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER()                                         \
  do {                                                                                   \
    if (!::canopy::test::allocationCounterActive()) {                                    \
      GTEST_SKIP() << "heap allocations are not counted here (a sanitizer owns malloc: " \
                      "tests/support/allocation_counter.h)";                             \
    }                                                                                    \
  } while (false)
