#include "speclink/core/rounding.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "speclink/geometry/denormals.h"

namespace speclink {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kMax = std::numeric_limits<float>::max();
constexpr float kMin = std::numeric_limits<float>::min();          // smallest normal
constexpr float kTiny = std::numeric_limits<float>::denorm_min();  // smallest subnormal

// Doubles over the whole range: random bits (every exponent, both signs, subnormals), random
// magnitudes from 1e-46 to 1e39 (around float's range), exact floats and their neighbours in
// double, and the boundaries.
std::vector<double> samples() {
  std::mt19937_64 rng(7);
  std::vector<double> x;
  for (int i = 0; i < 100000; ++i) {
    const double v = std::bit_cast<double>(rng());
    if (std::isfinite(v)) x.push_back(v);
  }
  std::uniform_real_distribution<double> exponent(-46.0, 39.0);
  for (int i = 0; i < 100000; ++i) {
    const double v = std::pow(10.0, exponent(rng));
    x.push_back(i % 2 ? v : -v);
  }
  for (int i = 0; i < 20000; ++i) {
    const float f = std::bit_cast<float>(std::uint32_t(rng()));
    if (!std::isfinite(f)) continue;
    x.push_back(f);
    x.push_back(std::nextafter(double(f), 1e300));
    x.push_back(std::nextafter(double(f), -1e300));
  }
  for (double v : {0.0, -0.0, double(kMax), double(kMin), double(kTiny), 1e300, 1e-300,
                   double(kMax) * (1.0 + 0x1p-25), double(kMax) * (1.0 + 0x1p-23)}) {
    x.push_back(v);
    x.push_back(-v);
  }
  return x;
}

// The largest float <= x and the smallest float >= x, by definition: f itself is on the right
// side and the next float towards x is past it.
void expect_down(double x, float f) {
  ASSERT_LE(double(f), x) << x;
  ASSERT_GT(double(std::nextafter(f, kInf)), x) << x;
}
void expect_up(double x, float f) {
  ASSERT_GE(double(f), x) << x;
  ASSERT_LT(double(std::nextafter(f, -kInf)), x) << x;
}

TEST(Rounding, BracketsEveryDouble) {
  for (const double x : samples()) {
    expect_down(x, float_down(x));
    expect_up(x, float_up(x));
  }
}

TEST(Rounding, ExactFloatsAndInfinitiesStay) {
  std::mt19937 rng(8);
  for (int i = 0; i < 100000; ++i) {
    const float f = std::bit_cast<float>(std::uint32_t(rng()));
    if (std::isnan(f)) continue;
    ASSERT_EQ(std::bit_cast<std::uint32_t>(float_down(double(f))), std::bit_cast<std::uint32_t>(f));
    ASSERT_EQ(std::bit_cast<std::uint32_t>(float_up(double(f))), std::bit_cast<std::uint32_t>(f));
  }
  EXPECT_EQ(float_down(std::numeric_limits<double>::infinity()), kInf);
  EXPECT_EQ(float_up(-std::numeric_limits<double>::infinity()), -kInf);
  EXPECT_TRUE(std::isnan(float_down(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(float_up(std::numeric_limits<double>::quiet_NaN())));
}

TEST(Rounding, BeyondFloatRangeAndBelowIt) {
  // Past the largest float: down is the largest float, up is infinity (and mirrored).
  EXPECT_EQ(float_down(1e300), kMax);
  EXPECT_EQ(float_up(1e300), kInf);
  EXPECT_EQ(float_down(-1e300), -kInf);
  EXPECT_EQ(float_up(-1e300), -kMax);
  // Between 0 and the smallest subnormal.
  EXPECT_EQ(float_down(1e-300), 0.0f);
  EXPECT_EQ(float_up(1e-300), kTiny);
  EXPECT_EQ(float_down(-1e-300), -kTiny);
  EXPECT_EQ(float_up(-1e-300), 0.0f);
  // One ulp of float at 1 is 2^-23: 1 + 2^-30 lies strictly between 1 and the next float.
  EXPECT_EQ(float_down(1.0 + 0x1p-30), 1.0f);
  EXPECT_EQ(float_up(1.0 + 0x1p-30), 1.0f + 0x1p-23f);
}

// The traversal runs with flush-to-zero and denormals-are-zero (Embree's mode): there the
// bracket still holds wherever |x| >= the smallest normal float, and below it the result is
// within that of x.
TEST(Rounding, BracketsNormalFloatsUnderFlushToZero) {
  const std::vector<double> x = samples();
  std::vector<float> down(x.size()), up(x.size());
  {
    DenormalsZeroScope ftz;
    for (std::size_t i = 0; i < x.size(); ++i) {
      down[i] = float_down(x[i]);
      up[i] = float_up(x[i]);
    }
  }
  std::size_t checked = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (std::abs(x[i]) >= double(kMin)) {
      ++checked;
      expect_down(x[i], down[i]);
      expect_up(x[i], up[i]);
    } else {  // below: within the smallest normal float of x (a subnormal reads as 0 there)
      ASSERT_LE(std::abs(double(down[i]) - x[i]), double(kMin)) << x[i];
      ASSERT_LE(std::abs(double(up[i]) - x[i]), double(kMin)) << x[i];
    }
  }
  EXPECT_GT(checked, x.size() / 2);
}

}  // namespace
}  // namespace speclink
