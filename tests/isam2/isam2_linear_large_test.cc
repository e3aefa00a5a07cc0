// The large variant of isam2_linear_test.cc (not a `unit` test: tens of seconds): hundreds
// of variables and hundreds of updates, every one checked against the batch solution.
#include <gtest/gtest.h>

#include <chrono>
#include <iostream>

#include "tests/isam2/linear_stream_check.h"

namespace canopy {
namespace {

using test::Checks;
using test::LinearStreamOptions;
using test::runStream;

// Hundreds of variables and hundreds of updates; the tree's information is compared in full
// every 50 updates, a few random marginal covariances after every update.
TEST(Isam2LinearLarge, HundredsOfUpdatesEqualBatch) {
  const auto t0 = std::chrono::steady_clock::now();
  LinearStreamOptions o;
  o.odometry_window = 3;
  runStream(300, o, Checks{false, 3, 1e-9}, 50);
  std::cout << "  " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";
}

}  // namespace
}  // namespace canopy
