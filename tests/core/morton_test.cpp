#include "speclink/core/morton.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "speclink/core/parallel.h"

namespace speclink {
namespace {

TEST(Morton, SpreadInterleavesBits) {
  EXPECT_EQ(spread3(0b1), 0b1u);
  EXPECT_EQ(spread3(0b11), 0b1001u);
  EXPECT_EQ(spread3(0x1fffff), 0x1249249249249249ULL);
  EXPECT_EQ(spread3(1u << 21), 0u);  // only 21 bits are kept
}

TEST(Morton, OrderIsADeterministicPermutation) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  std::vector<glm::dvec3> p(20000);
  for (auto& x : p) x = {1e6 + u(rng), u(rng), u(rng)};
  p[5] = p[9];  // a duplicate: ties go by index
  std::vector<std::uint32_t> one, two;
  {
    const ThreadLimit limit(1);
    one = morton_order(p);
  }
  two = morton_order(p);
  EXPECT_EQ(one, two);
  std::vector<std::uint32_t> sorted = one;
  std::sort(sorted.begin(), sorted.end());
  for (std::uint32_t i = 0; i < sorted.size(); ++i) ASSERT_EQ(sorted[i], i);
  EXPECT_LT(std::find(one.begin(), one.end(), 5u), std::find(one.begin(), one.end(), 9u));
}

TEST(Morton, PointsOnALineComeInLineOrder) {
  std::vector<glm::dvec3> p;
  for (int i = 0; i < 100; ++i) p.push_back({double((i * 37) % 100), 0, 0});
  const auto order = morton_order(p);
  for (std::size_t i = 1; i < order.size(); ++i) EXPECT_LT(p[order[i - 1]].x, p[order[i]].x);
  EXPECT_TRUE(morton_order(std::vector<glm::dvec3>{}).empty());
  EXPECT_EQ(morton_order(std::vector<glm::dvec3>(3, glm::dvec3(1.0))),
            (std::vector<std::uint32_t>{0, 1, 2}));
}

}  // namespace
}  // namespace speclink
