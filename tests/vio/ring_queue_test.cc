// RingQueue (vio/backend/ring_queue.h), the back end's frame and output queues: the order of
// std::deque under any pushes and pops, elements that are what was pushed (a reused slot
// leaks nothing of its earlier element), and no allocation once the ring and its slots'
// storage have been as large.
#include "vio/backend/ring_queue.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <deque>
#include <vector>

#include "tests/support/allocation_counter.h"

namespace canopy::vio {
namespace {

struct Item {
  std::int64_t id = 0;
  std::vector<int> values;
};

TEST(RingQueue, KeepsTheOrderAndTheElementsOfADeque) {
  RingQueue<Item> queue;
  std::deque<Item> reference;
  std::uint64_t rng = 99;
  auto next = [&rng] {
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<int>(rng >> 33);
  };
  Item out;
  std::int64_t id = 0;
  for (int i = 0; i < 5000; ++i) {
    // More pushes than pops in the first half (the ring grows), fewer in the second.
    const bool push = reference.empty() || next() % 100 < (i < 2500 ? 60 : 40);
    if (push) {
      Item item{id++, std::vector<int>(static_cast<std::size_t>(next() % 7), next() % 1000)};
      queue.push(item);
      reference.push_back(item);
    } else {
      ASSERT_EQ(queue.front().id, reference.front().id);
      queue.popFront(&out);
      EXPECT_EQ(out.id, reference.front().id);
      EXPECT_EQ(out.values, reference.front().values) << "element " << out.id;
      reference.pop_front();
    }
    ASSERT_EQ(queue.size(), reference.size());
    ASSERT_EQ(queue.empty(), reference.empty());
  }
  queue.clear();
  EXPECT_TRUE(queue.empty());
}

TEST(RingQueue, SteadyPushesAndPopsDoNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  RingQueue<Item> queue;
  Item item{0, std::vector<int>(20, 1)};
  Item out;
  auto round = [&] {  // three in, three out
    for (int i = 0; i < 3; ++i) queue.push(item);
    for (int i = 0; i < 3; ++i) queue.popFront(&out);
  };
  round();
  round();  // every slot and `out` have held 20 values
  canopy::test::beginSpan();
  for (int i = 0; i < 100; ++i) round();
  canopy::test::endSpan();
  EXPECT_EQ(canopy::test::span().operator_new_calls, 0);
  EXPECT_EQ(out.values, item.values);
  // A larger element than the slots have held allocates: the counter sees it.
  item.values.assign(1000, 2);
  canopy::test::beginSpan();
  queue.push(item);
  canopy::test::endSpan();
  EXPECT_GE(canopy::test::span().operator_new_calls, 1);
}

}  // namespace
}  // namespace canopy::vio
