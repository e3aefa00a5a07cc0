// Freezing: the frozen factor is the smart factor's linearization at x₀ (same quadratic
// there, a first-order model near it).
#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>
#include <vector>

#include "smart_factors/smart_stereo_factor.h"
#include "tests/smart_factors/scene.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

std::unique_ptr<SmartStereoFactor> makeFactor(const test::Scene& s, const SmartStereoParams& p,
                                              int first = 0, int count = -1) {
  std::vector<StereoObservation> obs = test::observationsOf(s);
  if (count < 0) count = static_cast<int>(obs.size()) - first;
  obs = std::vector<StereoObservation>(obs.begin() + first, obs.begin() + first + count);
  return SmartStereoFactor::create(obs, s.camera, p).value();
}

TEST(Freeze, FrozenFactorIsTheLinearizationAtX0) {
  for (auto mode :
       {SmartStereoParams::Linearization::kHessian, SmartStereoParams::Linearization::kJacobian}) {
    std::mt19937 rng(41);
    const test::Scene s = test::makeScene(rng, 5, 0.5, {2});
    SmartStereoParams params;
    params.linearization = mode;
    const auto smart = makeFactor(s, params);
    const Values x0 = test::poseValues(rng, s, 0.005);
    auto frozen = smart->freeze(x0);
    ASSERT_TRUE(frozen.isOk()) << frozen.status().toString();
    const LinearizedFactor& f = *frozen.value();
    EXPECT_EQ(f.keys(), smart->keys());
    EXPECT_EQ(f.isHessian(), mode == SmartStereoParams::Linearization::kHessian);
    EXPECT_EQ(f.linearForm(), smart->linearForm());

    HessianFactor h_smart, h_frozen;
    ASSERT_TRUE(smart->linearizeHessian(x0, &h_smart).isOk());
    ASSERT_TRUE(f.linearizeHessian(x0, &h_frozen).isOk());
    const Eigen::MatrixXd& H = h_smart.augmentedInformation();
    EXPECT_LT((h_frozen.augmentedInformation() - H).cwiseAbs().maxCoeff(),
              1e-9 * H.cwiseAbs().maxCoeff());
    double e_smart = 0.0, e_frozen = 0.0;
    ASSERT_TRUE(smart->error(x0, &e_smart).isOk());
    ASSERT_TRUE(f.error(x0, &e_frozen).isOk());
    EXPECT_NEAR(e_frozen, e_smart, 1e-6 * std::max(1.0, e_smart));

    // Near x₀ the frozen error is the smart error up to second-order terms (the Gauss-Newton
    // model drops the residual curvature): a step 10 times shorter shrinks the difference
    // about 100 times (a first-order mismatch would give 10).
    const Eigen::VectorXd dir = test::randomVectorX(rng, 6 * smart->numViews(), 1.0);
    auto diff = [&](double t) {
      Values x = x0;
      const Eigen::VectorXd d = t * dir;
      for (int i = 0; i < smart->numViews(); ++i) EXPECT_TRUE(x.boxplusInPlace(X(i), d.data() + 6 * i).isOk());
      double a = 0.0, b = 0.0;
      EXPECT_TRUE(smart->error(x, &a).isOk());
      EXPECT_TRUE(f.error(x, &b).isOk());
      return std::abs(a - b);
    };
    const double d1 = diff(1e-3), d2 = diff(1e-4);
    EXPECT_GT(d1, 0.0);
    EXPECT_LT(d2, d1 / 30.0) << d1 << " " << d2;
  }
}

}  // namespace
}  // namespace canopy
