// The batch solver against independent answers: dense least squares on linear Gaussian
// problems, ordering independence, Gauss-Newton vs Levenberg-Marquardt, robust losses, and
// a clear status (with the state left as it was) for every bad input.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <random>

#include "core/batch/batch_solver.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/graph/vector_factors.h"
#include "datasets/synthetic/sphere_pose_graph.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

NoiseModel randomGaussianNoise(std::mt19937& rng, int dim) {
  return NoiseModel::fromInformation(test::randomSpd(rng, dim)).value();
}

// A linear problem on vectors of sizes 1..4: priors on some, random between factors. Its
// solution is the dense weighted least-squares solution, computed here independently.
struct LinearProblem {
  FactorGraph graph;
  Values initial;
  std::vector<Key> keys;
  std::vector<int> offsets;
  Eigen::MatrixXd A;  // whitened, stacked
  Eigen::VectorXd b;
};

LinearProblem makeLinearProblem(std::mt19937& rng, int n) {
  LinearProblem p;
  std::uniform_int_distribution<int> size(1, 4);
  std::vector<int> sizes;
  p.offsets.push_back(0);
  for (int k = 0; k < n; ++k) {
    sizes.push_back(size(rng));
    p.keys.push_back(Key('q', k));
    p.offsets.push_back(p.offsets.back() + sizes.back());
    EXPECT_TRUE(p.initial.insert(p.keys.back(), test::randomVectorX(rng, sizes.back(), 10.0)).isOk());
  }
  std::vector<Eigen::MatrixXd> rows_A;
  std::vector<Eigen::VectorXd> rows_b;
  auto addRows = [&](const NoiseModel& noise, const std::vector<std::pair<int, Eigen::MatrixXd>>& blocks,
                     const Eigen::VectorXd& rhs) {
    Eigen::MatrixXd Arow = Eigen::MatrixXd::Zero(rhs.size(), p.offsets.back());
    for (const auto& [k, M] : blocks) Arow.block(0, p.offsets[k], M.rows(), M.cols()) = M;
    const Eigen::MatrixXd R = noise.sqrtInformation();
    rows_A.push_back(R * Arow);
    rows_b.push_back(R * rhs);
  };
  for (int k = 0; k < n; k += 3) {
    const int d = sizes[k];
    const Eigen::VectorXd prior = test::randomVectorX(rng, d, 3.0);
    const NoiseModel noise = randomGaussianNoise(rng, d);
    p.graph.emplace<VectorPriorFactor>(p.keys[k], prior, noise);
    addRows(noise, {{k, Eigen::MatrixXd::Identity(d, d)}}, prior);
  }
  std::uniform_int_distribution<int> var(0, n - 1);
  auto addBetween = [&](int a, int b) {
    if (a == b || sizes[a] != sizes[b]) return;
    const int d = sizes[a];
    const Eigen::VectorXd z = test::randomVectorX(rng, d, 2.0);
    const NoiseModel noise = randomGaussianNoise(rng, d);
    p.graph.emplace<VectorBetweenFactor>(p.keys[a], p.keys[b], z, noise);
    addRows(noise, {{a, -Eigen::MatrixXd::Identity(d, d)}, {b, Eigen::MatrixXd::Identity(d, d)}}, z);
  };
  for (int k = 0; k + 1 < n; ++k) {
    addBetween(k, k + 1);
    // Variables of different sizes get their own prior so that every one is determined.
    if (sizes[k] != sizes[k + 1] && (k + 1) % 3 != 0) {
      const int d = sizes[k + 1];
      const Eigen::VectorXd prior = test::randomVectorX(rng, d, 3.0);
      const NoiseModel noise = randomGaussianNoise(rng, d);
      p.graph.emplace<VectorPriorFactor>(p.keys[k + 1], prior, noise);
      addRows(noise, {{k + 1, Eigen::MatrixXd::Identity(d, d)}}, prior);
    }
  }
  for (int e = 0; e < n; ++e) addBetween(var(rng), var(rng));
  int rows = 0;
  for (const auto& r : rows_b) rows += static_cast<int>(r.size());
  p.A.resize(rows, p.offsets.back());
  p.b.resize(rows);
  int row = 0;
  for (std::size_t i = 0; i < rows_b.size(); ++i) {
    p.A.middleRows(row, rows_b[i].size()) = rows_A[i];
    p.b.segment(row, rows_b[i].size()) = rows_b[i];
    row += static_cast<int>(rows_b[i].size());
  }
  return p;
}

TEST(BatchSolver, LinearGaussianEqualsDenseLeastSquares) {
  std::mt19937 rng(7);
  for (auto method : {BatchOptions::Method::kGaussNewton, BatchOptions::Method::kLevenbergMarquardt}) {
    for (int trial = 0; trial < 5; ++trial) {
      LinearProblem p = makeLinearProblem(rng, 8 + 4 * trial);
      const Eigen::VectorXd x_dense = (p.A.transpose() * p.A).ldlt().solve(p.A.transpose() * p.b);
      const double error_dense = 0.5 * (p.A * x_dense - p.b).squaredNorm();
      Values values = p.initial;
      BatchOptions options;
      options.method = method;
      options.relative_error_tol = 1e-14;
      options.absolute_error_tol = 0.0;
      const BatchSummary s = optimizeBatch(p.graph, options, &values);
      ASSERT_TRUE(s.status.isOk()) << s.status.toString();
      for (std::size_t k = 0; k < p.keys.size(); ++k) {
        const Eigen::VectorXd& x = values.at<Eigen::VectorXd>(p.keys[k]);
        const Eigen::VectorXd expected = x_dense.segment(p.offsets[k], x.size());
        EXPECT_LT((x - expected).cwiseAbs().maxCoeff(), 1e-9) << p.keys[k] << " " << s.toString();
      }
      EXPECT_NEAR(s.final_error, error_dense, 1e-9 * (1.0 + error_dense));
      if (method == BatchOptions::Method::kGaussNewton) {
        // One Gauss-Newton step solves a linear problem exactly.
        EXPECT_NEAR(s.error_history.at(1), error_dense, 1e-9 * (1.0 + error_dense));
      }
    }
  }
}

// A small synthetic sphere (nonlinear, with loop closures).
struct PoseProblem {
  FactorGraph graph;
  Values initial;
  std::vector<Pose3> truth;
};

PoseProblem makePoseProblem(int rings, int per_ring) {
  SpherePoseGraphOptions o;
  o.rings = rings;
  o.poses_per_ring = per_ring;
  o.radius = 10.0;
  const SpherePoseGraph sphere = makeSpherePoseGraph(o);
  PoseProblem p;
  EXPECT_TRUE(buildPoseGraphProblem(sphere.graph, PoseGraphBuildOptions(), &p.graph, &p.initial).isOk());
  p.truth = sphere.truth;
  return p;
}

TEST(BatchSolver, ErrorDecreasesMonotonicallyAndConverges) {
  PoseProblem p = makePoseProblem(6, 20);
  Values values = p.initial;
  BatchOptions options;
  options.relative_error_tol = 1e-12;
  options.absolute_error_tol = 0.0;
  const BatchSummary s = optimizeBatch(p.graph, options, &values);
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  EXPECT_TRUE(s.converged()) << s.toString();
  for (std::size_t i = 1; i < s.error_history.size(); ++i) {
    // Non-increasing, to the floating-point resolution of the error (the solver's last step
    // may be one whose change is below it).
    EXPECT_LE(s.error_history[i], s.error_history[i - 1] * (1.0 + 1e-12)) << "iteration " << i;
  }
  EXPECT_LT(s.final_gradient_max, 1e-6 * std::max(1.0, s.initial_error));
  double check = 0.0;
  ASSERT_TRUE(p.graph.error(values, &check).isOk());
  EXPECT_NEAR(check, s.final_error, 1e-9 * s.final_error);
  // The solution is far better than the dead-reckoned start.
  double rmse = 0.0;
  for (std::size_t k = 0; k < p.truth.size(); ++k) {
    rmse += (values.at<Pose3>(X(k)).translation() - p.truth[k].translation()).squaredNorm();
  }
  EXPECT_LT(std::sqrt(rmse / p.truth.size()), 0.5);
}

TEST(BatchSolver, SolutionIsIndependentOfTheOrdering) {
  PoseProblem p = makePoseProblem(5, 12);
  BatchOptions options;
  options.relative_error_tol = 1e-14;
  options.absolute_error_tol = 0.0;
  Values colamd = p.initial;
  const BatchSummary s0 = optimizeBatch(p.graph, options, &colamd);
  ASSERT_TRUE(s0.status.isOk());

  std::vector<Key> keys;
  for (const auto& [key, value] : p.initial) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  std::mt19937 rng(7);
  for (int trial = 0; trial < 3; ++trial) {
    BatchOptions given = options;
    given.ordering = keys;
    if (trial == 1) std::reverse(given.ordering.begin(), given.ordering.end());
    if (trial == 2) std::shuffle(given.ordering.begin(), given.ordering.end(), rng);
    Values values = p.initial;
    const BatchSummary s = optimizeBatch(p.graph, given, &values);
    ASSERT_TRUE(s.status.isOk()) << s.status.toString();
    EXPECT_NEAR(s.final_error, s0.final_error, 1e-8 * s0.final_error);
    for (Key k : keys) {
      EXPECT_TRUE(values.at<Pose3>(k).isApprox(colamd.at<Pose3>(k), 1e-6)) << k << " trial " << trial;
    }
  }
}

TEST(BatchSolver, GaussNewtonAndLevenbergMarquardtAgree) {
  PoseProblem p = makePoseProblem(4, 10);
  // Start Gauss-Newton near the solution so that it converges without damping.
  Values lm = p.initial;
  BatchOptions options;
  options.relative_error_tol = 1e-14;
  options.absolute_error_tol = 0.0;
  ASSERT_TRUE(optimizeBatch(p.graph, options, &lm).status.isOk());
  Values gn;
  std::mt19937 rng(7);
  for (const auto& [key, value] : lm) {
    gn.insertOrAssign(key, std::get<Pose3>(value).boxplus(test::randomTangent<6>(rng, 0.01)));
  }
  options.method = BatchOptions::Method::kGaussNewton;
  const BatchSummary s = optimizeBatch(p.graph, options, &gn);
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  for (const auto& [key, value] : lm) {
    EXPECT_TRUE(gn.at<Pose3>(key).isApprox(std::get<Pose3>(value), 1e-7)) << key;
  }
}

TEST(BatchSolver, SymbolicAnalysisOncePerSolve) {
  // Noisy enough that Levenberg-Marquardt rejects a step and retries it with more damping:
  // every iteration and every retry reuses the one symbolic factorization.
  SpherePoseGraphOptions o;
  o.rings = 6;
  o.poses_per_ring = 20;
  o.radius = 10.0;
  o.sigma_rotation = 0.2;
  o.sigma_translation = 0.5;
  FactorGraph graph;
  Values values;
  ASSERT_TRUE(
      buildPoseGraphProblem(makeSpherePoseGraph(o).graph, PoseGraphBuildOptions(), &graph, &values)
          .isOk());
  // The default (GTSAM's) rules take near Gauss-Newton steps, one of which overshoots here.
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  EXPECT_TRUE(s.converged()) << s.toString();
  EXPECT_GT(s.iterations, 1);
  EXPECT_GT(s.linear_solves, s.iterations) << "no step was rejected: the retry path is untested";
  EXPECT_EQ(s.symbolic_analyses, 1);
}

TEST(BatchSolver, DampingRulesReachTheSameOptimum) {
  // GTSAM's rules (D = I, λ·/÷10, ρ > 1e-3) and Marquardt-Nielsen (D = diag(H), gain-ratio
  // update, any decrease accepted) are two paths to the same minimum.
  PoseProblem p = makePoseProblem(6, 20);
  BatchOptions gtsam;
  gtsam.relative_error_tol = 1e-14;
  gtsam.absolute_error_tol = 0.0;
  BatchOptions nielsen = gtsam;
  gtsam.diagonal_damping = false;
  gtsam.lambda_update = BatchOptions::LambdaUpdate::kFixedFactor;
  gtsam.min_model_fidelity = 1e-3;
  nielsen.diagonal_damping = true;
  nielsen.lambda_update = BatchOptions::LambdaUpdate::kNielsen;
  nielsen.min_model_fidelity = 0.0;
  Values a = p.initial, b = p.initial;
  const BatchSummary sa = optimizeBatch(p.graph, gtsam, &a);
  const BatchSummary sb = optimizeBatch(p.graph, nielsen, &b);
  ASSERT_TRUE(sa.status.isOk() && sb.status.isOk()) << sa.toString() << " / " << sb.toString();
  EXPECT_NEAR(sa.final_error, sb.final_error, 1e-9 * sb.final_error);
  for (const auto& [key, value] : a) {
    EXPECT_TRUE(b.at<Pose3>(key).isApprox(std::get<Pose3>(value), 1e-6)) << key;
  }
}

TEST(BatchSolver, UnusableDampingOptionsAreAStatus) {
  PoseProblem p = makePoseProblem(3, 8);
  BatchOptions zero;
  zero.lambda_initial = 0.0;  // λ could never grow after a rejected step
  BatchOptions factor;
  factor.lambda_update = BatchOptions::LambdaUpdate::kFixedFactor;
  factor.lambda_factor = 1.0;
  for (const BatchOptions& o : {zero, factor}) {
    Values values = p.initial;
    const BatchSummary s = optimizeBatch(p.graph, o, &values);
    EXPECT_EQ(s.status.code(), StatusCode::kInvalidArgument) << s.status.toString();
  }
  // Gauss-Newton does not use them.
  zero.method = BatchOptions::Method::kGaussNewton;
  Values values = p.initial;
  EXPECT_TRUE(optimizeBatch(p.graph, zero, &values).status.isOk());
}

TEST(BatchSolver, RobustLossResistsOutliers) {
  // Ten noisy measurements of a 3-vector, three of them gross outliers.
  std::mt19937 rng(7);
  const Eigen::Vector3d truth(1.0, -2.0, 0.5);
  FactorGraph plain, robust;
  const NoiseModel unit = NoiseModel::isotropic(3, 0.1).value();
  const NoiseModel huber = unit.withRobustLoss(RobustLoss::huber(1.345)).value();
  for (int i = 0; i < 10; ++i) {
    Eigen::Vector3d z = truth + 0.1 * test::randomVector<3>(rng);
    if (i % 4 == 0) z += Eigen::Vector3d(5.0, 5.0, -5.0);
    plain.emplace<PriorFactor<Eigen::Vector3d>>(Key('p', 0), z, unit);
    robust.emplace<PriorFactor<Eigen::Vector3d>>(Key('p', 0), z, huber);
  }
  Values v_plain, v_robust;
  ASSERT_TRUE(v_plain.insert(Key('p', 0), Eigen::Vector3d::Zero().eval()).isOk());
  ASSERT_TRUE(v_robust.insert(Key('p', 0), Eigen::Vector3d::Zero().eval()).isOk());
  ASSERT_TRUE(optimizeBatch(plain, BatchOptions(), &v_plain).status.isOk());
  BatchOptions options;
  options.max_iterations = 200;
  ASSERT_TRUE(optimizeBatch(robust, options, &v_robust).status.isOk());
  const double err_plain = (v_plain.at<Eigen::Vector3d>(Key('p', 0)) - truth).norm();
  const double err_robust = (v_robust.at<Eigen::Vector3d>(Key('p', 0)) - truth).norm();
  EXPECT_GT(err_plain, 2.0);
  EXPECT_LT(err_robust, 0.3);
}

// ---- bad input: a clear status, and the values as they were -----------------------------

bool sameValues(const Values& a, const Values& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [key, value] : a) {
    const Value* other = b.findValue(key);
    if (other == nullptr || other->index() != value.index()) return false;
    if (const Pose3* p = std::get_if<Pose3>(&value)) {
      if (!p->isApprox(std::get<Pose3>(*other), 0.0)) return false;
    }
  }
  return true;
}

TEST(BatchSolver, EmptyGraphIsAStatus) {
  FactorGraph graph;
  Values values;
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  EXPECT_EQ(s.status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.status.message().find("empty"), std::string::npos);
  EXPECT_EQ(s.termination, BatchTermination::kFailure);
}

TEST(BatchSolver, FactorOnKeyWithoutValueIsAStatus) {
  FactorGraph graph;
  graph.emplace<PriorFactor<Pose3>>(X(0), Pose3(), NoiseModel::unit(6));
  graph.emplace<BetweenFactor<Pose3>>(X(0), X(7), Pose3(), NoiseModel::unit(6));
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  const Values before = values;
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  EXPECT_EQ(s.status.code(), StatusCode::kNotFound);
  EXPECT_NE(s.status.message().find("x7"), std::string::npos) << s.status.message();
  EXPECT_NE(s.status.message().find("slot 1"), std::string::npos) << s.status.message();
  EXPECT_TRUE(sameValues(values, before));
}

TEST(BatchSolver, WrongValueTypeIsAStatus) {
  FactorGraph graph;
  graph.emplace<PriorFactor<Pose3>>(X(0), Pose3(), NoiseModel::unit(6));
  Values values;
  ASSERT_TRUE(values.insert(X(0), Rot3()).isOk());
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  EXPECT_EQ(s.status.code(), StatusCode::kWrongType);
  EXPECT_NE(s.status.message().find("x0"), std::string::npos);
}

TEST(BatchSolver, NanMeasurementIsAStatus) {
  FactorGraph graph;
  graph.emplace<PriorFactor<Pose3>>(X(0), Pose3(), NoiseModel::unit(6));
  const Pose3 bad(Rot3(), Eigen::Vector3d(std::nan(""), 0.0, 0.0));
  graph.emplace<BetweenFactor<Pose3>>(X(0), X(1), bad, NoiseModel::unit(6));
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  const Values before = values;
  const BatchSummary s = optimizeBatch(graph, BatchOptions(), &values);
  EXPECT_EQ(s.status.code(), StatusCode::kNonFinite) << s.status.toString();
  EXPECT_NE(s.status.message().find("slot 1"), std::string::npos) << s.status.message();
  EXPECT_TRUE(sameValues(values, before));
}

TEST(BatchSolver, NonPositiveDefiniteInformationIsAStatus) {
  Eigen::MatrixXd info = Eigen::MatrixXd::Identity(6, 6);
  info(2, 2) = -1.0;
  const Expected<NoiseModel> noise = NoiseModel::fromInformation(info);
  ASSERT_FALSE(noise.isOk());
  EXPECT_EQ(noise.status().code(), StatusCode::kNotPositiveDefinite);
}

TEST(BatchSolver, UnconstrainedGaugeIsAStatusForGaussNewton) {
  // Between factors only: the solution is defined up to a global transform, H is singular.
  FactorGraph graph;
  graph.emplace<BetweenFactor<Pose3>>(X(0), X(1), Pose3(), NoiseModel::unit(6));
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  BatchOptions options;
  options.method = BatchOptions::Method::kGaussNewton;
  // Perturb so that the gradient is not zero and a solve is attempted.
  const Pose3::Tangent kick = Pose3::Tangent::Constant(0.1);
  EXPECT_TRUE(values.boxplusInPlace(X(1), kick.data()).isOk());
  const Values before = values;
  const BatchSummary s = optimizeBatch(graph, options, &values);
  EXPECT_EQ(s.status.code(), StatusCode::kNotPositiveDefinite) << s.status.toString();
  EXPECT_NE(s.status.message().find("variable x"), std::string::npos) << s.status.message();
  EXPECT_TRUE(sameValues(values, before));
  // Levenberg-Marquardt's damping handles the gauge freedom and brings the error to zero.
  const BatchSummary lm = optimizeBatch(graph, BatchOptions(), &values);
  ASSERT_TRUE(lm.status.isOk()) << lm.status.toString();
  EXPECT_LT(lm.final_error, 1e-8);
}

TEST(BatchSolver, BadGivenOrderingIsAStatus) {
  FactorGraph graph;
  graph.emplace<BetweenFactor<Pose3>>(X(0), X(1), Pose3(), NoiseModel::unit(6));
  Values values;
  ASSERT_TRUE(values.insert(X(0), Pose3()).isOk());
  ASSERT_TRUE(values.insert(X(1), Pose3()).isOk());
  BatchOptions options;
  options.ordering = {X(0)};
  EXPECT_EQ(optimizeBatch(graph, options, &values).status.code(), StatusCode::kInvalidArgument);
  options.ordering = {X(0), X(0)};
  EXPECT_EQ(optimizeBatch(graph, options, &values).status.code(), StatusCode::kInvalidArgument);
  options.ordering = {X(0), X(5)};
  EXPECT_EQ(optimizeBatch(graph, options, &values).status.code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace canopy
