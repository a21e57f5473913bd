#include "speclink/render/sampler.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace speclink {
namespace {

TEST(Sampler, PermuteIsABijectionForEveryLength) {
  for (std::uint32_t l = 1; l <= 300; ++l)
    for (std::uint32_t p : {0u, 1u, 0x9e3779b9u, 0xdeadbeefu}) {
      std::vector<int> seen(l, 0);
      for (std::uint32_t i = 0; i < l; ++i) {
        const std::uint32_t j = permute(i, l, p);
        ASSERT_LT(j, l);
        ++seen[j];
      }
      for (int c : seen) ASSERT_EQ(c, 1) << "l " << l << " p " << p;
    }
}

// Every pattern of n points: one point in each of n horizontal strata, and for n = m x rows
// (m = floor(sqrt n)) one in each cell of the m x rows grid and in each of n vertical strata.
TEST(Sampler, CmjPointsAreStratified) {
  for (std::uint32_t n = 1; n <= 130; ++n)
    for (std::uint32_t p = 0; p < 20; ++p) {
      const auto m = std::uint32_t(std::sqrt(double(n)));
      const std::uint32_t rows = (n + m - 1) / m;
      std::vector<int> horizontal(n, 0), vertical(n, 0);
      std::set<std::pair<std::uint32_t, std::uint32_t>> cells;
      for (std::uint32_t s = 0; s < n; ++s) {
        const glm::dvec2 u = cmj(s, n, p * 0x2545f491u + 7u);
        ASSERT_GE(u.x, 0.0);
        ASSERT_LT(u.x, 1.0);
        ASSERT_GE(u.y, 0.0);
        ASSERT_LT(u.y, 1.0);
        ++horizontal[std::size_t(u.y * n)];
        ++vertical[std::size_t(u.x * n)];
        cells.insert({std::uint32_t(u.x * m), std::uint32_t(u.y * rows)});
      }
      for (int c : horizontal) ASSERT_EQ(c, 1) << "n " << n;
      if (m * rows == n) {
        for (int c : vertical) ASSERT_EQ(c, 1) << "n " << n;
        ASSERT_EQ(cells.size(), n) << "n " << n;
      }
    }
}

// Over random patterns, any one sample is uniform on the square (what makes estimators that use
// it unbiased): 16 x 16 bins of 100,000 patterns, chi-square far below its 1e-6 tail (~360).
TEST(Sampler, OneSampleOverPatternsIsUniform) {
  for (std::uint32_t n : {1u, 5u, 16u, 64u})
    for (std::uint32_t s : {0u, n / 2, n - 1}) {
      std::vector<double> bins(256, 0.0);
      constexpr int kPatterns = 100000;
      for (int k = 0; k < kPatterns; ++k) {
        const PixelSample ps{s, n, std::uint64_t(k) * 0x9e3779b97f4a7c15ull + 3};
        const glm::dvec2 u = ps.point(2);
        bins[std::size_t(u.x * 16) * 16 + std::size_t(u.y * 16)] += 1.0;
      }
      const double expected = kPatterns / 256.0;
      double chi2 = 0.0;
      for (double b : bins) chi2 += (b - expected) * (b - expected) / expected;
      EXPECT_LT(chi2, 360.0) << "n " << n << " s " << s;
    }
}

// The point of the paper: the mean of a smooth function over a pattern's n points has a far
// smaller error than over n independent points (here f = x^2 + sin(3y), 16 points: about
// n^-1 against n^-1/2).
TEST(Sampler, StratifiedMeanBeatsIndependentPoints) {
  const double exact = 1.0 / 3.0 + (1.0 - std::cos(3.0)) / 3.0;
  auto f = [](const glm::dvec2& u) { return u.x * u.x + std::sin(3.0 * u.y); };
  double se_strat = 0.0, se_random = 0.0;
  constexpr int kPixels = 2000;
  constexpr std::uint32_t kN = 16;
  for (int k = 0; k < kPixels; ++k) {
    double strat = 0.0, random = 0.0;
    for (std::uint32_t s = 0; s < kN; ++s) {
      strat += f(PixelSample{s, kN, std::uint64_t(k)}.point(0));
      random += f(PixelSample{0, 1, std::uint64_t(k) * kN + s}.point(0));
    }
    se_strat += std::pow(strat / kN - exact, 2);
    se_random += std::pow(random / kN - exact, 2);
  }
  const double rms_strat = std::sqrt(se_strat / kPixels),
               rms_random = std::sqrt(se_random / kPixels);
  EXPECT_LT(rms_strat, 0.25 * rms_random) << rms_strat << " vs " << rms_random;
}

}  // namespace
}  // namespace speclink
