#include "speclink/cloud/error_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace speclink {
namespace {

TEST(ErrorMetrics, UnorientedAngle) {
  EXPECT_NEAR(unoriented_angle_deg({0, 0, 1}, {0, 0, -1}), 0.0, 1e-12);
  EXPECT_NEAR(unoriented_angle_deg({0, 0, 1}, {1, 0, 0}), 90.0, 1e-12);
  EXPECT_NEAR(unoriented_angle_deg({0, 0, 1}, {1, 0, 1}), 45.0, 1e-12);
  EXPECT_NEAR(unoriented_angle_deg({0, 0, 1}, {-1, 0, -1}), 45.0, 1e-12);
  // Tiny angles stay accurate (acos(1 - 5e-15) would not).
  const double t = 1e-7;
  EXPECT_NEAR(unoriented_angle_deg({0, 0, 1}, {std::sin(t), 0, std::cos(t)}),
              t * 180 / std::numbers::pi, 1e-18);
  EXPECT_EQ(unoriented_angle_deg({NAN, 0, 1}, {0, 0, 1}), 90.0);
}

TEST(ErrorMetrics, Stats) {
  std::vector<double> e;
  for (int i = 1; i <= 100; ++i) e.push_back(i);
  e.push_back(NAN);
  std::vector<std::uint8_t> valid(e.size(), 1);
  valid[0] = 0;  // drop the 1
  const ErrorStats s = error_stats(e, valid);
  EXPECT_EQ(s.count, 99u);
  EXPECT_EQ(s.invalid, 2u);
  EXPECT_EQ(s.max, 100.0);
  EXPECT_EQ(s.p95, 96.0);  // rank ceil(0.95 * 99) = 95 of 2..100
  EXPECT_NEAR(s.mean, 51.0, 1e-12);
  double sum2 = 0;
  for (int i = 2; i <= 100; ++i) sum2 += double(i) * i;
  EXPECT_NEAR(s.rms, std::sqrt(sum2 / 99), 1e-12);
  EXPECT_EQ(error_stats(std::vector<double>{}).count, 0u);
  EXPECT_THROW(error_stats(e, std::vector<std::uint8_t>(3, 1)), std::invalid_argument);
}

}  // namespace
}  // namespace speclink
