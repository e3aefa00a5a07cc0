// Isam2 on nonlinear pose graphs (Pose3, synthetic sphere; no data needed), fed one edge per
// update the way an online system would: the final best estimate must be within 1% of the
// batch Levenberg-Marquardt optimum's error, and with every threshold at zero each update
// must be exactly one batch Gauss-Newton step from the linearization point, with the tree
// holding the Hessian and gradient of the graph linearized there. The real-data variants
// (smallGrid3D, sphere2500) are in isam2_nonlinear_realdata_test.cc.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <map>

#include "datasets/synthetic/sphere_pose_graph.h"
#include "tests/isam2/linear_reference.h"
#include "tests/isam2/pose_graph_feed.h"

namespace canopy {
namespace {

using test::maxAbs;

SpherePoseGraph smallSphere() {
  SpherePoseGraphOptions o;
  o.rings = 6;
  o.poses_per_ring = 20;
  return makeSpherePoseGraph(o);
}

void expectNearBatchOptimum(const PoseGraph3d& pg, const Isam2& isam) {
  Values batch;
  const BatchSummary s = test::batchOptimum(pg, &batch);
  ASSERT_TRUE(s.status.isOk()) << s.status.toString();
  const FactorGraph graph = test::batchGraph(pg);
  const Values best = isam.calculateBestEstimate();
  ASSERT_EQ(best.size(), batch.size());
  const double e_isam = test::graphError(graph, best);
  const double e_batch = test::graphError(graph, batch);
  EXPECT_NEAR(e_batch, s.final_error, 1e-9 * s.final_error);
  EXPECT_LE(e_isam, 1.01 * e_batch) << "iSAM2 " << e_isam << ", batch LM " << e_batch << " (" << s.toString() << ")";
  std::cout << "  iSAM2 error " << e_isam << ", batch LM " << e_batch << ", initial "
            << test::graphError(graph, test::vertexValues(pg)) << "\n";
  EXPECT_EQ(isam.bayesTree().checkInvariants(), "");
  EXPECT_EQ(isam.factors().size(), graph.size());
}

TEST(Isam2Nonlinear, SyntheticSphereEdgeByEdgeReachesBatchOptimum) {
  const SpherePoseGraph sphere = smallSphere();
  Isam2 isam;
  ASSERT_TRUE(test::feedPoseGraph(sphere.graph, &isam, -1));
  expectNearBatchOptimum(sphere.graph, isam);
}

TEST(Isam2Nonlinear, SyntheticSphereEdgeByEdgeWithQrReachesBatchOptimum) {
  const SpherePoseGraph sphere = smallSphere();
  Isam2Options options;
  options.factorization = Factorization::kQr;
  Isam2 isam(options);
  ASSERT_TRUE(test::feedPoseGraph(sphere.graph, &isam, -1));
  expectNearBatchOptimum(sphere.graph, isam);
}

// One Gauss-Newton step from θ over every factor of `graph`, from dense normal equations
// assembled here; also returns the augmented Hessian [H | g] in `offsets` order.
struct DenseStep {
  std::map<Key, int> offsets;
  int n = 0;
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  Values stepped;
};

DenseStep denseGaussNewtonStep(const FactorGraph& graph, const Values& theta) {
  DenseStep out;
  std::vector<Key> keys;
  for (const auto& [key, value] : theta) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  for (Key k : keys) {
    out.offsets[k] = out.n;
    out.n += theta.dim(k);
  }
  out.H = Eigen::MatrixXd::Zero(out.n, out.n);
  out.g = Eigen::VectorXd::Zero(out.n);
  JacobianFactor jf;
  for (FactorSlot s = 0; s < graph.numSlots(); ++s) {
    const NonlinearFactor* f = graph.at(s);
    if (f == nullptr) continue;
    EXPECT_TRUE(f->linearize(theta, &jf).isOk());
    for (int a = 0; a < jf.numKeys(); ++a) {
      const int oa = out.offsets.at(jf.key(a));
      out.g.segment(oa, jf.dim(a)) += jf.A(a).transpose() * jf.b();
      for (int b = 0; b < jf.numKeys(); ++b) {
        out.H.block(oa, out.offsets.at(jf.key(b)), jf.dim(a), jf.dim(b)) += jf.A(a).transpose() * jf.A(b);
      }
    }
  }
  const Eigen::VectorXd delta = out.H.llt().solve(out.g);
  out.stepped = theta;
  for (Key k : keys) EXPECT_TRUE(out.stepped.boxplusInPlace(k, delta.data() + out.offsets.at(k)).isOk());
  return out;
}

double poseDistance(const Pose3& a, const Pose3& b) { return a.boxminus(b).cwiseAbs().maxCoeff(); }

TEST(Isam2Nonlinear, WithoutThresholdsEachUpdateIsOneGaussNewtonStep) {
  const SpherePoseGraph sphere = smallSphere();
  Isam2Options options;
  options.relinearize_threshold = 0.0;
  options.relinearize_skip = 1;
  options.wildfire_threshold = 0.0;
  Isam2 isam(options);
  int batch_compared = 0;
  bool ok = test::feedPoseGraph(sphere.graph, &isam, 40, [&](long update, const Isam2Result&) {
    SCOPED_TRACE("update " + std::to_string(update));
    const Values& theta = isam.linearizationPoint();
    const Values estimate = isam.calculateEstimate();
    // Independent: dense Gauss-Newton on the solver's own factors at θ.
    const DenseStep dense = denseGaussNewtonStep(isam.factors(), theta);
    double worst = 0.0;
    for (const auto& [key, value] : dense.stepped) {
      worst = std::max(worst, poseDistance(estimate.at<Pose3>(key), std::get<Pose3>(value)));
    }
    EXPECT_LT(worst, 1e-8) << "vs dense Gauss-Newton";
    // The tree holds H and g of the linearization at θ.
    const Eigen::MatrixXd W = test::treeAugmentedHessian(isam.bayesTree(), dense.offsets, dense.n);
    EXPECT_LT(maxAbs(W.topLeftCorner(dense.n, dense.n) - dense.H), 1e-9 * std::max(1.0, maxAbs(dense.H)));
    EXPECT_LT(maxAbs(W.col(dense.n).head(dense.n) - dense.g), 1e-9 * std::max(1.0, maxAbs(dense.g)));
    // The batch solver: one Gauss-Newton step from θ on the same factor graph.
    Values batch = theta;
    BatchOptions b;
    b.method = BatchOptions::Method::kGaussNewton;
    b.max_iterations = 1;
    b.relative_error_tol = 0.0;
    b.absolute_error_tol = 0.0;
    b.gradient_tol = 0.0;
    const BatchSummary s = optimizeBatch(isam.factors(), b, &batch);
    // Before the first loop closure the chain is consistent and its error is rounding
    // noise (~1e-20); there batch Gauss-Newton may call the step an increase and refuse it.
    const double error_at_theta = test::graphError(isam.factors(), theta);
    if (error_at_theta > 1e-10) {
      EXPECT_TRUE(s.status.isOk()) << s.status.toString();
    }
    if (s.status.isOk()) {
      ++batch_compared;
      double worst_batch = 0.0;
      for (const auto& [key, value] : batch) {
        worst_batch = std::max(worst_batch, poseDistance(estimate.at<Pose3>(key), std::get<Pose3>(value)));
      }
      EXPECT_LT(worst_batch, 1e-8) << "vs optimizeBatch: " << s.toString();
    }
  });
  ASSERT_TRUE(ok);
  EXPECT_GT(batch_compared, 20);
}

}  // namespace
}  // namespace canopy
