// FactorGraph: stable slots, removal, reuse of the lowest empty slot, sizes, and the total
// error with a status that names the failing slot.
#include "core/graph/factor_graph.h"

#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/common/check.h"
#include "core/graph/between_factor.h"
#include "core/graph/prior_factor.h"
#include "core/graph/vector_factors.h"
#include "tests/support/random.h"

namespace canopy {
namespace {

std::unique_ptr<NonlinearFactor> prior(Key k, double value = 0.0) {
  return std::make_unique<PriorFactor<Eigen::Vector3d>>(k, Eigen::Vector3d::Constant(value),
                                                        NoiseModel::unit(3));
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(FactorGraph, EmptyGraph) {
  const FactorGraph graph;
  EXPECT_TRUE(graph.empty());
  EXPECT_EQ(graph.size(), 0u);
  EXPECT_EQ(graph.numSlots(), 0u);
  EXPECT_EQ(graph.at(0), nullptr);
  double total = -1.0;
  ASSERT_TRUE(graph.error(Values(), &total).isOk());
  EXPECT_EQ(total, 0.0);
}

// clear() leaves a graph like a new one (slots from 0 again, reuse on) whatever its state:
// factors removed, reuse off.
TEST(FactorGraph, ClearIsANewGraph) {
  FactorGraph graph;
  for (int i = 0; i < 4; ++i) graph.add(prior(Key('x', i)));
  ASSERT_TRUE(graph.remove(1).isOk());
  graph.setReuseSlots(false);
  ASSERT_TRUE(graph.remove(2).isOk());
  graph.clear();
  EXPECT_TRUE(graph.empty());
  EXPECT_EQ(graph.size(), 0u);
  EXPECT_EQ(graph.numSlots(), 0u);
  EXPECT_EQ(graph.at(0), nullptr);
  EXPECT_EQ(graph.add(prior(Key('y', 0))), 0u);
  EXPECT_EQ(graph.add(prior(Key('y', 1))), 1u);
  ASSERT_TRUE(graph.remove(0).isOk());
  EXPECT_EQ(graph.add(prior(Key('y', 2))), 0u);  // reuse is on again
  EXPECT_EQ(graph.size(), 2u);
}

TEST(FactorGraph, AddGivesConsecutiveStableSlots) {
  FactorGraph graph;
  std::vector<const NonlinearFactor*> raw;
  for (int i = 0; i < 5; ++i) {
    auto f = prior(V(i));
    raw.push_back(f.get());
    EXPECT_EQ(graph.add(std::move(f)), static_cast<FactorSlot>(i));
  }
  EXPECT_EQ(graph.size(), 5u);
  EXPECT_EQ(graph.numSlots(), 5u);
  EXPECT_FALSE(graph.empty());
  for (int i = 0; i < 5; ++i) EXPECT_EQ(graph.at(i), raw[i]);
  EXPECT_EQ(graph.at(5), nullptr);
  EXPECT_EQ(graph.at(1000), nullptr);
  // Removing one factor leaves every other slot where it was.
  ASSERT_TRUE(graph.remove(2).isOk());
  for (int i : {0, 1, 3, 4}) EXPECT_EQ(graph.at(i), raw[i]);
}

TEST(FactorGraph, RemoveFreesTheSlot) {
  FactorGraph graph;
  for (int i = 0; i < 3; ++i) (void)graph.add(prior(V(i)));
  const NonlinearFactor* middle = graph.at(1);
  std::unique_ptr<NonlinearFactor> removed;
  ASSERT_TRUE(graph.remove(1, &removed).isOk());
  EXPECT_EQ(removed.get(), middle);  // ownership handed back
  EXPECT_EQ(removed->keys(), std::vector<Key>{V(1)});
  EXPECT_EQ(graph.at(1), nullptr);
  EXPECT_EQ(graph.size(), 2u);
  EXPECT_EQ(graph.numSlots(), 3u);
  // Without the out-parameter the factor is destroyed.
  ASSERT_TRUE(graph.remove(0).isOk());
  EXPECT_EQ(graph.size(), 1u);
  EXPECT_EQ(graph.numSlots(), 3u);
}

TEST(FactorGraph, RemovingAnEmptySlotIsNotFound) {
  FactorGraph graph;
  (void)graph.add(prior(V(0)));
  (void)graph.add(prior(V(1)));
  ASSERT_TRUE(graph.remove(1).isOk());
  const Status twice = graph.remove(1);
  EXPECT_EQ(twice.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(twice.message(), "1")) << twice.message();
  const Status out_of_range = graph.remove(7);
  EXPECT_EQ(out_of_range.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(out_of_range.message(), "7")) << out_of_range.message();
  std::unique_ptr<NonlinearFactor> removed;
  EXPECT_EQ(graph.remove(1, &removed).code(), StatusCode::kNotFound);
  EXPECT_EQ(removed, nullptr);
  EXPECT_EQ(graph.size(), 1u);  // a failed removal changes nothing
  EXPECT_NE(graph.at(0), nullptr);
}

TEST(FactorGraph, AddReusesLowestFreeSlot) {
  FactorGraph graph;
  for (int i = 0; i < 6; ++i) (void)graph.add(prior(V(i)));
  ASSERT_TRUE(graph.remove(4).isOk());
  ASSERT_TRUE(graph.remove(1).isOk());
  ASSERT_TRUE(graph.remove(3).isOk());
  EXPECT_EQ(graph.size(), 3u);
  EXPECT_EQ(graph.add(prior(X(10))), 1u);
  EXPECT_EQ(graph.add(prior(X(11))), 3u);
  EXPECT_EQ(graph.add(prior(X(12))), 4u);
  EXPECT_EQ(graph.add(prior(X(13))), 6u);  // no free slot: a new one
  EXPECT_EQ(graph.numSlots(), 7u);
  EXPECT_EQ(graph.size(), 7u);
  EXPECT_EQ(graph.at(3)->keys(), std::vector<Key>{X(11)});
}

TEST(FactorGraph, SlotReuseMatchesReferenceModel) {
  // A long random sequence of adds and removes against a plain model of the slots: memory
  // (numSlots) stays bounded by the largest number of live factors.
  std::mt19937 rng(7);
  FactorGraph graph;
  std::set<FactorSlot> live, free_slots;
  std::size_t num_slots = 0, max_live = 0;
  for (int step = 0; step < 2000; ++step) {
    const bool add = live.empty() || test::uniform01(rng) < 0.55 || live.size() < 3;
    if (add) {
      FactorSlot expected = num_slots;
      if (!free_slots.empty()) {
        expected = *free_slots.begin();
        free_slots.erase(free_slots.begin());
      } else {
        ++num_slots;
      }
      ASSERT_EQ(graph.add(prior(V(step))), expected) << "step " << step;
      live.insert(expected);
    } else {
      auto it = live.begin();
      std::advance(it, static_cast<long>(rng() % live.size()));
      const FactorSlot slot = *it;
      ASSERT_TRUE(graph.remove(slot).isOk()) << "step " << step;
      live.erase(it);
      free_slots.insert(slot);
    }
    max_live = std::max(max_live, live.size());
    ASSERT_EQ(graph.size(), live.size());
    ASSERT_EQ(graph.numSlots(), num_slots);
  }
  EXPECT_EQ(graph.numSlots(), max_live);
  for (FactorSlot s = 0; s < graph.numSlots(); ++s) EXPECT_EQ(graph.at(s) != nullptr, live.count(s) == 1);
}

TEST(FactorGraph, EmplaceConstructsInPlace) {
  FactorGraph graph;
  const FactorSlot s = graph.emplace<BetweenFactor<Pose3>>(X(0), X(1), Pose3(), NoiseModel::unit(6));
  EXPECT_EQ(s, 0u);
  ASSERT_NE(graph.at(s), nullptr);
  EXPECT_EQ(graph.at(s)->keys(), (std::vector<Key>{X(0), X(1)}));
  EXPECT_EQ(graph.emplace<VectorPriorFactor>(Key('w', 0), Eigen::VectorXd::Zero(2), NoiseModel::unit(2)),
            1u);
}

TEST(FactorGraph, ErrorIsSumOfFactorErrors) {
  std::mt19937 rng(7);
  Values values;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(values.insert(X(i), test::randomPose3(rng)).isOk());
    ASSERT_TRUE(values.insert(V(i), Eigen::Vector3d(test::randomVector<3>(rng))).isOk());
  }
  FactorGraph graph;
  double expected = 0.0;
  const auto add = [&](std::unique_ptr<NonlinearFactor> f) {
    double e = 0.0;
    ASSERT_TRUE(f->error(values, &e).isOk());
    expected += e;
    (void)graph.add(std::move(f));
  };
  add(std::make_unique<PriorFactor<Pose3>>(X(0), test::randomPose3(rng),
                                           NoiseModel::isotropic(6, 0.5).value()));
  for (int i = 0; i < 3; ++i) {
    add(std::make_unique<BetweenFactor<Pose3>>(X(i), X(i + 1), test::randomPose3(rng),
                                               NoiseModel::isotropic(6, 2.0).value()));
    add(std::make_unique<BetweenFactor<Eigen::Vector3d>>(V(i), V(i + 1), Eigen::Vector3d::Ones(),
                                                         NoiseModel::unit(3)));
  }
  add(std::make_unique<PriorFactor<Eigen::Vector3d>>(
      V(0), Eigen::Vector3d::Zero(),
      NoiseModel::unit(3).withRobustLoss(RobustLoss::huber(0.1)).value()));
  double total = -1.0;
  ASSERT_TRUE(graph.error(values, &total).isOk());
  EXPECT_NEAR(total, expected, 1e-12 * expected);
  EXPECT_GT(total, 0.0);

  // Removed factors no longer count.
  double removed_error = 0.0;
  ASSERT_TRUE(graph.at(2)->error(values, &removed_error).isOk());
  ASSERT_TRUE(graph.remove(2).isOk());
  ASSERT_TRUE(graph.error(values, &total).isOk());
  EXPECT_NEAR(total, expected - removed_error, 1e-12 * expected);
}

TEST(FactorGraph, ErrorStatusNamesTheSlot) {
  Values values;
  ASSERT_TRUE(values.insert(V(0), Eigen::Vector3d(Eigen::Vector3d::Zero())).isOk());
  ASSERT_TRUE(values.insert(X(0), Rot3()).isOk());
  FactorGraph graph;
  (void)graph.add(prior(V(0)));
  (void)graph.add(prior(V(0)));
  (void)graph.add(prior(V(9)));  // slot 2: missing key
  double total = 0.0;
  const Status st = graph.error(values, &total);
  EXPECT_EQ(st.code(), StatusCode::kNotFound);
  EXPECT_TRUE(contains(st.message(), "slot 2")) << st.message();
  EXPECT_TRUE(contains(st.message(), "v9")) << st.message();

  ASSERT_TRUE(graph.remove(2).isOk());
  ASSERT_TRUE(graph.error(values, &total).isOk());
  (void)graph.add(std::make_unique<PriorFactor<Pose3>>(X(0), Pose3(), NoiseModel::unit(6)));  // slot 2 again
  const Status wrong = graph.error(values, &total);
  EXPECT_EQ(wrong.code(), StatusCode::kWrongType);
  EXPECT_TRUE(contains(wrong.message(), "slot 2")) << wrong.message();
}

TEST(FactorGraph, AddingNullFiresCheck) {
  CheckFailureHandler previous =
      setCheckFailureHandler([](const std::string& m) { throw std::runtime_error(m); });
  FactorGraph graph;
  EXPECT_THROW((void)graph.add(nullptr), std::runtime_error);
  EXPECT_EQ(graph.size(), 0u);
  setCheckFailureHandler(previous);
}

TEST(FactorGraph, MoveKeepsSlots) {
  FactorGraph graph;
  for (int i = 0; i < 4; ++i) (void)graph.add(prior(V(i)));
  ASSERT_TRUE(graph.remove(1).isOk());
  const NonlinearFactor* third = graph.at(2);
  FactorGraph moved(std::move(graph));
  EXPECT_EQ(moved.size(), 3u);
  EXPECT_EQ(moved.numSlots(), 4u);
  EXPECT_EQ(moved.at(2), third);
  EXPECT_EQ(moved.add(prior(V(9))), 1u);  // the free list moved too
  FactorGraph assigned;
  assigned = std::move(moved);
  EXPECT_EQ(assigned.size(), 4u);
  EXPECT_EQ(assigned.at(2), third);
}

}  // namespace
}  // namespace canopy
