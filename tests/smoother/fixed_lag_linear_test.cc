// The fixed-lag smoother on linear Gaussian problems, where marginalization is exact: after
// every update the estimate and marginal covariance of every key in the window equal the
// full-batch solution of the whole history, and a dense Schur-complement window reference.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "tests/smoother/fixed_lag_drivers.h"

namespace canopy::test {
namespace {

TEST(FixedLagLinear, ChainEqualsFullHistoryCholesky) {
  runChain(/*dim=*/4, /*keyframes=*/40, /*window=*/8, Factorization::kCholesky, true, 1);
}

TEST(FixedLagLinear, ChainEqualsFullHistoryQr) { runChain(4, 40, 8, Factorization::kQr, true, 2); }

// Landmarks that outlive the window (issue 16 §1, a back end's landmark_continuity): each
// landmark l(j) is observed by every keyframe of its life (2 to 20 keyframes, the window is
// 6) through a 3-row linear factor on (x(k), l(j)), and re-stamped so that the smoother
// keeps it while it is observed and marginalizes it with the last keyframe that saw it:
//   - kNewest: with its newest observation's time (it moves to the newest time group);
//   - kOldestInWindow: with its oldest observation still in the window, re-stamped as that
//     leaves (vio::Backend's order: eliminated before the poses that saw it; the re-stamp
//     of a landmark in the leaving group may force the leaving keys into the top).
// Linear, so marginalization is exact: after every update the window must equal the
// full-history batch solution with every landmark a variable.
enum class LandmarkStamp { kNewest, kOldestInWindow };

void runRestampedLandmarks(LandmarkStamp policy) {
  std::mt19937 rng(16);
  constexpr int kDim = 3, kKeyframes = 60, kWindow = 6;
  SmootherTwin twin((kWindow - 1) * 100 * kMs, /*keep_full_history=*/true);
  struct Landmark {
    int id, first, last;  // observed by keyframes first..last
    int stamp;            // keyframe of its timestamp
  };
  std::vector<Landmark> live;
  int next_id = 0, restamps = 0, max_reeliminated = 0, landmarks_marginalized = 0, forced = 0;
  for (int k = 0; k < kKeyframes; ++k) {
    const std::int64_t t = k * 100 * kMs;
    Factors f;
    std::vector<SmootherTwin::NewKey> new_keys = {{x(k), kDim, true, t}};
    KeyTimestamps restamp;
    f.push_back(k == 0 ? randomPrior(rng, x(0), kDim) : randomBetween(rng, x(k - 1), x(k), kDim));
    for (int n = 0; n < 2; ++n) {
      const int life = 2 + static_cast<int>(rng() % 19);
      live.push_back({next_id, k, k + life - 1, k});
      new_keys.push_back({Key('l', next_id++), kDim, true, t});
      f.push_back(randomLinearFactor(rng, {x(k), Key('l', live.back().id)}, {kDim, kDim}, 3));
    }
    // The oldest keyframe that stays in the window after this update.
    const int oldest_kept = std::max(0, k - kWindow + 1);
    for (Landmark& m : live) {
      const Key l('l', m.id);
      if (m.first == k || !twin.smoother().timestamps().count(l)) continue;
      if (m.last >= k) f.push_back(randomLinearFactor(rng, {x(k), l}, {kDim, kDim}, 3));
      const int stamp = policy == LandmarkStamp::kNewest
                            ? std::min(k, m.last)
                            : std::clamp(oldest_kept, m.first, m.last);
      if (stamp != m.stamp) {
        restamp[l] = stamp * 100 * kMs;
        m.stamp = stamp;
        ++restamps;
      }
    }
    // The previous keyframe's time group: x(k-1) and the landmarks it saw last.
    int previous_group = 0;
    for (const auto& [key, stamp] : twin.smoother().timestamps()) {
      previous_group += stamp == t - 100 * kMs;
    }
    const int new_group = static_cast<int>(new_keys.size());
    const FixedLagResult r = twin.update(std::move(f), new_keys, {}, restamp);
    ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    forced += r.forced_leaves;
    if (policy == LandmarkStamp::kNewest) {
      // Moving to the newest group never forces the leaving keys into the top, and an update
      // that relinearizes nothing (every relinearize_skip-th one does) re-eliminates only the
      // two newest time groups.
      EXPECT_FALSE(r.forced_leaves) << "keyframe " << k;
      if (r.isam2.variables_relinearized == 0) {
        EXPECT_LE(r.isam2.variables_reeliminated, previous_group + new_group) << "keyframe " << k;
      }
    }
    twin.check();
    if (::testing::Test::HasFailure()) FAIL() << "at keyframe " << k;
    for (Key m : r.marginalized_keys) landmarks_marginalized += m.chr() == 'l';
    if (k >= kWindow) max_reeliminated = std::max(max_reeliminated, r.isam2.variables_reeliminated);
    live.erase(std::remove_if(live.begin(), live.end(),
                              [&](const Landmark& m) { return m.last < k - kWindow; }),
               live.end());
  }
  EXPECT_GT(restamps, kKeyframes);
  EXPECT_GT(landmarks_marginalized, kKeyframes);
  std::printf("{\"test\": \"restamped_landmarks\", \"policy\": \"%s\", \"restamps\": %d, "
              "\"landmarks_marginalized\": %d, \"forced_leaves\": %d, "
              "\"max_variables_reeliminated\": %d}\n",
              policy == LandmarkStamp::kNewest ? "newest" : "oldest_in_window", restamps,
              landmarks_marginalized, forced, max_reeliminated);
}

TEST(FixedLagLinear, LandmarksStampedWithTheirNewestObservationEqualFullHistory) {
  runRestampedLandmarks(LandmarkStamp::kNewest);
}

TEST(FixedLagLinear, LandmarksStampedWithTheirOldestInWindowObservationEqualFullHistory) {
  runRestampedLandmarks(LandmarkStamp::kOldestInWindow);
}

TEST(FixedLagLinear, FuzzShort) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    FuzzOptions o;
    o.seed = seed;
    o.updates = 250;
    o.factorization = seed % 2 == 0 ? Factorization::kQr : Factorization::kCholesky;
    o.full_history = seed == 1;
    runFuzz(o);
  }
}

}  // namespace
}  // namespace canopy::test
