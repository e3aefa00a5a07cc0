// The replacement of operator new and malloc described in allocation_counter.h.
#include "tests/support/allocation_counter.h"

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

// Sanitizer runtimes own the allocator: nothing is replaced under them (see the header).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define CANOPY_SANITIZER_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define CANOPY_SANITIZER_MALLOC 1
#endif
#endif
// glibc's __libc_malloc is what the malloc replacement calls.
#if defined(__GLIBC__) && !defined(CANOPY_SANITIZER_MALLOC)
#define CANOPY_COUNT_ALLOCATIONS 1
#endif

namespace {

std::atomic<long long> g_new_calls{0};
std::atomic<bool> g_in_span{false};
std::atomic<long long> g_span_new_calls{0}, g_span_new_bytes{0}, g_span_mallocs{0};

#ifdef CANOPY_COUNT_ALLOCATIONS
void countNew(std::size_t size) {
  g_new_calls.fetch_add(1, std::memory_order_relaxed);
  if (g_in_span.load(std::memory_order_relaxed)) {
    g_span_new_calls.fetch_add(1, std::memory_order_relaxed);
    g_span_new_bytes.fetch_add(static_cast<long long>(size), std::memory_order_relaxed);
  }
}
#endif

#ifdef CANOPY_COUNT_ALLOCATIONS
void countMalloc() {
  if (g_in_span.load(std::memory_order_relaxed)) {
    g_span_mallocs.fetch_add(1, std::memory_order_relaxed);
  }
}
#endif

}  // namespace

#ifdef CANOPY_COUNT_ALLOCATIONS
// glibc's own entry points do the work.
extern "C" void* __libc_malloc(std::size_t size);
extern "C" void* __libc_calloc(std::size_t n, std::size_t size);
extern "C" void* __libc_realloc(void* p, std::size_t size);
extern "C" void* malloc(std::size_t size) noexcept {
  countMalloc();
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) noexcept {
  countMalloc();
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) noexcept {
  countMalloc();
  return __libc_realloc(p, size);
}
#endif

#ifdef CANOPY_COUNT_ALLOCATIONS
void* operator new(std::size_t size) {
  countNew(size);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t align) {
  countNew(size);
  void* p = nullptr;
  const std::size_t a = std::max(static_cast<std::size_t>(align), sizeof(void*));
  if (posix_memalign(&p, a, size == 0 ? 1 : size) == 0) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#endif

namespace canopy::test {

bool allocationCounterActive() {
#ifdef CANOPY_COUNT_ALLOCATIONS
  return true;
#else
  return false;
#endif
}

long long operatorNewCalls() { return g_new_calls.load(); }

void beginSpan() {
  g_span_new_calls = 0;
  g_span_new_bytes = 0;
  g_span_mallocs = 0;
  g_in_span = true;
}

void endSpan() { g_in_span = false; }

void resumeSpan() { g_in_span = true; }

AllocationSpan span() {
  return {g_span_new_calls.load(), g_span_new_bytes.load(), g_span_mallocs.load()};
}

}  // namespace canopy::test
