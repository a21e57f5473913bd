#include "speclink/cloud/reference_surface.h"

#include <gtest/gtest.h>

#include <random>

#include <glm/geometric.hpp>

namespace speclink {
namespace {

TEST(ReferenceSurface, ClosestPointRegions) {
  const glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  glm::dvec3 bary;
  const glm::dvec3 inside = closest_on_triangle({0.2, 0.2, 1}, a, b, c, &bary);
  EXPECT_NEAR(glm::length(inside - glm::dvec3(0.2, 0.2, 0)), 0.0, 1e-15);
  EXPECT_NEAR(bary.x, 0.6, 1e-15);
  EXPECT_NEAR(bary.y, 0.2, 1e-15);
  EXPECT_EQ(closest_on_triangle({-1, -1, 0}, a, b, c), a);  // vertex region
  EXPECT_NEAR(glm::length(closest_on_triangle({0.5, -2, 3}, a, b, c) - glm::dvec3(0.5, 0, 0)), 0,
              1e-15);                                            // edge ab
  const glm::dvec3 q = closest_on_triangle({1, 1, 0}, a, b, c);  // edge bc
  EXPECT_NEAR(q.x, 0.5, 1e-15);
  EXPECT_NEAR(q.y, 0.5, 1e-15);
}

// Brute force over all triangles agrees with the grid, within reach.
TEST(ReferenceSurface, GridMatchesBruteForce) {
  // A bumpy height-field mesh on [0,1]^2.
  const int n = 20;
  std::vector<glm::dvec3> v;
  std::vector<glm::uvec3> t;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      v.push_back(
          {i / double(n), j / double(n), 0.05 * std::sin(7.0 * i / n) * std::cos(5.0 * j / n)});
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const unsigned k = j * (n + 1) + i;
      t.push_back({k, k + 1, k + n + 2});
      t.push_back({k, k + n + 2, k + n + 1});
    }
  const ReferenceSurface surface(v, t, 0.1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 1.05), h(-0.08, 0.08);
  for (int s = 0; s < 500; ++s) {
    const glm::dvec3 p(u(rng), u(rng), h(rng));
    double best = 1e9;
    for (const glm::uvec3& tri : t)
      best = std::min(best, glm::length(p - closest_on_triangle(p, v[tri.x], v[tri.y], v[tri.z])));
    const auto c = surface.closest(p);
    if (best < 0.1) {
      ASSERT_TRUE(c.has_value());
      EXPECT_NEAR(c->distance, best, 1e-12);
      EXPECT_NEAR(glm::length(c->normal), 1.0, 1e-12);
      EXPECT_GT(std::abs(c->normal.z), 0.8);
    } else {
      EXPECT_FALSE(c.has_value());
      EXPECT_EQ(surface.distance(p), 0.1);
    }
  }
}

}  // namespace
}  // namespace speclink
