// StereoProjectionFactor (the explicit-landmark observation that a back end's landmark
// continuity uses): its analytic Jacobians on the pose (right perturbation) and on the
// landmark against central differences of its whitened residual, stereo and mono, without
// and with a robust loss (reweighted by √w, as FixedSizeFactor does).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "core/linear/jacobian_factor.h"
#include "smart_factors/stereo_projection_factor.h"
#include "tests/smart_factors/scene.h"
#include "tests/support/numerical_jacobian.h"

namespace canopy {
namespace {

// The whitened, reweighted residual √w(‖R·r‖)·R·r at `values` (zero rows where mono).
Eigen::VectorXd whitened(const StereoProjectionFactor& f, const Values& values) {
  StereoProjectionFactor::Residual r;
  const bool ok = f.evaluate(values.at<Pose3>(f.keys()[0]),
                             values.at<Eigen::Vector3d>(f.keys()[1]), &r, nullptr, nullptr);
  EXPECT_TRUE(ok);
  const Eigen::VectorXd rw = f.noiseModel().sqrtInformation() * r;
  return rw;
}

void expectJacobiansMatch(const StereoProjectionFactor& f, const Values& values) {
  JacobianFactor jf;
  ASSERT_TRUE(f.linearize(values, &jf).isOk());
  const Eigen::VectorXd rw = whitened(f, values);
  const double scale = f.noiseModel().robustScale(rw.squaredNorm());
  EXPECT_TRUE(test::jacobianNear(jf.b(), -scale * rw, 1e-10));
  for (int i = 0; i < 2; ++i) {
    const Key key = f.keys()[i];
    const auto g = [&](const Eigen::VectorXd& d) -> Eigen::VectorXd {
      Values v = values;
      EXPECT_TRUE(v.boxplusInPlace(key, d.data()).isOk());
      return whitened(f, v);
    };
    const Eigen::MatrixXd num = test::numericalJacobianRidders<Eigen::VectorXd>(
        g, Eigen::VectorXd::Zero(values.dim(key)).eval(), 1e-3);
    EXPECT_TRUE(test::jacobianNear(jf.A(i), scale * num, 1e-7 * std::max(1.0, num.norm())))
        << key << "\nanalytic\n" << jf.A(i) << "\nnumerical\n" << scale * num;
  }
}

TEST(StereoProjectionFactor, JacobiansMatchNumerical) {
  std::mt19937 rng(61);
  const test::Scene scene = test::makeScene(rng, 5, 0.5, {2});
  for (const bool robust : {false, true}) {
    SCOPED_TRACE(robust ? "huber" : "gaussian");
    NoiseModel noise = NoiseModel::isotropic(3, 1.5).value();
    if (robust) noise = noise.withRobustLoss(RobustLoss::huber(0.5)).value();
    for (int i = 0; i < 5; ++i) {
      SCOPED_TRACE(i);
      const StereoProjectionFactor f(X(i), L(0), scene.measured[i], scene.camera, noise);
      Values values;
      ASSERT_TRUE(values.insert(X(i), scene.T_w_b[i].boxplus(test::randomVector<6>(rng, 0.01)))
                      .isOk());
      ASSERT_TRUE(values.insert(L(0), (scene.landmark + test::randomVector<3>(rng, 0.05)).eval())
                      .isOk());
      expectJacobiansMatch(f, values);
      if (i == 2) {
        // Mono: the u_right row is zero in the residual and in both Jacobians.
        JacobianFactor jf;
        ASSERT_TRUE(f.linearize(values, &jf).isOk());
        EXPECT_EQ(jf.b()[1], 0.0);
        EXPECT_EQ(jf.A(0).row(1).cwiseAbs().maxCoeff(), 0.0);
        EXPECT_EQ(jf.A(1).row(1).cwiseAbs().maxCoeff(), 0.0);
      }
    }
  }
}

}  // namespace
}  // namespace canopy
