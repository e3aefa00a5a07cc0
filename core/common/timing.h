// Wall-clock timing of the solvers' phases: one steady clock and one helper for every module.
#pragma once

#include <chrono>

namespace canopy {

using SteadyClock = std::chrono::steady_clock;

// Seconds from t0 to now.
inline double secondsSince(SteadyClock::time_point t0) {
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

}  // namespace canopy
