// First-estimate Jacobians (FixedLagSmootherOptions::marginal_linearization, kFej; factor.h,
// NonlinearFactor::linearizeFej). The factor interface: the Jacobians at the first estimates
// (checked numerically), the residual at the current values, and the plain linearization
// where the two points coincide. The smoother: on a linear Gaussian problem every policy
// gives the full-batch answer; on a nonlinear one FEJ converges to its own fixed point
// Σ J(x̄)ᵀ r(x) = 0, which is neither frozen's (residuals stay at x₀) nor free's (Jacobians
// move: Σ J(x)ᵀ r(x) = 0, the batch optimum of the same factors).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <vector>

#include "core/graph/between_factor.h"
#include "core/graph/linearized_factor.h"
#include "core/graph/prior_factor.h"
#include "datasets/synthetic/vio_window_stream.h"
#include "tests/smoother/fixed_lag_drivers.h"
#include "tests/support/numerical_jacobian.h"
#include "tests/support/random.h"

namespace canopy::test {
namespace {

bool sameBits(const JacobianFactor& a, const JacobianFactor& b) {
  return a.keys() == b.keys() && a.matrix().rows() == b.matrix().rows() &&
         a.matrix().cols() == b.matrix().cols() && (a.matrix().array() == b.matrix().array()).all();
}

// Two Pose3 keys, a Between factor with a full (correlated) noise model, values x and a
// first estimate of X(0) only.
struct BetweenCase {
  Values x;
  Values x_bar;  // X(0) only
  std::unique_ptr<BetweenFactor<Pose3>> factor;
};

BetweenCase makeBetweenCase(std::mt19937& rng) {
  BetweenCase c;
  const Pose3 a = Pose3().boxplus(randomVector<6>(rng, 1.0));
  const Pose3 b = a.boxplus(randomVector<6>(rng, 0.5));
  EXPECT_TRUE(c.x.insert(X(0), a).isOk());
  EXPECT_TRUE(c.x.insert(X(1), b).isOk());
  EXPECT_TRUE(c.x_bar.insert(X(0), a.boxplus(randomVector<6>(rng, 0.1))).isOk());
  Eigen::Matrix<double, 6, 6> L = Eigen::Matrix<double, 6, 6>::Identity() * 0.1;
  L(3, 0) = 0.02;
  L(5, 2) = -0.03;
  const Eigen::Matrix<double, 6, 6> cov = L * L.transpose();
  c.factor = std::make_unique<BetweenFactor<Pose3>>(
      X(0), X(1), a.inverse() * b.boxplus(randomVector<6>(rng, 0.05)),
      NoiseModel::fromCovariance(cov).value());
  return c;
}

// x with the first estimates in place of their keys.
Values mixed(const Values& x, const Values& x_bar) {
  Values m = x;
  for (const auto& [key, value] : x_bar) m.insertOrAssign(key, value);
  return m;
}

// FixedSizeFactor: A is the Jacobian at x̄ (numerically), b = -r at x, bit for bit the plain
// linearizations' at those points.
TEST(FejLinearization, FixedSizeFactorJacobiansAtTheFirstEstimateResidualAtTheCurrentValues) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    const BetweenCase c = makeBetweenCase(rng);
    const Values m = mixed(c.x, c.x_bar);
    JacobianFactor fej, at_x, at_mixed;
    ASSERT_TRUE(c.factor->linearizeFej(c.x, c.x_bar, &fej).isOk());
    ASSERT_TRUE(c.factor->linearize(c.x, &at_x).isOk());
    ASSERT_TRUE(c.factor->linearize(m, &at_mixed).isOk());
    EXPECT_TRUE((fej.A(0).array() == at_mixed.A(0).array()).all());
    EXPECT_TRUE((fej.A(1).array() == at_mixed.A(1).array()).all());
    EXPECT_TRUE((fej.b().array() == at_x.b().array()).all());
    EXPECT_GT((fej.A(0) - at_x.A(0)).cwiseAbs().maxCoeff(), 1e-3) << "the Jacobian did not move";
    // The whitened residual r = -b, differentiated numerically at x̄ for each key.
    for (int key = 0; key < 2; ++key) {
      const Eigen::MatrixXd J = numericalJacobian<Eigen::Matrix<double, 6, 1>>(
          [&](const Pose3& T) {
            Values v = m;
            v.insertOrAssign(X(key), T);
            JacobianFactor jf;
            EXPECT_TRUE(c.factor->linearize(v, &jf).isOk());
            return Eigen::Matrix<double, 6, 1>(-jf.b());
          },
          m.at<Pose3>(X(key)));
      EXPECT_TRUE(jacobianNear(fej.A(key), J, 1e-7)) << "key " << key;
    }
  }
}

// Where x̄ = x, or x̄ holds none of the factor's keys, FEJ is the plain linearization: for
// FixedSizeFactor, the generic default (MultiPoseFactor) and LinearizedFactor.
TEST(FejLinearization, EqualsThePlainLinearizationAtCoincidingPoints) {
  std::mt19937 rng(4);
  Values unrelated;
  ASSERT_TRUE(unrelated.insert(X(50), Pose3()).isOk());
  for (int trial = 0; trial < 5; ++trial) {
    const BetweenCase c = makeBetweenCase(rng);
    JacobianFactor plain, same, none;
    ASSERT_TRUE(c.factor->linearize(c.x, &plain).isOk());
    ASSERT_TRUE(c.factor->linearizeFej(c.x, c.x, &same).isOk());
    ASSERT_TRUE(c.factor->linearizeFej(c.x, unrelated, &none).isOk());
    EXPECT_TRUE(sameBits(plain, none));
    EXPECT_LT((plain.matrix() - same.matrix()).cwiseAbs().maxCoeff(),
              1e-12 * plain.matrix().cwiseAbs().maxCoeff());

    const MultiPoseFactor multi({X(0), X(1)}, {randomVector<3>(rng, 1.0)}, 0.05);
    ASSERT_TRUE(multi.linearize(c.x, &plain).isOk());
    ASSERT_TRUE(multi.linearizeFej(c.x, c.x, &same).isOk());
    ASSERT_TRUE(multi.linearizeFej(c.x, unrelated, &none).isOk());
    EXPECT_TRUE(sameBits(plain, same));
    EXPECT_TRUE(sameBits(plain, none));
    HessianFactor h, h_fej;
    ASSERT_TRUE(multi.linearizeHessian(c.x, &h).isOk());
    ASSERT_TRUE(multi.linearizeHessianFej(c.x, c.x, &h_fej).isOk());
    EXPECT_TRUE((h.augmentedInformation().array() == h_fej.augmentedInformation().array()).all());
    // The generic default away from x: J at x̄, b at x.
    JacobianFactor fej, at_mixed;
    ASSERT_TRUE(multi.linearizeFej(c.x, c.x_bar, &fej).isOk());
    ASSERT_TRUE(multi.linearize(mixed(c.x, c.x_bar), &at_mixed).isOk());
    const int n = fej.cols();
    EXPECT_TRUE((fej.matrix().leftCols(n).array() == at_mixed.matrix().leftCols(n).array()).all());
    EXPECT_TRUE((fej.b().array() == plain.b().array()).all());

    // A LinearizedFactor is already first order about its x₀: FEJ is its plain
    // linearization at any x̄.
    auto lin = LinearizedFactor::fromJacobian(plain, c.x).value();
    Values moved = c.x;
    ASSERT_TRUE(moved.boxplusInPlace(X(1), randomVector<6>(rng, 0.1).data()).isOk());
    ASSERT_TRUE(lin->linearize(moved, &plain).isOk());
    ASSERT_TRUE(lin->linearizeFej(moved, c.x_bar, &fej).isOk());
    EXPECT_TRUE(sameBits(plain, fej));
  }
}

// A linear Gaussian chain with cross factors, relinearized at every update (the marginal
// keys move under kFree and kFej): marginalization is exact, so every policy gives the
// full-history batch answer in the window after every update (SmootherTwin::check).
TEST(FixedLagFej, LinearGaussianProblemGivesTheBatchAnswerUnderEveryPolicy) {
  for (MarginalLinearization policy : {MarginalLinearization::kFree,
                                       MarginalLinearization::kFrozen,
                                       MarginalLinearization::kFej}) {
    SCOPED_TRACE(toString(policy));
    runChain(3, 30, 6, Factorization::kCholesky, true, 11, [&](FixedLagSmootherOptions* o) {
      o->marginal_linearization = policy;
      o->isam2.relinearize_threshold = 0.0;
      o->isam2.relinearize_skip = 1;
    });
  }
}

// Σ over the live factors of Aᵀb at `values` (the negative gradient of the quadratic model),
// with first-estimate Jacobians when `first_estimates` is given; its norm.
double gradientNorm(const FixedLagSmoother& s, const Values& values,
                    const Values* first_estimates) {
  std::map<Key, Eigen::VectorXd> g;
  const FactorGraph& graph = s.factors();
  for (FactorSlot slot = 0; slot < graph.numSlots(); ++slot) {
    const NonlinearFactor* f = graph.at(slot);
    if (f == nullptr) continue;
    JacobianFactor jf;
    const Status st = first_estimates != nullptr ? f->linearizeFej(values, *first_estimates, &jf)
                                                 : f->linearize(values, &jf);
    EXPECT_TRUE(st.isOk()) << st.toString();
    for (int i = 0; i < static_cast<int>(jf.keys().size()); ++i) {
      const Eigen::VectorXd gi = jf.A(i).transpose() * jf.b();
      auto [it, inserted] = g.try_emplace(jf.keys()[i], gi);
      if (!inserted) it->second += gi;
    }
  }
  double sq = 0.0;
  for (const auto& [key, gi] : g) sq += gi.squaredNorm();
  return std::sqrt(sq);
}

// The pose chain of FixedLagCases.MarginalKeysKeepTheirLinearizationPoint with a window of
// one pose: C (no timestamp, initialized up to 0.8 rad / 0.8 m off) is linked to every pose,
// so every marginal touches it, and the first marginal (at the second update) takes it after
// one Gauss-Newton step from that start: a poor first estimate. Each policy's smoother gets
// the same inputs, then converges (updates without new factors, relinearizing every key that
// moves).
struct ChainRun {
  Values estimate;
  double plain_gradient = 0.0;
  double fej_gradient = 0.0;  // kFej only
  int first_estimates = 0;
};

ChainRun runPoseChain(MarginalLinearization policy) {
  FixedLagSmootherOptions o;
  o.lag_ns = 50 * kMs;  // poses 100 ms apart: each update marginalizes the previous one
  o.marginal_linearization = policy;
  o.isam2.relinearize_threshold = 1e-9;
  o.isam2.relinearize_skip = 1;
  FixedLagSmoother s(o);
  std::mt19937 rng(7);
  const NoiseModel odo = NoiseModel::isotropic(6, 0.05).value();
  const Key C('c', 0);
  Pose3 truth;
  for (int k = 0; k < 12; ++k) {
    FactorGraph g;
    Values v;
    Pose3::Tangent step;
    step << 0.1, 0.0, 0.05, 1.0, 0.0, 0.0;
    const Pose3 next = truth.boxplus(step);
    if (k == 0) {
      g.emplace<PriorFactor<Pose3>>(X(0), truth, NoiseModel::isotropic(6, 1e-3).value());
      g.emplace<PriorFactor<Pose3>>(C, Pose3(), NoiseModel::isotropic(6, 1.0).value());
      EXPECT_TRUE(v.insert(C, Pose3().boxplus(randomVector<6>(rng, 0.8))).isOk());
    } else {
      g.emplace<BetweenFactor<Pose3>>(X(k - 1), X(k), truth.inverse() * next, odo);
      truth = next;
    }
    g.emplace<BetweenFactor<Pose3>>(C, X(k), truth.boxplus(randomVector<6>(rng, 0.05)), odo);
    EXPECT_TRUE(v.insert(X(k), truth.boxplus(randomVector<6>(rng, 0.2))).isOk());
    const FixedLagResult r = s.update(std::move(g), v, {{X(k), k * 100 * kMs}});
    EXPECT_TRUE(r.status.isOk()) << r.status.toString();
  }
  for (int it = 0; it < 30; ++it) {
    const FixedLagResult r = s.update(FactorGraph(), Values(), {});
    EXPECT_TRUE(r.status.isOk()) << r.status.toString();
  }
  ChainRun run;
  run.estimate = s.calculateEstimate();
  run.plain_gradient = gradientNorm(s, run.estimate, nullptr);
  if (policy == MarginalLinearization::kFej) {
    run.fej_gradient = gradientNorm(s, run.estimate, &s.firstEstimates());
  }
  run.first_estimates = static_cast<int>(s.firstEstimates().size());
  return run;
}

double distance(const Values& a, const Values& b) {
  double sq = 0.0;
  for (const auto& [key, value] : a) {
    Eigen::Matrix<double, 6, 1> d;
    EXPECT_TRUE(boxminus(value, *b.findValue(key), d.data()));
    sq += d.squaredNorm();
  }
  return std::sqrt(sq);
}

TEST(FixedLagFej, NonlinearFejKeepsJacobiansAndMovesResiduals) {
  const ChainRun free_run = runPoseChain(MarginalLinearization::kFree);
  const ChainRun frozen = runPoseChain(MarginalLinearization::kFrozen);
  const ChainRun fej = runPoseChain(MarginalLinearization::kFej);
  std::printf(
      "{\"test\": \"fej_pose_chain\", \"free_plain_gradient\": %.3e, \"fej_plain_gradient\": "
      "%.3e, \"fej_fej_gradient\": %.3e, \"fej_minus_free\": %.3e, \"fej_minus_frozen\": "
      "%.3e, \"first_estimates\": %d}\n",
      free_run.plain_gradient, fej.plain_gradient, fej.fej_gradient,
      distance(fej.estimate, free_run.estimate), distance(fej.estimate, frozen.estimate),
      fej.first_estimates);
  ASSERT_EQ(free_run.estimate.size(), fej.estimate.size());
  ASSERT_EQ(frozen.estimate.size(), fej.estimate.size());
  EXPECT_GT(fej.first_estimates, 0);
  EXPECT_EQ(free_run.first_estimates, 0);
  // Free converges to the optimum of the factors it holds (plain gradient zero); FEJ to the
  // zero of its first-estimate gradient, where the plain one is not zero.
  // (Measured: 2e-7 and 4e-7 after the 30 converging updates, against 12 for the plain
  // gradient at FEJ's estimate.)
  EXPECT_LT(free_run.plain_gradient, 1e-5);
  EXPECT_LT(fej.fej_gradient, 1e-5);
  EXPECT_GT(fej.plain_gradient, 1e3 * fej.fej_gradient);
  // Hence three different estimates (measured: FEJ 0.29 from free, 0.08 from frozen, over the
  // tangent norm of the window and C).
  EXPECT_GT(distance(fej.estimate, free_run.estimate), 1e-2);
  EXPECT_GT(distance(fej.estimate, frozen.estimate), 1e-2);
}

}  // namespace
}  // namespace canopy::test
