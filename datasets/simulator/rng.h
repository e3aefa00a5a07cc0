// Deterministic random numbers for the simulator: std::mt19937_64 (its output sequence is
// fixed by the C++ standard) turned into uniforms and Gaussians by code written here, not by
// std::*_distribution (whose algorithms differ between standard libraries), so a seed gives
// the same sequence on every platform Canopy builds for.
#pragma once

#include <cmath>
#include <cstdint>
#include <random>

namespace canopy::datasets::detail {

class SimRng {
 public:
  // Independent streams from one seed: `stream` is mixed in with SplitMix64 (Steele et al.,
  // "Fast splittable pseudorandom number generators", OOPSLA 2014).
  SimRng(std::uint64_t seed, std::uint64_t stream)
      : engine_(mix(seed * 0x9E3779B97F4A7C15ULL ^ mix(stream))) {}

  // Uniform in [0, 1), 53 random bits.
  double uniform01() { return static_cast<double>(engine_() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  // Uniform integer in [0, n), n > 0 (rejection sampling, unbiased).
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % n);
    for (;;) {
      const std::uint64_t x = engine_();
      if (x < limit) return x % n;
    }
  }
  // Standard normal (Marsaglia polar method; the second value is kept for the next call).
  double gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    for (;;) {
      const double x = 2.0 * uniform01() - 1.0;
      const double y = 2.0 * uniform01() - 1.0;
      const double s = x * x + y * y;
      if (s > 0.0 && s < 1.0) {
        const double f = std::sqrt(-2.0 * std::log(s) / s);
        spare_ = y * f;
        has_spare_ = true;
        return x * f;
      }
    }
  }

 private:
  static std::uint64_t mix(std::uint64_t z) {
    z += 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

  std::mt19937_64 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace canopy::datasets::detail
