// tessellate / point_on / sample_points (geometry/tessellate.h) on every analytic shape, under a
// non-trivial transform: vertices on the surface with its exact normals, triangles wound about
// them and none degenerate, areas converging to the analytic ones, closed meshes closed, and
// point samples uniform by area.
#include "speclink/geometry/tessellate.h"

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/geometry/scene.h"

namespace speclink {
namespace {

using test::Rng;
constexpr double kPi = std::numbers::pi;

struct Case {
  const char* name;
  AnalyticShape shape;
  double area;  // of the world shape
};

// Similarity maps (rotation, scale, offset), under which area-uniform stays area-uniform.
std::vector<Case> cases() {
  const glm::dvec3 axis = glm::normalize(glm::dvec3(1.0, -2.0, 0.5));
  return {
      {"sphere", AnalyticShape::sphere({0.5, -1.0, 2.0}, 1.5), 4.0 * kPi * 1.5 * 1.5},
      {"quad", AnalyticShape::quad({1, 2, 3}, {2, 0, 1}, {0, 1.5, 0}),
       glm::length(glm::cross(glm::dvec3(2, 0, 1), glm::dvec3(0, 1.5, 0)))},
      {"disk", AnalyticShape::disk({-1, 0, 1}, axis, 0.75), kPi * 0.75 * 0.75},
      {"cylinder", AnalyticShape::cylinder({0, 1, 0}, axis, 0.5, 2.0), 2.0 * kPi * 0.5 * 4.0},
  };
}

// The point in the shape's canonical local frame.
glm::dvec3 local(const AnalyticShape& s, const glm::dvec3& p) {
  return glm::inverse(s.linear()) * (p - s.offset());
}

// Whether a local point lies on the canonical shape (docs in analytic.h), to rounding.
bool on_shape(AnalyticShape::Kind kind, const glm::dvec3& y) {
  constexpr double kEps = 1e-12;
  switch (kind) {
    case AnalyticShape::Kind::kSphere:
      return std::abs(glm::length(y) - 1.0) < kEps;
    case AnalyticShape::Kind::kQuad:
      return std::abs(y.z) < kEps && std::abs(y.x) <= 1 + kEps && std::abs(y.y) <= 1 + kEps;
    case AnalyticShape::Kind::kDisk:
      return std::abs(y.z) < kEps && y.x * y.x + y.y * y.y <= 1 + kEps;
    case AnalyticShape::Kind::kCylinder:
      return std::abs(std::hypot(y.x, y.y) - 1.0) < kEps && std::abs(y.z) <= 1 + kEps;
  }
  return false;
}

// The world normal at local point y: A^-T grad f(y), normalized (f as in analytic.h).
glm::dvec3 expected_normal(const AnalyticShape& s, const glm::dvec3& y) {
  glm::dvec3 grad(0.0, 0.0, 1.0);  // quad, disk
  if (s.kind() == AnalyticShape::Kind::kSphere) grad = y;
  if (s.kind() == AnalyticShape::Kind::kCylinder) grad = {y.x, y.y, 0.0};
  return glm::normalize(glm::transpose(glm::inverse(s.linear())) * grad);
}

double mesh_area(const TriangleMesh& m) {
  double a = 0.0;
  for (const glm::uvec3& t : m.triangles)
    a += 0.5 * glm::length(glm::cross(m.positions[t.y] - m.positions[t.x],
                                      m.positions[t.z] - m.positions[t.x]));
  return a;
}

TEST(Tessellate, VerticesOnTheSurfaceWithExactNormalsWoundAboutThem) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const TriangleMesh m = tessellate(c.shape, 24);
    ASSERT_NO_THROW(m.check());
    ASSERT_EQ(m.normals.size(), m.positions.size());
    ASSERT_FALSE(m.triangles.empty());
    for (std::size_t i = 0; i < m.positions.size(); ++i) {
      const glm::dvec3 y = local(c.shape, m.positions[i]);
      ASSERT_TRUE(on_shape(c.shape.kind(), y)) << i;
      ASSERT_NEAR(glm::length(m.normals[i] - expected_normal(c.shape, y)), 0.0, 1e-12) << i;
    }
    // No needles: every triangle holds more than a billionth of the mean area (the disk's fan
    // starts at a ring of radius 1e-6, a millionth).
    const double mean = mesh_area(m) / double(m.triangles.size());
    for (const glm::uvec3& t : m.triangles) {
      const glm::dvec3 w =
          glm::cross(m.positions[t.y] - m.positions[t.x], m.positions[t.z] - m.positions[t.x]);
      ASSERT_GT(0.5 * glm::length(w), 1e-9 * mean);
      for (int k = 0; k < 3; ++k) ASSERT_GT(glm::dot(w, m.normals[t[k]]), 0.0);
    }
  }
}

TEST(Tessellate, AreaConvergesQuadratically) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const double e16 = std::abs(mesh_area(tessellate(c.shape, 16)) - c.area) / c.area;
    const double e64 = std::abs(mesh_area(tessellate(c.shape, 64)) - c.area) / c.area;
    if (c.shape.kind() == AnalyticShape::Kind::kQuad) {
      EXPECT_LT(e16, 1e-12);  // flat: exact at any resolution
      EXPECT_LT(e64, 1e-12);
      continue;
    }
    // Chords of a curve: relative error ~ (2 pi / n)^2 / 6, 16x smaller at 4x the segments.
    EXPECT_LT(e16, 0.05);
    EXPECT_GT(e16 / e64, 12.0) << e16 << " " << e64;
    EXPECT_LT(e16 / e64, 20.0) << e16 << " " << e64;
  }
}

TEST(Tessellate, SegmentCountsAndTheirErrors) {
  const AnalyticShape quad = AnalyticShape::quad({0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  EXPECT_EQ(tessellate(quad, 5).triangles.size(), 2u * 5 * 5);
  EXPECT_EQ(tessellate(quad, 5).positions.size(), 6u * 6);
  // Sphere: segments x segments / 2 quads, less the triangles collapsed at the two poles.
  const TriangleMesh sphere = tessellate(AnalyticShape::sphere({0, 0, 0}, 1.0), 8);
  EXPECT_EQ(sphere.triangles.size(), 2u * 8 * 4 - 2 * 8);
  for (const int bad : {2, 0, -3})
    EXPECT_THROW(tessellate(quad, bad), std::invalid_argument) << bad;
}

// The closed sphere mesh leaks no ray from inside (the pole fans and the seam close it).
TEST(Tessellate, SphereMeshIsClosed) {
  const AnalyticShape ball = AnalyticShape::sphere({0.5, -1.0, 2.0}, 1.5);
  Scene scene;
  scene.add(tessellate(ball, 12));
  scene.commit();
  Rng rng(41);
  for (int i = 0; i < 20000; ++i) {
    const glm::dvec3 o = glm::dvec3(0.5, -1.0, 2.0) + 1.2 * std::cbrt(rng.uniform()) * rng.unit();
    ASSERT_TRUE(scene.intersect(Ray{o, rng.unit()}).has_value()) << i;
  }
}

// Bins of equal area on each canonical shape (a coordinate whose distribution is uniform for
// area-uniform points), filled by point_on through sample_points: a chi-square test.
TEST(Tessellate, PointSamplesAreUniformByArea) {
  constexpr int kBins = 20;
  constexpr std::size_t kN = 40000;
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const std::vector<glm::dvec3> points = sample_points(c.shape, kN, 5);
    ASSERT_EQ(points.size(), kN);
    std::array<int, kBins> count{}, angle{};
    for (const glm::dvec3& p : points) {
      const glm::dvec3 y = local(c.shape, p);
      ASSERT_TRUE(on_shape(c.shape.kind(), y));
      double u = 0.0;  // uniform in [0, 1) for area-uniform points
      switch (c.shape.kind()) {
        case AnalyticShape::Kind::kSphere:
          u = 0.5 * (y.z + 1.0);  // Archimedes: z is uniform on the sphere
          break;
        case AnalyticShape::Kind::kQuad:
          u = 0.5 * (y.x + 1.0);
          break;
        case AnalyticShape::Kind::kDisk:
          u = y.x * y.x + y.y * y.y;  // r^2
          break;
        case AnalyticShape::Kind::kCylinder:
          u = 0.5 * (y.z + 1.0);
          break;
      }
      ++count[std::min(kBins - 1, int(u * kBins))];
      const double phi = std::atan2(y.y, y.x) / (2.0 * kPi) + 0.5;
      ++angle[std::min(kBins - 1, int(phi * kBins))];
    }
    // 19 degrees of freedom: the 0.999 quantile is 43.8.
    auto chi2 = [](const std::array<int, kBins>& h) {
      const double e = double(kN) / kBins;
      double x = 0.0;
      for (int v : h) x += (v - e) * (v - e) / e;
      return x;
    };
    EXPECT_LT(chi2(count), 43.8);
    if (c.shape.kind() != AnalyticShape::Kind::kQuad) {
      EXPECT_LT(chi2(angle), 43.8);
    }
  }
  // Deterministic per seed.
  const AnalyticShape ball = AnalyticShape::sphere({0, 0, 0}, 1.0);
  EXPECT_EQ(sample_points(ball, 10, 3), sample_points(ball, 10, 3));
  EXPECT_NE(sample_points(ball, 10, 3), sample_points(ball, 10, 4));
}

}  // namespace
}  // namespace speclink
