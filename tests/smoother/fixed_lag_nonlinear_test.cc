// The fixed-lag smoother on a nonlinear, VIO-shaped problem (datasets/synthetic/
// vio_window_stream.h): pose/velocity/bias states, 15-dim factors between consecutive
// states, multi-pose factors removed before their oldest pose leaves. Checked against the
// batch solver on the smoother's own window (its factors and its marginal factors), and the
// synthetic factors' Jacobians against numerical differences.
#include <gtest/gtest.h>

#include <random>

#include "core/batch/batch_solver.h"
#include "datasets/synthetic/vio_window_stream.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

// Central differences of the whitened residual (b = -r of the linearization) through each
// key's boxplus, against the linearized A.
void expectJacobiansMatch(const NonlinearFactor& f, const Values& values, double tol) {
  JacobianFactor jf;
  ASSERT_TRUE(f.linearize(values, &jf).isOk());
  for (int i = 0; i < jf.numKeys(); ++i) {
    const Key k = jf.key(i);
    Eigen::MatrixXd numeric(jf.rows(), jf.dim(i));
    for (int j = 0; j < jf.dim(i); ++j) {
      Eigen::VectorXd d = Eigen::VectorXd::Zero(jf.dim(i));
      const double h = 1e-6;
      d[j] = h;
      Values plus = values, minus = values;
      EXPECT_TRUE(plus.boxplusInPlace(k, d.data()).isOk());
      d[j] = -h;
      EXPECT_TRUE(minus.boxplusInPlace(k, d.data()).isOk());
      JacobianFactor jp, jm;
      ASSERT_TRUE(f.linearize(plus, &jp).isOk());
      ASSERT_TRUE(f.linearize(minus, &jm).isOk());
      numeric.col(j) = -(jp.b() - jm.b()) / (2 * h);
    }
    EXPECT_LT((jf.A(i) - numeric).cwiseAbs().maxCoeff(),
              tol * std::max(1.0, numeric.cwiseAbs().maxCoeff()))
        << "key " << k << "\nanalytic\n"
        << jf.A(i) << "\nnumeric\n"
        << numeric;
  }
}

TEST(VioWindowFactors, JacobiansMatchNumerical) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    Values v;
    for (int k = 0; k < 4; ++k) {
      ASSERT_TRUE(v.insert(X(k), Pose3::exp(test::randomVector<6>(rng, 1.5))).isOk());
      ASSERT_TRUE(v.insert(V(k), test::randomVector<3>(rng, 2.0)).isOk());
      ASSERT_TRUE(
          v.insert(B(k), ImuBias(test::randomVector<3>(rng, 0.1), test::randomVector<3>(rng, 0.01)))
              .isOk());
    }
    Eigen::Matrix<double, 15, 1> sigmas = Eigen::Matrix<double, 15, 1>::Constant(0.1);
    const StateBetweenFactor between(
        {X(0), V(0), B(0), X(1), V(1), B(1)}, Pose3::exp(test::randomVector<6>(rng, 1.0)),
        test::randomVector<3>(rng, 1.0), NoiseModel::diagonal(sigmas).value());
    expectJacobiansMatch(between, v, 1e-6);
    const MultiPoseFactor multi({X(1), X(0), X(3), X(2)},
                                {test::randomVector<3>(rng, 3.0), test::randomVector<3>(rng, 3.0),
                                 test::randomVector<3>(rng, 3.0)},
                                0.05);
    expectJacobiansMatch(multi, v, 1e-6);
  }
}

// With kFree, the smoother and the batch solver minimize the same function (the marginals
// through their first-order model), so they agree to the solver tolerance; with kFrozen the
// keys of the marginals stay at their first estimate, and with kFej the Jacobians on them do
// (the smoother's fixed point is J(x̄)ᵀr(x) = 0, not J(x)ᵀr(x) = 0), which moves the optimum by
// a small fraction of the noise.
void runVioWindow(MarginalLinearization policy, double pose_tol) {
  VioWindowStreamOptions so;
  so.lag_keyframes = 8;
  so.multi_pose_factors = 15;
  so.max_span = 6;
  VioWindowStream stream(so);
  FixedLagSmootherOptions o;
  o.lag_ns = stream.lagNs();
  o.isam2.relinearize_threshold = 1e-7;
  o.isam2.relinearize_skip = 1;
  o.isam2.wildfire_threshold = 0.0;
  o.marginal_linearization = policy;
  FixedLagSmoother smoother(o);
  for (int k = 0; k < 40; ++k) {
    VioWindowStep step = stream.next();
    const FixedLagResult r =
        smoother.update(std::move(step.factors), step.values, step.timestamps, step.remove);
    ASSERT_TRUE(r.status.isOk()) << "keyframe " << k << ": " << r.status.toString();
    stream.acknowledge(r.new_factor_slots);
    ASSERT_EQ(smoother.isam2().checkInvariants(), "") << k;
    // The window holds exactly the last lag_keyframes states.
    const int first = std::max(0, k - so.lag_keyframes + 1);
    EXPECT_EQ(smoother.isam2().linearizationPoint().size(),
              3u * static_cast<unsigned>(k - first + 1));
    for (int old = 0; old < first; ++old) {
      EXPECT_FALSE(smoother.isam2().linearizationPoint().exists(X(old))) << old;
    }
    if (k % 10 != 9) continue;
    // Converge the smoother (updates without new factors relinearize and re-solve), then
    // compare with batch Gauss-Newton on the very same factors, marginals included.
    for (int it = 0; it < 4; ++it) {
      const FixedLagResult e = smoother.update(FactorGraph(), Values(), {});
      ASSERT_TRUE(e.status.isOk()) << e.status.toString();
    }
    Values batch = smoother.calculateEstimate();
    BatchOptions bo;
    bo.method = BatchOptions::Method::kGaussNewton;
    bo.max_iterations = 20;
    const BatchSummary summary = optimizeBatch(smoother.factors(), bo, &batch);
    ASSERT_TRUE(summary.status.isOk()) << summary.status.toString();
    const Values est = smoother.calculateEstimate();
    for (int i = first; i <= k; ++i) {
      const Pose3& a = est.at<Pose3>(X(i));
      const Pose3& b = batch.at<Pose3>(X(i));
      EXPECT_LT(a.boxminus(b).norm(), pose_tol) << "X" << i << " at keyframe " << k;
      EXPECT_LT((est.at<Eigen::Vector3d>(V(i)) - batch.at<Eigen::Vector3d>(V(i))).norm(),
                10 * pose_tol);
      // And both are near the truth the stream was made from.
      EXPECT_LT((a.translation() - stream.truePose(i).translation()).norm(), 0.2) << i;
    }
  }
}

TEST(FixedLagNonlinear, VioWindowMatchesBatchOfTheSameWindow) {
  runVioWindow(MarginalLinearization::kFree, 2e-6);
}

TEST(FixedLagNonlinear, VioWindowWithFrozenMarginalKeysIsNearBatch) {
  runVioWindow(MarginalLinearization::kFrozen, 2e-3);
}

TEST(FixedLagNonlinear, VioWindowWithFirstEstimateJacobiansIsNearBatch) {
  runVioWindow(MarginalLinearization::kFej, 2e-3);
}

}  // namespace
}  // namespace canopy
