// Per-update work of the fixed-lag smoother is proportional to what changed, not to the
// window (issue 14): on a pose chain with sparse local loop factors (no smart factors),
// the variables re-eliminated per steady-state update must not grow with the lag, and the
// keys leaving the window must already be leaves (no forced re-elimination), for a lag of
// 10 and of 100 keyframes. The estimate is checked against batch GN on the smoother's own
// factors (marginals included) so that locality is not bought with a wrong answer.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "core/batch/batch_solver.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/smoother/fixed_lag_smoother.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

constexpr std::int64_t kPeriod = 100'000'000;  // 10 Hz

struct Locality {
  int max_reeliminated = 0;  // over the steady-state updates
  int forced = 0;            // updates whose leaving keys were not leaves
  double max_batch_diff = 0.0;
};

Locality run(int lag_keyframes, int keyframes) {
  std::mt19937 rng(17);
  FixedLagSmootherOptions options;
  options.lag_ns = (lag_keyframes - 1) * kPeriod;
  options.isam2.relinearize_threshold = 1e-3;
  options.isam2.relinearize_skip = 1;
  FixedLagSmoother smoother(options);
  const NoiseModel odo = NoiseModel::isotropic(6, 0.01).value();
  const NoiseModel loop = NoiseModel::isotropic(6, 0.05).value();
  std::vector<Pose3> truth;
  Locality out;
  for (int k = 0; k < keyframes; ++k) {
    // A helix: yaw 0.05 rad and 0.3 m forward per keyframe.
    truth.push_back(
        Pose3::exp((Eigen::Matrix<double, 6, 1>() << 0, 0, 0.05 * k, 0.3 * k, 0, 0).finished()));
    FactorGraph graph;
    Values values;
    Pose3 guess = truth[k].boxplus(test::randomVector<6>(rng, 0.01));
    if (k == 0) {
      graph.emplace<PriorFactor<Pose3>>(X(0), truth[0], odo);
    } else {
      const Pose3 d = Pose3::between(truth[k - 1], truth[k]).boxplus(test::randomVector<6>(rng, 0.003));
      graph.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), d, odo);
      Pose3 previous;
      EXPECT_TRUE(smoother.calculateEstimate(X(k - 1), &previous).isOk());
      guess = previous * d;
    }
    if (k >= 3 && k % 2 == 0) {  // a sparse local loop factor
      const Pose3 d = Pose3::between(truth[k - 3], truth[k]).boxplus(test::randomVector<6>(rng, 0.01));
      graph.emplace<BetweenFactor<Pose3>>(X(k - 3), X(k), d, loop);
    }
    EXPECT_TRUE(values.insert(X(k), guess).isOk());
    const FixedLagResult r = smoother.update(std::move(graph), values, {{X(k), k * kPeriod}});
    EXPECT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    if (k >= lag_keyframes + 5) {
      out.max_reeliminated = std::max(out.max_reeliminated, r.isam2.variables_reeliminated);
      out.forced += r.forced_leaves ? 1 : 0;
    }
  }
  EXPECT_EQ(smoother.isam2().checkInvariants(), "");
  for (int it = 0; it < 3; ++it) {  // converge: updates without new factors relinearize
    EXPECT_TRUE(smoother.update(FactorGraph(), Values(), {}).status.isOk());
  }
  EXPECT_EQ(smoother.isam2().linearizationPoint().size(), static_cast<std::size_t>(lag_keyframes));
  // The same factors (window and marginals) solved in batch from the smoother's estimate.
  Values batch = smoother.calculateEstimate();
  BatchOptions bo;
  bo.relative_error_tol = 1e-14;
  bo.absolute_error_tol = 1e-14;
  EXPECT_TRUE(optimizeBatch(smoother.factors(), bo, &batch).status.isOk());
  for (int k = keyframes - lag_keyframes; k < keyframes; ++k) {
    Pose3 T;
    EXPECT_TRUE(smoother.calculateEstimate(X(k), &T).isOk());
    out.max_batch_diff =
        std::max(out.max_batch_diff, (T.translation() - batch.at<Pose3>(X(k)).translation()).norm());
  }
  return out;
}

TEST(FixedLagLocality, ReeliminatedVariablesDoNotGrowWithTheLag) {
  const Locality short_lag = run(10, 60);
  const Locality long_lag = run(100, 150);
  // A new pose and a loop factor to three poses back: the path from there to the root, and
  // the neighbours of a relinearized pose (forcing the leaving pose into the top, as the
  // smoother did before, re-eliminates the path from the oldest pose, i.e. the whole window).
  EXPECT_LE(short_lag.max_reeliminated, 8);
  EXPECT_EQ(long_lag.max_reeliminated, short_lag.max_reeliminated);
  EXPECT_EQ(short_lag.forced, 0);
  EXPECT_EQ(long_lag.forced, 0);
  EXPECT_LT(short_lag.max_batch_diff, 1e-3);
  EXPECT_LT(long_lag.max_batch_diff, 1e-3);
}

}  // namespace
}  // namespace canopy
