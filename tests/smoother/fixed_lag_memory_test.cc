// Memory bounded by the window: 100 000 updates of a small, deterministic VIO-shaped stream
// (not `unit`: seconds natively). The number of factor slots, values, timestamps and cliques
// must stop growing after warm-up, and the solver stays consistent (checked every 1000
// updates); the process's resident memory is reported (not asserted: the allocator may keep
// freed pages). This is a memory test, not a fuzz: the randomized stream with faults,
// re-stamps and lag changes checked against the exact answer is fixed_lag_fuzz_test.cc (and
// canopy_bench_fuzz_smoother for 100 000 updates).
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "datasets/synthetic/vio_window_stream.h"

namespace canopy {
namespace {

// VmRSS of this process in kB (0 when /proc is not there).
long residentKb() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return 0;
}

TEST(FixedLagMemory, CountsStayFlatOverOneHundredThousandUpdates) {
  VioWindowStreamOptions so;
  so.lag_keyframes = 5;
  so.multi_pose_factors = 6;
  so.max_span = 4;
  VioWindowStream stream(so);
  FixedLagSmootherOptions o;
  o.lag_ns = stream.lagNs();
  FixedLagSmoother smoother(o);
  std::size_t max_slots = 0, max_values = 0, max_stamps = 0;
  int max_cliques = 0;
  long rss_warm = 0;
  const int kUpdates = 100000, kWarmup = 1000;
  for (int k = 0; k < kUpdates; ++k) {
    VioWindowStep step = stream.next();
    const FixedLagResult r =
        smoother.update(std::move(step.factors), step.values, step.timestamps, step.remove);
    ASSERT_TRUE(r.status.isOk()) << k << ": " << r.status.toString();
    stream.acknowledge(r.new_factor_slots);
    const std::size_t slots = smoother.factors().numSlots();
    const std::size_t values = smoother.isam2().linearizationPoint().size();
    const std::size_t stamps = smoother.timestamps().size();
    const int cliques = smoother.isam2().bayesTree().numCliques();
    if (k % 1000 == 0) {
      ASSERT_EQ(smoother.isam2().checkInvariants(), "") << "update " << k;
    }
    if (k < kWarmup) {
      max_slots = std::max(max_slots, slots);
      max_values = std::max(max_values, values);
      max_stamps = std::max(max_stamps, stamps);
      max_cliques = std::max(max_cliques, cliques);
      if (k == kWarmup - 1) rss_warm = residentKb();
      continue;
    }
    // After warm-up nothing may exceed what the warm-up reached.
    ASSERT_LE(slots, max_slots) << "factor slots grow at update " << k;
    ASSERT_LE(values, max_values) << "values grow at update " << k;
    ASSERT_LE(stamps, max_stamps) << "timestamps grow at update " << k;
    ASSERT_LE(cliques, max_cliques) << "cliques grow at update " << k;
  }
  EXPECT_EQ(max_values, 3u * so.lag_keyframes);
  const long rss_end = residentKb();
  std::printf("rss after %d updates: %ld kB, after %d: %ld kB; slots %zu, values %zu, cliques %d\n",
              kWarmup, rss_warm, kUpdates, rss_end, max_slots, max_values, max_cliques);
  RecordProperty("rss_kb_warm", static_cast<int>(rss_warm));
  RecordProperty("rss_kb_end", static_cast<int>(rss_end));
}

}  // namespace
}  // namespace canopy
