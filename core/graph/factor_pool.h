// Factor pools: this thread's factors of one type that a solver deleted (handed over by its
// removed-factor sink), kept up to a capacity so that the type's create() re-fills one in
// place instead of allocating a new factor and its storage (issue 14). One pool per type and
// thread: a back end creates and deletes its factors on the thread that runs it.
#pragma once

#include <cstddef>
#include <memory>
#include <vector>

#include "core/graph/factor.h"

namespace canopy {

// This thread's pool of T.
template <class T>
std::vector<std::unique_ptr<T>>& factorPool() {
  thread_local std::vector<std::unique_ptr<T>> pool;
  return pool;
}

// Keeps `factor` in factorPool<T>() when it is a T and the pool holds fewer than `capacity`
// (reserved on first use, so keeping one never allocates); destroys it otherwise.
template <class T>
void recycleIntoPool(std::unique_ptr<NonlinearFactor> factor, std::size_t capacity) {
  auto* typed = dynamic_cast<T*>(factor.get());
  std::vector<std::unique_ptr<T>>& pool = factorPool<T>();
  if (typed == nullptr || pool.size() >= capacity) return;
  if (pool.capacity() == 0) pool.reserve(capacity);
  factor.release();
  pool.emplace_back(typed);
}

}  // namespace canopy
