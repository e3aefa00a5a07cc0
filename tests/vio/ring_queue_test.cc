// RingQueue (vio/backend/ring_queue.h), the back end's and Pipeline's queues: the order of
// std::deque under any pushes, pops and erases, elements that are what was pushed (a reused slot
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
    const int op = next() % 100;
    const bool push = reference.empty() || op < (i < 2500 ? 60 : 40);
    if (!push && op >= 90) {  // erase one from the middle, as Pipeline drops a frame
      const std::size_t at = static_cast<std::size_t>(next()) % reference.size();
      queue.erase(at);
      reference.erase(reference.begin() + static_cast<std::ptrdiff_t>(at));
    } else if (push) {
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
    for (std::size_t j = 0; j < reference.size(); ++j) {
      ASSERT_EQ(queue.at(j).id, reference[j].id) << "position " << j << " step " << i;
    }
  }
  queue.clear();
  EXPECT_TRUE(queue.empty());
}

// Pipeline's bounded use: the slots exist from construction, full() at the capacity, and
// pushes up to it never grow the ring.
TEST(RingQueue, ABoundedQueueKeepsItsCapacity) {
  RingQueue<Item> queue(3);
  EXPECT_EQ(queue.capacity(), 3u);
  EXPECT_TRUE(queue.empty());
  queue.forEachSlot([](Item& slot) { slot.values.reserve(8); });
  for (std::int64_t id = 0; id < 10; ++id) {
    if (queue.full()) queue.popFront();
    queue.pushSlot().id = id;
    EXPECT_EQ(queue.capacity(), 3u);
    EXPECT_GE(queue.at(queue.size() - 1).values.capacity(), 8u);
  }
  ASSERT_TRUE(queue.full());
  EXPECT_EQ(queue.front().id, 7);
  EXPECT_EQ(queue.at(2).id, 9);
  queue.push(Item{10, {}});  // beyond a full ring: it grows, the order stays
  EXPECT_EQ(queue.capacity(), 6u);
  for (std::int64_t id = 7; id <= 10; ++id) EXPECT_EQ(queue.at(id - 7).id, id);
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
