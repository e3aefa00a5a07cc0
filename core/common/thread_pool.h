// ThreadPool: a fixed set of worker threads for the data-parallel loops of one solver
// update (linearizing factors, eliminating independent cliques). parallelFor(n, fn) runs
// fn(0..n-1) on the workers and the calling thread and returns when all have run; with one
// thread it is a plain loop on the caller. Indices are handed out one at a time from an
// atomic counter, so which thread runs an index varies, never what is computed for it.
//
// One parallelFor at a time per pool (the solver's update is single-threaded outside these
// loops); fn must not throw.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace canopy {

class ThreadPool {
 public:
  // `threads` counts the caller: threads - 1 workers are started (none for 1 or less).
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }
  // fn(i) for i in [0, n); fn is called by reference, nothing is allocated.
  template <class F>
  void parallelFor(int n, const F& fn) {
    run(n, &fn, [](const void* f, int i) { (*static_cast<const F*>(f))(i); });
  }

 private:
  using Call = void (*)(const void*, int);
  void run(int n, const void* fn, Call call);
  void workerLoop();
  // Runs indices from next_ until none is left.
  void drain();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  const void* fn_ = nullptr;
  Call call_ = nullptr;
  int n_ = 0;
  std::atomic<int> next_{0};
  int busy_ = 0;                 // workers inside the current loop
  std::uint64_t generation_ = 0;  // one per parallelFor
  bool stop_ = false;
};

}  // namespace canopy
