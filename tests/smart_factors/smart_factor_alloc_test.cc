// Re-linearizing a smart factor (Hessian and Jacobian modes, with re-triangulation) must not
// touch the heap once its output factor has the right shape (STYLE.md §5). This executable
// links the allocation counter (tests/support/allocation_counter.h): every operator new is
// counted, Eigen's and the standard library's alike; skipped under the sanitizers.
#include <gtest/gtest.h>

#include <random>

#include "smart_factors/smart_stereo_factor.h"
#include "tests/smart_factors/scene.h"
#include "tests/support/allocation_counter.h"

namespace canopy {
namespace {

void checkNoAllocation(SmartStereoParams::Linearization mode) {
  std::mt19937 rng(31);
  const test::Scene s = test::makeScene(rng, 10, 0.5, {3});
  SmartStereoParams params;
  params.linearization = mode;
  params.triangulation.retriangulation_threshold = 0.0;  // re-triangulate every time
  const auto factor = SmartStereoFactor::create(test::observationsOf(s), s.camera, params).value();
  const Values a = test::poseValues(rng, s, 0.01);
  const Values b = test::poseValues(rng, s, 0.01);
  HessianFactor h;
  JacobianFactor j;
  const bool hessian = mode == SmartStereoParams::Linearization::kHessian;
  ASSERT_TRUE((hessian ? factor->linearizeHessian(a, &h) : factor->linearize(a, &j)).isOk());
  double e = 0.0;
  const long long before = test::operatorNewCalls();
  for (int it = 0; it < 10; ++it) {
    const Values& v = it % 2 == 0 ? b : a;
    const Status st = hessian ? factor->linearizeHessian(v, &h) : factor->linearize(v, &j);
    const Status se = factor->error(v, &e);
    if (!st.isOk() || !se.isOk()) break;
  }
  const long long after = test::operatorNewCalls();
  EXPECT_EQ(after - before, 0);
  EXPECT_EQ(factor->state(), SmartStereoFactor::State::kValid);
}

TEST(SmartStereoFactorAllocation, HessianRelinearizationDoesNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  checkNoAllocation(SmartStereoParams::Linearization::kHessian);
}

TEST(SmartStereoFactorAllocation, JacobianRelinearizationDoesNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  checkNoAllocation(SmartStereoParams::Linearization::kJacobian);
}

TEST(SmartStereoFactorAllocation, SchurRelinearizationDoesNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  // The factored form Isam2 asks for under Cholesky: the same SchurFactor relinearized in
  // place at alternating points, re-triangulating each time.
  std::mt19937 rng(37);
  const test::Scene s = test::makeScene(rng, 12, 0.5, {2});
  SmartStereoParams params;
  params.triangulation.retriangulation_threshold = 0.0;
  const auto factor = SmartStereoFactor::create(test::observationsOf(s), s.camera, params).value();
  ASSERT_TRUE(factor->hasSchurForm());
  const Values a = test::poseValues(rng, s, 0.01);
  const Values b = test::poseValues(rng, s, 0.01);
  SchurFactor sf;
  ASSERT_TRUE(factor->linearizeSchur(a, &sf).isOk());
  const long long before = test::operatorNewCalls();
  for (int it = 0; it < 10; ++it) {
    if (!factor->linearizeSchur(it % 2 == 0 ? b : a, &sf).isOk()) break;
  }
  EXPECT_EQ(test::operatorNewCalls() - before, 0);
  EXPECT_EQ(factor->state(), SmartStereoFactor::State::kValid);
}

// A SchurFactor's storage only grows: shaped once for its largest key set, it takes any
// smaller one and back without the heap (Isam2's linearization buffers circulate between
// factors of different sizes, and a smart factor gains a view per keyframe).
TEST(SmartStereoFactorAllocation, SchurFactorKeepsItsStorageAcrossShapes) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  auto keysOf = [](int n) {
    std::vector<Key> keys;
    for (int i = 0; i < n; ++i) keys.push_back(X(i));
    return keys;
  };
  const std::vector<Key> k8 = keysOf(8), k5 = keysOf(5), k6 = keysOf(6);
  const std::vector<int> d8(8, 6), d5(5, 6), d6(6, 6);
  SchurFactor sf;
  sf.reset(k8, d8);
  const long long before = test::operatorNewCalls();
  sf.reset(k5, d5);
  sf.setZero();
  sf.reset(k8, d8);
  sf.setZero();
  sf.reset(k6, d6);
  EXPECT_EQ(test::operatorNewCalls() - before, 0);
  EXPECT_EQ(sf.cols(), 36);
  EXPECT_EQ(sf.U().rows(), 37);
}

// A track seen once more per keyframe: the factor extended in place (within the views
// reserved at creation) and relinearized into a SchurFactor that has held as many views
// allocates nothing, the re-triangulation included.
TEST(SmartStereoFactorAllocation, InPlaceExtensionDoesNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  std::mt19937 rng(41);
  const test::Scene s = test::makeScene(rng, 8, 0.5);
  const std::vector<StereoObservation> all = test::observationsOf(s);
  SmartStereoParams params;
  params.view_capacity = 8;
  const Values a = test::poseValues(rng, s, 0.01);
  SchurFactor sf;
  // sf has held 8 views (as an Isam2 buffer that has served longer tracks).
  ASSERT_TRUE(SmartStereoFactor::create(all, s.camera, params).value()->linearizeSchur(a, &sf).isOk());
  const auto factor = SmartStereoFactor::create({all.begin(), all.begin() + 3}, s.camera, params).value();
  ASSERT_TRUE(factor->linearizeSchur(a, &sf).isOk());
  const long long before = test::operatorNewCalls();
  for (std::size_t i = 3; i < all.size(); ++i) {
    if (!factor->addObservation(all[i]).isOk() || !factor->linearizeSchur(a, &sf).isOk()) break;
    if (i == 5) {
      factor->undoAddObservation();  // a failed update: taken back and extended again
      if (!factor->addObservation(all[i]).isOk()) break;
    }
  }
  EXPECT_EQ(test::operatorNewCalls() - before, 0);
  EXPECT_EQ(factor->numViews(), 8);
  EXPECT_EQ(factor->state(), SmartStereoFactor::State::kValid);
}

// A new track's factor from the pool (a factor the solver deleted, SmartStereoFactor::recycle)
// allocates nothing when the pooled one held as many views: create() re-initializes it in
// place, and its first linearization into a SchurFactor that has held as many views does not
// allocate either.
TEST(SmartStereoFactorAllocation, FactorFromThePoolDoesNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  std::mt19937 rng(43);
  const test::Scene s = test::makeScene(rng, 6, 0.5);
  const std::vector<StereoObservation> all = test::observationsOf(s);
  SmartStereoParams params;
  params.view_capacity = 8;
  const Values a = test::poseValues(rng, s, 0.01);
  SchurFactor sf;
  auto used = SmartStereoFactor::create(all, s.camera, params).value();
  ASSERT_TRUE(used->linearizeSchur(a, &sf).isOk());
  SmartStereoFactor::recycle(std::move(used));
  const std::vector<StereoObservation> four(all.begin(), all.begin() + 4);
  const long long before = test::operatorNewCalls();
  Expected<std::unique_ptr<SmartStereoFactor>> f = SmartStereoFactor::create(four, s.camera, params);
  const bool linearized = f.isOk() && (*f)->linearizeSchur(a, &sf).isOk();
  const long long allocations = test::operatorNewCalls() - before;
  ASSERT_TRUE(linearized);
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ((*f)->numViews(), 4);
}

// The counter itself works (so the tests above can fail).
TEST(SmartStereoFactorAllocation, CounterSeesAllocations) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  const long long before = test::operatorNewCalls();
  HessianFactor h;
  h.reset({X(0), X(1)}, {6, 6});
  EXPECT_GT(test::operatorNewCalls() - before, 0);
}

}  // namespace
}  // namespace canopy
