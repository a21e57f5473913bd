// Piecewise-constant distributions: the density integrates to 1, sample() reports the density
// pdf() gives, the sampled histogram matches the cell probabilities (chi-square), cells of
// weight 0 are never drawn, and bad weights are rejected.
#include "speclink/render/distribution.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "speclink/core/rng.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

// The chi-square statistic of observed counts against expected ones (expected > 0 only) and its
// number of degrees of freedom.
struct ChiSquare {
  double stat = 0.0;
  int dof = -1;
  void add(double observed, double expected) {
    if (expected <= 0.0) {
      EXPECT_EQ(observed, 0.0);
      return;
    }
    stat += (observed - expected) * (observed - expected) / expected;
    ++dof;
  }
  // Wilson-Hilferty: the statistic's z-score under the hypothesis.
  double z() const {
    const double k = dof;
    return (std::cbrt(stat / k) - (1.0 - 2.0 / (9.0 * k))) / std::sqrt(2.0 / (9.0 * k));
  }
};

TEST(Distribution1D, DensityAndHistogram) {
  const std::vector<double> f = {0.0, 1.0, 3.0, 0.0, 0.5, 2.0, 0.0};
  const Distribution1D d(f);
  EXPECT_EQ(d.total(), 6.5);
  double integral = 0.0;
  constexpr int kSteps = 7000;
  for (int i = 0; i < kSteps; ++i) integral += d.pdf((i + 0.5) / kSteps) / kSteps;
  EXPECT_NEAR(integral, 1.0, 1e-12);
  EXPECT_EQ(d.pdf(-0.1), 0.0);
  EXPECT_EQ(d.pdf(1.0), 0.0);
  Rng rng(7);
  constexpr int kN = 200000;
  std::vector<double> counts(f.size(), 0.0);
  for (int i = 0; i < kN; ++i) {
    const Distribution1D::Sample s = d.sample(uniform2(rng).x);
    ASSERT_GE(s.x, 0.0);
    ASSERT_LT(s.x, 1.0);
    ASSERT_EQ(s.cell, std::size_t(s.x * 7.0));
    ASSERT_EQ(s.pdf, d.pdf(s.x));
    ++counts[s.cell];
  }
  ChiSquare chi;
  for (std::size_t i = 0; i < f.size(); ++i) chi.add(counts[i], kN * d.probability(i));
  EXPECT_LT(std::abs(chi.z()), 4.0) << chi.stat << " over " << chi.dof;
  // The ends of [0, 1) never reach a cell of weight 0.
  EXPECT_EQ(d.sample(0.0).cell, 1u);
  EXPECT_EQ(d.sample(std::nextafter(1.0, 0.0)).cell, 5u);
}

TEST(Distribution1D, RejectsBadWeights) {
  EXPECT_THROW(Distribution1D(std::vector<double>{}), std::invalid_argument);
  EXPECT_THROW(Distribution1D(std::vector<double>{1.0, -1.0}), std::invalid_argument);
  EXPECT_THROW(Distribution1D(std::vector<double>{1.0, NAN}), std::invalid_argument);
  EXPECT_THROW(Distribution1D(std::vector<double>{1.0, INFINITY}), std::invalid_argument);
  EXPECT_THROW(Distribution1D(std::vector<double>{1e308, 1e308}), std::invalid_argument);
  const Distribution1D zero(std::vector<double>{0.0, 0.0});
  EXPECT_EQ(zero.total(), 0.0);
  EXPECT_EQ(zero.pdf(0.3), 0.0);
}

TEST(Distribution2D, DensityIntegratesToOneAndMatchesTheHistogram) {
  constexpr std::size_t kW = 9, kH = 5;
  std::vector<double> f(kW * kH);
  Rng rng(3);
  for (double& v : f) v = uniform2(rng).x < 0.2 ? 0.0 : std::pow(uniform2(rng).x, 3.0);
  for (std::size_t x = 0; x < kW; ++x) f[2 * kW + x] = 0.0;  // an empty row
  f[4 * kW + 7] = 40.0;                                      // a bright cell
  const Distribution2D d(f, kW, kH);
  double integral = 0.0;
  constexpr int kSub = 8;
  for (std::size_t y = 0; y < kH * kSub; ++y)
    for (std::size_t x = 0; x < kW * kSub; ++x)
      integral +=
          d.pdf({(x + 0.5) / (kW * kSub), (y + 0.5) / (kH * kSub)}) / double(kW * kH * kSub * kSub);
  EXPECT_NEAR(integral, 1.0, 1e-12);
  constexpr int kN = 300000;
  std::vector<double> counts(kW * kH, 0.0);
  for (int i = 0; i < kN; ++i) {
    const std::optional<Distribution2D::Sample> s = d.sample(uniform2(rng));
    ASSERT_TRUE(s);
    ASSERT_NEAR(s->pdf, d.pdf(s->uv), 1e-12 * s->pdf);
    const std::size_t x = std::size_t(s->uv.x * kW), y = std::size_t(s->uv.y * kH);
    ++counts[y * kW + x];
  }
  ChiSquare chi;
  double p_sum = 0.0;
  for (std::size_t y = 0; y < kH; ++y)
    for (std::size_t x = 0; x < kW; ++x) {
      chi.add(counts[y * kW + x], kN * d.probability(x, y));
      p_sum += d.probability(x, y);
      EXPECT_NEAR(d.probability(x, y), f[y * kW + x] / d.total(), 1e-12);
    }
  EXPECT_NEAR(p_sum, 1.0, 1e-12);
  EXPECT_LT(std::abs(chi.z()), 4.0) << chi.stat << " over " << chi.dof;
}

TEST(Distribution2D, AllZeroSamplesNothing) {
  const Distribution2D d(std::vector<double>(6, 0.0), 3, 2);
  EXPECT_FALSE(d.sample({0.5, 0.5}));
  EXPECT_EQ(d.pdf({0.5, 0.5}), 0.0);
  EXPECT_THROW(Distribution2D(std::vector<double>(5, 1.0), 3, 2), std::invalid_argument);
}

}  // namespace
}  // namespace speclink
