// Freezing: the frozen factor is the smart factor's linearization at x₀ (same quadratic
// there, a first-order model near it), and freezeBeforeMarginalization swaps exactly the
// smart factors that use a leaving key.
#include "smart_factors/freeze.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>
#include <random>
#include <unordered_map>
#include <vector>

#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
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
      for (int i = 0; i < smart->numViews(); ++i) x.boxplusInPlace(X(i), d.data() + 6 * i);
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

TEST(Freeze, KeysLeavingWindow) {
  const std::unordered_map<Key, std::int64_t> old = {{X(0), 0}, {X(1), 10}, {X(2), 20}};
  const std::unordered_map<Key, std::int64_t> fresh = {{X(3), 30}, {X(1), 25}};
  // newest 30, lag 15: cutoff 15, so x0 only (x1 was updated to 25).
  EXPECT_EQ(keysLeavingWindow(old, fresh, 15), std::vector<Key>({X(0)}));
  EXPECT_EQ(keysLeavingWindow(old, {}, 5), std::vector<Key>({X(0), X(1)}));
  EXPECT_TRUE(keysLeavingWindow({}, {}, 5).empty());
  EXPECT_TRUE(keysLeavingWindow(old, fresh, 100).empty());
}

TEST(Freeze, SwapsExactlyTheSmartFactorsOnLeavingKeys) {
  std::mt19937 rng(42);
  const test::Scene s = test::makeScene(rng, 6, 0.5);
  const Values values = test::poseValues(rng, s, 0.005);
  SmartStereoParams params;
  FactorGraph graph;
  const FactorSlot prior = graph.emplace<PriorFactor<Pose3>>(X(0), values.at<Pose3>(X(0)),
                                                             NoiseModel::isotropic(6, 0.1).value());
  const FactorSlot a = graph.add(makeFactor(s, params, 0, 3));  // x0 x1 x2
  const FactorSlot b = graph.add(makeFactor(s, params, 1, 4));  // x1 .. x4
  const FactorSlot c = graph.add(makeFactor(s, params, 3, 3));  // x3 x4 x5
  test::Scene mono = s;
  mono.measured[1][1] = std::numeric_limits<double>::quiet_NaN();
  const FactorSlot d = graph.add(makeFactor(mono, params, 1, 1));  // x1, one mono view
  const FactorSlot between = graph.emplace<BetweenFactor<Pose3>>(
      X(1), X(2), Pose3(), NoiseModel::isotropic(6, 1.0).value());

  FactorGraph new_factors;
  std::vector<FactorSlot> remove = {99};  // appended to, not replaced
  FreezeSummary summary;
  ASSERT_TRUE(
      freezeBeforeMarginalization(graph, {X(1)}, values, &new_factors, &remove, &summary).isOk());
  EXPECT_EQ(remove, std::vector<FactorSlot>({99, a, b, d}));
  EXPECT_EQ(summary.frozen_slots, std::vector<FactorSlot>({a, b}));
  EXPECT_EQ(summary.dropped_slots, std::vector<FactorSlot>({d}));
  ASSERT_EQ(new_factors.size(), 2u);
  EXPECT_EQ(new_factors.at(0)->keys(), graph.at(a)->keys());
  EXPECT_EQ(new_factors.at(1)->keys(), graph.at(b)->keys());
  EXPECT_NE(dynamic_cast<const LinearizedFactor*>(new_factors.at(0)), nullptr);
  (void)prior;
  (void)c;
  (void)between;

  // Nothing leaving: nothing to do.
  FactorGraph none;
  std::vector<FactorSlot> none_removed;
  ASSERT_TRUE(freezeBeforeMarginalization(graph, {X(9)}, values, &none, &none_removed).isOk());
  EXPECT_TRUE(none.empty());
  EXPECT_TRUE(none_removed.empty());
}

TEST(Freeze, MissingLinearizationPointIsAnErrorAndAppendsNothing) {
  std::mt19937 rng(43);
  const test::Scene s = test::makeScene(rng, 4, 0.5);
  Values values = test::poseValues(rng, s, 0.0);
  FactorGraph graph;
  graph.add(makeFactor(s, SmartStereoParams(), 0, 2));
  graph.add(makeFactor(s, SmartStereoParams(), 1, 3));
  values.erase(X(3));
  FactorGraph new_factors;
  std::vector<FactorSlot> remove;
  const Status st = freezeBeforeMarginalization(graph, {X(1)}, values, &new_factors, &remove);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_NE(st.message().find("slot 1"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("x3"), std::string::npos) << st.message();
  EXPECT_TRUE(new_factors.empty());
  EXPECT_TRUE(remove.empty());
}

}  // namespace
}  // namespace canopy
