// NodePool (core/graph/node_pool.h) bounded, as the back end's track map uses it. A reused
// entry equals a new one (no state leaks between tracks), keeps its storage, the map holds
// what a plain map would after the same operations, no insert allocates once the pool is
// warm, and the pool keeps no more than its capacity.
#include "core/graph/node_pool.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <map>
#include <unordered_map>
#include <vector>

#include "tests/support/allocation_counter.h"

namespace canopy {
namespace {

// Shaped like Backend's Track: a vector to keep and plain members to reset.
struct Entry {
  std::vector<int> items;
  int count = 0;
  bool flag = false;
  static void reset(Entry* e) {
    std::vector<int> items = std::move(e->items);
    *e = Entry();
    items.clear();
    e->items = std::move(items);
  }
};
using EntryMap = std::unordered_map<std::int64_t, Entry>;

TEST(NodePool, AReusedEntryEqualsANewOneAndKeepsItsStorage) {
  EntryMap map;
  NodePool<EntryMap> pool(4);
  Entry& a = pool.findOrInsert(&map, 1, &Entry::reset);
  a.items.assign({1, 2, 3, 4, 5, 6, 7, 8});
  a.count = 9;
  a.flag = true;
  const int* storage = a.items.data();
  const std::size_t capacity = a.items.capacity();
  EXPECT_EQ(pool.erase(&map, 1), 1u);
  EXPECT_EQ(pool.size(), 1u);
  EXPECT_TRUE(map.empty());
  Entry& b = pool.findOrInsert(&map, 2, &Entry::reset);  // the node of 1, reset
  EXPECT_EQ(pool.size(), 0u);
  EXPECT_TRUE(b.items.empty());
  EXPECT_EQ(b.count, 0);
  EXPECT_FALSE(b.flag);
  EXPECT_EQ(b.items.data(), storage);
  EXPECT_EQ(b.items.capacity(), capacity);
  ASSERT_EQ(map.size(), 1u);
  EXPECT_EQ(map.count(2), 1u);
  EXPECT_EQ(&map.at(2), &b);
  // An existing key is found, not reset.
  b.count = 3;
  EXPECT_EQ(pool.findOrInsert(&map, 2, &Entry::reset).count, 3);
  EXPECT_EQ(pool.erase(&map, 7), 0u);  // no such key
}

TEST(NodePool, TheMapHoldsWhatAPlainMapWouldAfterTheSameOperations) {
  std::unordered_map<std::int64_t, std::int64_t> map;
  std::map<std::int64_t, std::int64_t> reference;
  NodePool<std::unordered_map<std::int64_t, std::int64_t>> pool(8);
  std::uint64_t rng = 12345;
  auto next = [&rng] {
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<std::int64_t>(rng >> 33);
  };
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t key = next() % 40;
    switch (next() % 3) {
      case 0:
        pool.tryEmplace(&map, key).first->second = i;
        reference[key] = i;
        break;
      case 1:
        EXPECT_EQ(pool.erase(&map, key), reference.erase(key));
        break;
      default:
        // Erase by iterator, the way the back end ends its tracks: every odd value.
        for (auto it = map.begin(); it != map.end();) {
          it = it->second % 2 != 0 ? (reference.erase(it->first), pool.erase(&map, it)) : ++it;
        }
        break;
    }
    ASSERT_EQ(map.size(), reference.size());
    for (const auto& [k, v] : reference) ASSERT_EQ(map.at(k), v) << "key " << k << " step " << i;
    ASSERT_LE(pool.size(), 8u);
  }
  pool.clear(&map);
  EXPECT_TRUE(map.empty());
  EXPECT_EQ(pool.size(), 8u);  // the capacity, the other nodes freed
}

TEST(NodePool, InsertsAfterErasesDoNotAllocate) {
  CANOPY_SKIP_WITHOUT_ALLOCATION_COUNTER();
  EntryMap map;
  map.reserve(64);  // buckets for every key below: no rehash
  NodePool<EntryMap> pool(16);
  std::int64_t id = 0;
  for (; id < 16; ++id) pool.findOrInsert(&map, id, &Entry::reset).items.reserve(4);
  // A steady state: each round ends the 4 oldest entries and starts 4 new ones.
  canopy::test::beginSpan();
  for (int round = 0; round < 100; ++round) {
    for (std::int64_t old = id - 16; old < id - 12; ++old) ASSERT_EQ(pool.erase(&map, old), 1u);
    for (int n = 0; n < 4; ++n, ++id) {
      Entry& e = pool.findOrInsert(&map, id, &Entry::reset);
      e.items.assign({1, 2, 3, 4});
    }
  }
  canopy::test::endSpan();
  EXPECT_EQ(map.size(), 16u);
  EXPECT_EQ(canopy::test::span().operator_new_calls, 0);
  // Without the pool the same rounds allocate: the counter sees them.
  canopy::test::beginSpan();
  for (int n = 0; n < 4; ++n, ++id) map[id].items.assign({1, 2, 3, 4});
  canopy::test::endSpan();
  EXPECT_GE(canopy::test::span().operator_new_calls, 8);
}

}  // namespace
}  // namespace canopy
