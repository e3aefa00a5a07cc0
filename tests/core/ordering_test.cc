// COLAMD / CCOLAMD wrappers: valid permutations, constraint groups honoured on random graphs,
// and clear errors for bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "core/inference/ordering.h"

namespace canopy {
namespace {

std::vector<std::vector<int>> randomFactors(std::mt19937& rng, int n, int m) {
  std::uniform_int_distribution<int> var(0, n - 1);
  std::uniform_int_distribution<int> arity(1, 4);
  std::vector<std::vector<int>> factors(m);
  for (auto& f : factors) {
    const int k = arity(rng);
    for (int a = 0; a < k; ++a) f.push_back(var(rng));
    std::sort(f.begin(), f.end());
    f.erase(std::unique(f.begin(), f.end()), f.end());
  }
  return factors;
}

bool isPermutation(const std::vector<int>& order, int n) {
  std::vector<int> sorted = order;
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> iota(n);
  std::iota(iota.begin(), iota.end(), 0);
  return sorted == iota;
}

TEST(Ordering, ColamdReturnsPermutation) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 5 + trial * 7;
    const auto factors = randomFactors(rng, n, 2 * n);
    Expected<std::vector<int>> order = colamdOrdering(n, factors);
    ASSERT_TRUE(order.isOk()) << order.status().toString();
    EXPECT_TRUE(isPermutation(*order, n));
  }
}

TEST(Ordering, ColamdOnChainEliminatesLeavesFirstWithoutFill) {
  // A chain 0-1-2-...-9: a fill-reducing order starts at an end, never in the middle.
  std::vector<std::vector<int>> chain;
  for (int i = 0; i + 1 < 10; ++i) chain.push_back({i, i + 1});
  Expected<std::vector<int>> order = colamdOrdering(10, chain);
  ASSERT_TRUE(order.isOk());
  const int first = order->front();
  EXPECT_TRUE(first == 0 || first == 9) << "first eliminated " << first;
}

TEST(Ordering, CcolamdHonoursGroupsOnRandomGraphs) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 30; ++trial) {
    const int n = 4 + trial * 5;
    const int num_groups = 1 + trial % 4;
    const auto factors = randomFactors(rng, n, 3 * n);
    std::uniform_int_distribution<int> grp(0, num_groups - 1);
    std::vector<int> groups(n);
    for (int& g : groups) g = grp(rng);
    Expected<std::vector<int>> order = ccolamdOrdering(n, factors, groups);
    ASSERT_TRUE(order.isOk()) << order.status().toString();
    ASSERT_TRUE(isPermutation(*order, n));
    for (int k = 1; k < n; ++k) {
      EXPECT_LE(groups[(*order)[k - 1]], groups[(*order)[k]])
          << "trial " << trial << ": variable " << (*order)[k - 1] << " (group "
          << groups[(*order)[k - 1]] << ") eliminated before " << (*order)[k] << " (group "
          << groups[(*order)[k]] << ")";
    }
  }
}

TEST(Ordering, VariablesWithoutFactorsAreOrderedToo) {
  Expected<std::vector<int>> order = colamdOrdering(4, {{0, 1}});
  ASSERT_TRUE(order.isOk());
  EXPECT_TRUE(isPermutation(*order, 4));
}

TEST(Ordering, BadInputIsAStatus) {
  Expected<std::vector<int>> out_of_range = colamdOrdering(3, {{0, 5}});
  ASSERT_FALSE(out_of_range.isOk());
  EXPECT_EQ(out_of_range.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(out_of_range.status().message().find("variable 5"), std::string::npos);

  Expected<std::vector<int>> wrong_groups = ccolamdOrdering(3, {{0, 1}}, {0, 1});
  ASSERT_FALSE(wrong_groups.isOk());
  EXPECT_EQ(wrong_groups.status().code(), StatusCode::kInvalidArgument);

  Expected<std::vector<int>> bad_group = ccolamdOrdering(2, {{0, 1}}, {0, 7});
  ASSERT_FALSE(bad_group.isOk());
  EXPECT_EQ(bad_group.status().code(), StatusCode::kInvalidArgument);

  EXPECT_TRUE(colamdOrdering(0, {}).isOk());
}

}  // namespace
}  // namespace canopy
