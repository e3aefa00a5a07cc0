// Drivers of the linear fixed-lag smoother tests (fixed_lag_linear_test.cc for the quick
// ones, fixed_lag_long_test.cc for the long ones).
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <random>

#include "tests/smoother/smoother_twin.h"

namespace canopy::test {

constexpr std::int64_t kMs = 1'000'000;
Key x(int i) { return Key('x', i); }

using Factors = std::vector<std::unique_ptr<LinearTestFactor>>;

// An "IMU-like" chain: one `dim`-dimensional state per keyframe (every 100 ms), a full-rank
// factor between consecutive states, and cross factors on 2–4 states reaching back up to
// the whole window. Checked after every update against the full history and the window.
// `configure`, when given, adjusts the smoother's options (SmootherTwin::options()).
inline void runChain(int dim, int keyframes, int window, Factorization fz, bool full_history,
                     std::uint32_t seed,
                     const std::function<void(FixedLagSmootherOptions*)>& configure = {}) {
  std::mt19937 rng(seed);
  FixedLagSmootherOptions options = SmootherTwin::options((window - 1) * 100 * kMs, fz);
  if (configure) configure(&options);
  SmootherTwin twin(options, full_history);
  for (int k = 0; k < keyframes; ++k) {
    Factors f;
    if (k == 0) {
      f.push_back(randomPrior(rng, x(0), dim));
    } else {
      f.push_back(randomBetween(rng, x(k - 1), x(k), dim));
      const int oldest = std::max(0, k - window + 1);
      const int n_cross = static_cast<int>(rng() % 3);
      for (int c = 0; c < n_cross && k - oldest >= 2; ++c) {
        std::vector<Key> keys = {x(k)};
        const int span = 1 + static_cast<int>(rng() % 3);
        for (int s = 0; s < span; ++s) {
          const Key other = x(oldest + static_cast<int>(rng() % static_cast<unsigned>(k - oldest)));
          if (std::find(keys.begin(), keys.end(), other) == keys.end()) keys.push_back(other);
        }
        f.push_back(randomLinearFactor(rng, keys, std::vector<int>(keys.size(), dim), 3));
      }
    }
    const FixedLagResult r = twin.update(std::move(f), {{x(k), dim, true, k * 100 * kMs}});
    ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    twin.check();
    if (::testing::Test::HasFailure()) FAIL() << "at keyframe " << k;
    if (k >= window) {
      EXPECT_EQ(r.marginalized_keys.size(), 1u) << k;
    }
  }
}

// Random keyframe patterns like a VO front end: every frame is added, frames that do not
// become keyframes are dropped again by removing their factors; random cross factors among
// keyframes of the window; random removals of cross factors; a key without a timestamp (a
// calibration-like variable) that is never marginalized; random lags.
struct FuzzOptions {
  int updates = 600;
  int dim = 2;
  std::uint32_t seed = 1;
  Factorization factorization = Factorization::kCholesky;
  bool full_history = false;
};

inline void runFuzz(const FuzzOptions& o) {
  std::mt19937 rng(o.seed);
  const int window = 3 + static_cast<int>(rng() % 8);
  SmootherTwin twin(window * 100 * kMs, o.full_history, o.factorization);
  const Key calib('c', 0);
  std::vector<int> keyframes;  // in the window (the twin tells which are gone)
  int pending = -1;            // last frame, not (yet) a keyframe
  std::vector<FactorSlot> pending_slots;
  std::vector<FactorSlot> cross;  // removable cross factors
  std::int64_t t = 0;
  for (int k = 0; k < o.updates; ++k) {
    t += (50 + static_cast<int>(rng() % 100)) * kMs;
    Factors f;
    std::vector<SmootherTwin::NewKey> new_keys = {{x(k), o.dim, true, t}};
    std::vector<FactorSlot> remove;
    // The previous frame is promoted to a keyframe or dropped.
    pending_slots.erase(std::remove_if(pending_slots.begin(), pending_slots.end(),
                                       [&](FactorSlot s) { return twin.live().count(s) == 0; }),
                        pending_slots.end());
    if (pending >= 0) {
      // (When its factor died with a marginalized keyframe it can only be kept.)
      if (!pending_slots.empty() && rng() % 3 == 0) {
        remove = pending_slots;  // dropped: all its factors go, so the key goes
      } else {
        keyframes.push_back(pending);
      }
      pending = -1;
    }
    keyframes.erase(std::remove_if(keyframes.begin(), keyframes.end(),
                                   [&](int i) { return !twin.inWindow(x(i)); }),
                    keyframes.end());
    cross.erase(std::remove_if(cross.begin(), cross.end(),
                               [&](FactorSlot s) { return twin.live().count(s) == 0; }),
                cross.end());
    const std::size_t first_new = 0;
    if (keyframes.empty()) {
      f.push_back(randomPrior(rng, x(k), o.dim));
      if (k == 0) {
        f.push_back(randomPrior(rng, calib, o.dim));
        new_keys.push_back({calib, o.dim, false, 0});
      }
    } else {
      f.push_back(randomBetween(rng, x(keyframes.back()), x(k), o.dim));
    }
    // Cross factors among window keyframes and the new frame (sometimes the calibration).
    const int n_cross = keyframes.size() >= 2 ? static_cast<int>(rng() % 3) : 0;
    std::vector<std::size_t> cross_at;
    for (int c = 0; c < n_cross; ++c) {
      std::vector<Key> keys = {x(keyframes[rng() % keyframes.size()])};
      const Key other = x(keyframes[rng() % keyframes.size()]);
      if (other != keys[0]) keys.push_back(other);
      if (rng() % 5 == 0) keys.push_back(calib);
      if (keys.size() < 2) continue;
      cross_at.push_back(f.size());
      f.push_back(randomLinearFactor(rng, keys, std::vector<int>(keys.size(), o.dim), 2));
    }
    // Random removal of an old cross factor (never one just added).
    if (!cross.empty() && rng() % 4 == 0) {
      const std::size_t i = rng() % cross.size();
      if (std::find(remove.begin(), remove.end(), cross[i]) == remove.end())
        remove.push_back(cross[i]);
      cross.erase(cross.begin() + static_cast<long>(i));
    }
    const FixedLagResult r = twin.update(std::move(f), new_keys, remove);
    ASSERT_TRUE(r.status.isOk()) << "update " << k << ": " << r.status.toString();
    pending = k;
    pending_slots = {r.new_factor_slots[first_new]};
    for (std::size_t i : cross_at) {
      const FactorSlot s = r.new_factor_slots[i];
      // A cross factor on the pending frame would keep it alive when dropped: they only
      // touch keyframes, so it can be removed independently.
      cross.push_back(s);
    }
    twin.check(1e-8, /*covariances=*/k % 5 == 0);
    if (::testing::Test::HasFailure()) FAIL() << "seed " << o.seed << ", update " << k;
  }
  // The run did what it is for: most frames left the window, some were dropped.
  EXPECT_GT(twin.marginalized().size(), static_cast<std::size_t>(o.updates / 3));
  EXPECT_GT(twin.dropped().size(), static_cast<std::size_t>(o.updates / 20));
}

}  // namespace canopy::test
