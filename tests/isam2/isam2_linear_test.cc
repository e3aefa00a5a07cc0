// Isam2 on random linear Gaussian problems (VectorXd variables of dimension 3 and 6), fed
// over many updates with new variables, loop closures, factor removals and constraint
// groups. With wildfire_threshold = 0 every update must give exactly what a batch solve of
// the live factors gives: the estimate (dense/sparse least squares written in the test),
// the Bayes tree's information (Σ CᵀC over the cliques = H and the gradient of the
// linearization at θ), and every marginal covariance (blocks of H⁻¹). Cholesky, QR and a
// solver that relinearizes everything at every update must all agree.
#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <string>

#include "core/batch/batch_solver.h"
#include "tests/isam2/linear_stream_check.h"

namespace canopy {
namespace {

using test::LinearReference;
using test::LinearStream;
using test::LinearStreamOptions;
using test::LinearUpdate;
using test::LinearSpec;
using test::maxAbs;
using test::Checks;
using test::runStream;

TEST(Isam2Linear, EveryUpdateEqualsBatch) {
  LinearStreamOptions o;
  runStream(50, o, Checks{true, -1, 1e-9}, 1);
}

TEST(Isam2Linear, EveryUpdateEqualsBatchWithManyRemovalsAndLoops) {
  LinearStreamOptions o;
  o.max_new_variables = 2;
  o.p_loop = 0.7;
  o.p_remove = 0.7;
  o.p_constrain = 0.6;
  o.p_prior = 0.5;
  runStream(50, o, Checks{true, -1, 1e-9}, 1);
}

TEST(Isam2Linear, ChainLikeStreamEqualsBatch) {
  // Mostly odometry to the newest variable, few priors and loops: deep trees in which
  // changes reach far down, where a partial back-substitution would show.
  LinearStreamOptions o;
  o.odometry_window = 1;
  o.p_prior = 0.1;
  o.p_second_link = 0.05;
  o.p_loop = 0.1;
  o.p_remove = 0.1;
  runStream(40, o, Checks{true, -1, 1e-9}, 1);
}

TEST(Isam2Linear, WildfireSkipsSmallChangesButTheBestEstimateIsExact) {
  std::mt19937 rng(7);
  LinearStreamOptions so;
  so.odometry_window = 1;
  so.p_prior = 0.3;
  so.p_second_link = 0.0;
  so.p_loop = 0.0;
  so.p_remove = 0.0;
  so.p_constrain = 0.0;
  so.initial_scale = 0.0;
  LinearStream stream(&rng, so);
  Isam2Options options;  // wildfire_threshold 0.001
  options.enable_relinearization = false;
  Isam2 isam(options);
  std::map<int, FactorSlot> slots;
  double worst_wildfire = 0.0;
  int partial = 0;
  for (int step = 0; step < 60; ++step) {
    const LinearUpdate u = stream.next();
    const Isam2Result r = test::applyUpdate(stream, u, &isam, &slots);
    ASSERT_TRUE(r.status.isOk()) << r.status.toString();
    stream.commit(u);
    partial += r.cliques_solved < r.cliques ? 1 : 0;
    const LinearReference ref(stream.liveSpecs(), stream.dims());
    const Values estimate = isam.calculateEstimate();
    const Values best = isam.calculateBestEstimate();
    for (Key k : ref.keys()) {
      EXPECT_LT(maxAbs(test::valueOf(best, k) - ref.solution(k)), 1e-9) << k << " update " << step;
      worst_wildfire = std::max(worst_wildfire, maxAbs(test::valueOf(estimate, k) - ref.solution(k)));
    }
  }
  // Wildfire left some δ stale, by about the threshold.
  EXPECT_GT(partial, 20);
  EXPECT_GT(worst_wildfire, 1e-9);
  EXPECT_LT(worst_wildfire, 1e-2);
}

// The estimate matches optimizeBatch (Gauss-Newton, one step solves a linear problem) on a
// factor graph holding copies of the live factors.
TEST(Isam2Linear, FinalEstimateEqualsBatchGaussNewton) {
  std::mt19937 rng(7);
  LinearStream stream(&rng, LinearStreamOptions());
  Isam2Options options;
  options.wildfire_threshold = 0.0;
  Isam2 isam(options);
  std::map<int, FactorSlot> slots;
  Values initial;
  for (int step = 0; step < 40; ++step) {
    const LinearUpdate u = stream.next();
    for (const auto& [key, value] : u.new_values) initial.insertOrAssign(key, value);
    ASSERT_TRUE(test::applyUpdate(stream, u, &isam, &slots).status.isOk());
    stream.commit(u);
  }
  FactorGraph copies;
  for (int id : stream.live()) copies.add(stream.spec(id).make());
  BatchOptions batch;
  batch.method = BatchOptions::Method::kGaussNewton;
  batch.relative_error_tol = 0.0;
  batch.absolute_error_tol = 0.0;
  batch.max_iterations = 2;
  Values values = initial;
  const BatchSummary s = optimizeBatch(copies, batch, &values);
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  const Values estimate = isam.calculateEstimate();
  ASSERT_EQ(estimate.size(), values.size());
  for (const auto& [key, value] : values) {
    EXPECT_LT(maxAbs(test::valueOf(estimate, key) - std::get<Eigen::VectorXd>(value)), 1e-9) << key;
  }
}

}  // namespace
}  // namespace canopy
