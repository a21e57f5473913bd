#include "speclink/geometry/analytic.h"

#include <cmath>
#include <optional>
#include <stdexcept>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "geometry/geometry_test_util.h"

namespace speclink {
namespace {

using test::max_abs;
using test::Rng;

glm::dmat3 projector(const glm::dvec3& n) { return glm::dmat3(1.0) - glm::outerProduct(n, n); }

TEST(AnalyticSphere, RandomRaysMatchClosedForm) {
  Rng rng(1);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 c = rng.box(5.0);
    const double r = rng.uniform(0.1, 3.0);
    const AnalyticShape s = AnalyticShape::sphere(c, r);
    const glm::dvec3 o = c + rng.unit() * rng.uniform(1.5 * r, 6.0 * r);
    const glm::dvec3 d = glm::normalize(c + rng.box(1.3 * r) - o);
    const std::optional<HitRecord> hit = s.intersect({o, d});
    const double b = glm::dot(d, o - c), cc = glm::dot(o - c, o - c) - r * r;
    const double disc = b * b - cc;
    ASSERT_EQ(hit.has_value(), disc >= 0.0) << i;
    if (!hit) continue;
    ++hits;
    const double t = -b - std::sqrt(disc);
    EXPECT_NEAR(hit->t, t, 1e-12 * (std::abs(t) + r));
    EXPECT_NEAR(glm::length(hit->p - (o + t * d)), 0.0, 1e-12 * (glm::length(o) + r));
    const glm::dvec3 n = (hit->p - c) / r;
    EXPECT_NEAR(glm::length(hit->ng - n), 0.0, 1e-11);
    EXPECT_EQ(hit->ns, hit->ng);
    EXPECT_LT(max_abs(hit->dn_dp - projector(n) / r), 1e-10 / r);
  }
  EXPECT_GT(hits, 500);
}

TEST(AnalyticQuad, RandomRaysMatchClosedForm) {
  Rng rng(2);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 corner = rng.box(3.0), e1 = rng.box(2.0), e2 = rng.box(2.0);
    const AnalyticShape q = AnalyticShape::quad(corner, e1, e2);
    const glm::dvec3 target = corner + rng.uniform(-0.3, 1.3) * e1 + rng.uniform(-0.3, 1.3) * e2;
    const glm::dvec3 o = target + rng.unit() * rng.uniform(0.5, 5.0);
    const glm::dvec3 d = glm::normalize(target - o);
    const std::optional<HitRecord> hit = q.intersect({o, d});
    // Closed form: o + t d = corner + a e1 + b e2 (Cramer's rule).
    const glm::dmat3 m(e1, e2, -d);
    const glm::dvec3 abt = glm::inverse(m) * (o - corner);
    const bool inside = abt.x >= 0 && abt.x <= 1 && abt.y >= 0 && abt.y <= 1 && abt.z > 0;
    const bool near_edge = std::min({std::abs(abt.x), std::abs(abt.x - 1), std::abs(abt.y),
                                     std::abs(abt.y - 1)}) < 1e-9;
    if (near_edge) continue;
    ASSERT_EQ(hit.has_value(), inside) << i;
    if (!hit) continue;
    ++hits;
    EXPECT_NEAR(hit->t, abt.z, 1e-10 * (1 + abt.z));
    const glm::dvec3 n = glm::normalize(glm::cross(e1, e2));
    EXPECT_NEAR(glm::length(hit->ng - n), 0.0, 1e-12);
    EXPECT_EQ(max_abs(hit->dn_dp), 0.0);
  }
  EXPECT_GT(hits, 500);
}

TEST(AnalyticDisk, RandomRaysMatchClosedForm) {
  Rng rng(3);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 c = rng.box(3.0), n = rng.unit();
    const double r = rng.uniform(0.2, 2.0);
    const AnalyticShape disk = AnalyticShape::disk(c, n, r);
    const glm::dvec3 o = c + rng.unit() * rng.uniform(0.5, 5.0);
    const glm::dvec3 d = glm::normalize(c + rng.box(1.5 * r) - o);
    const std::optional<HitRecord> hit = disk.intersect({o, d});
    const double t = glm::dot(c - o, n) / glm::dot(d, n);
    const double rho = glm::length(o + t * d - c);
    if (std::abs(rho - r) < 1e-9) continue;
    ASSERT_EQ(hit.has_value(), t > 0 && rho < r) << i;
    if (!hit) continue;
    ++hits;
    EXPECT_NEAR(hit->t, t, 1e-10 * (1 + t));
    EXPECT_NEAR(glm::length(hit->ng - n), 0.0, 1e-12);
  }
  EXPECT_GT(hits, 300);
}

TEST(AnalyticCylinder, RandomRaysMatchClosedForm) {
  Rng rng(4);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 c = rng.box(3.0), a = rng.unit();
    const double r = rng.uniform(0.2, 2.0), h = rng.uniform(0.2, 2.0);
    const AnalyticShape cyl = AnalyticShape::cylinder(c, a, r, h);
    const glm::dvec3 o = c + rng.unit() * rng.uniform(0.0, 3.0 * (r + h));
    const glm::dvec3 d = rng.unit();
    const std::optional<HitRecord> hit = cyl.intersect({o, d});
    // Closed form in the axis frame: |w - (w.a) a| = r for w = o - c + t d.
    const glm::dvec3 w0 = o - c - a * glm::dot(o - c, a), e = d - a * glm::dot(d, a);
    const double qa = glm::dot(e, e), qb = glm::dot(w0, e), qc = glm::dot(w0, w0) - r * r;
    const double disc = qb * qb - qa * qc;
    std::optional<double> t;
    if (disc >= 0 && qa > 0) {
      for (double s : {(-qb - std::sqrt(disc)) / qa, (-qb + std::sqrt(disc)) / qa}) {
        const double z = glm::dot(o - c + s * d, a);
        if (std::abs(std::abs(z) - h) < 1e-9) t = -1;  // at a rim: skip the ray
        if (!t && s > 0 && std::abs(z) <= h) t = s;
      }
    }
    if (t && *t < 0) continue;
    ASSERT_EQ(hit.has_value(), t.has_value()) << i;
    if (!hit) continue;
    ++hits;
    EXPECT_NEAR(hit->t, *t, 1e-10 * (1 + *t));
    const glm::dvec3 radial = hit->p - c - a * glm::dot(hit->p - c, a);
    const glm::dvec3 n = radial / r;
    EXPECT_NEAR(glm::length(hit->ng - n), 0.0, 1e-9);
    // Cylinder: dn/dx = (I - n n^T - a a^T) / r.
    EXPECT_LT(max_abs(hit->dn_dp - (projector(n) - glm::outerProduct(a, a)) / r), 1e-9 / r);
  }
  EXPECT_GT(hits, 300);
}

// The shape operator against central differences of the normal between two nearby surface
// points found by ray casting, for every kind under random (sheared, non-uniform) affine maps.
TEST(AnalyticShapeOperator, MatchesFiniteDifferencesUnderAffineMaps) {
  Rng rng(5);
  const AnalyticShape::Kind kinds[] = {AnalyticShape::Kind::kSphere, AnalyticShape::Kind::kQuad,
                                       AnalyticShape::Kind::kDisk, AnalyticShape::Kind::kCylinder};
  for (AnalyticShape::Kind kind : kinds) {
    int tested = 0;
    for (int i = 0; i < 400 && tested < 100; ++i) {
      glm::dmat3 a(1.0);
      for (int c = 0; c < 3; ++c) a[c] += rng.box(0.6);
      if (std::abs(glm::determinant(a)) < 0.2) continue;
      const AnalyticShape s(kind, a, rng.box(2.0));
      const glm::dvec3 o = s.offset() + rng.unit() * 6.0;
      const std::optional<HitRecord> hit =
          s.intersect({o, glm::normalize(s.offset() + rng.box(0.5) - o)});
      if (!hit) continue;
      EXPECT_LT(glm::length(hit->dn_dp * hit->ns), 1e-12 * (1 + max_abs(hit->dn_dp)));
      const glm::dvec3 u = test::tangent_of(hit->ns, rng.unit());
      const double h = 1e-5;
      std::optional<HitRecord> side[2];
      for (int k = 0; k < 2; ++k) {
        const glm::dvec3 q = hit->p + (k == 0 ? h : -h) * u;
        side[k] = s.intersect({q + 1e-3 * hit->ns, -hit->ns});
      }
      if (!side[0] || !side[1]) continue;
      ++tested;
      const glm::dvec3 fd = side[0]->ns - side[1]->ns;
      const glm::dvec3 predicted = hit->dn_dp * (side[0]->p - side[1]->p);
      EXPECT_LT(glm::length(fd - predicted), 1e-6 * (1 + max_abs(hit->dn_dp)) * 2 * h)
          << int(kind) << " " << i;
    }
    EXPECT_GT(tested, 50) << int(kind);
  }
}

TEST(AnalyticSphere, RaysFromInsideAllHitOutwardNormals) {
  Rng rng(6);
  const AnalyticShape s = AnalyticShape::sphere({1, 2, 3}, 2.0);
  for (int i = 0; i < 1000; ++i) {
    const glm::dvec3 o = glm::dvec3(1, 2, 3) + rng.unit() * rng.uniform(0.0, 1.999);
    const glm::dvec3 d = rng.unit();
    const std::optional<HitRecord> hit = s.intersect({o, d});
    ASSERT_TRUE(hit) << i;
    EXPECT_GT(hit->t, 0.0);
    EXPECT_NEAR(glm::length(hit->p - glm::dvec3(1, 2, 3)), 2.0, 1e-12);
    EXPECT_GT(glm::dot(hit->ns, d), 0.0);  // outward normal seen from inside
  }
}

TEST(AnalyticSphere, TangentAndGrazingRays) {
  const AnalyticShape s = AnalyticShape::sphere({0, 0, 0}, 1.0);
  // Exactly tangent: touches at (1, 0, 0).
  std::optional<HitRecord> hit = s.intersect({{1.0, -5.0, 0.0}, {0, 1, 0}});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 5.0, 1e-12);
  EXPECT_NEAR(glm::length(hit->ns - glm::dvec3(1, 0, 0)), 0.0, 1e-12);
  // Just outside misses, just inside hits near the tangent point.
  EXPECT_FALSE(s.intersect({{1.0 + 1e-9, -5.0, 0.0}, {0, 1, 0}}));
  hit = s.intersect({{1.0 - 1e-9, -5.0, 0.0}, {0, 1, 0}});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 5.0, 1e-4);
  EXPECT_NEAR(glm::length(hit->p), 1.0, 1e-12);
}

TEST(AnalyticSphere, RaysStartingOnTheSurface) {
  Rng rng(7);
  const double r = 1e3;  // tnear relative to the scale
  const AnalyticShape s = AnalyticShape::sphere({5e3, -2e3, 1e3}, r);
  for (int i = 0; i < 1000; ++i) {
    const glm::dvec3 n = rng.unit();
    const glm::dvec3 p = glm::dvec3(5e3, -2e3, 1e3) + r * n;
    glm::dvec3 d = rng.unit();
    Ray ray{p, d, 1e-9 * r};
    if (glm::dot(d, n) > 0) {
      EXPECT_FALSE(s.intersect(ray)) << i;  // leaving a convex surface
    } else {
      const std::optional<HitRecord> hit = s.intersect(ray);
      ASSERT_TRUE(hit) << i;
      EXPECT_NEAR(hit->t, -2.0 * r * glm::dot(d, n), 1e-9 * r);  // the chord, not t ~ 0
    }
  }
}

TEST(AnalyticShapes, ParallelRaysMiss) {
  const AnalyticShape quad = AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0});
  const AnalyticShape disk = AnalyticShape::disk({0, 0, 0}, {0, 0, 1}, 1.0);
  const AnalyticShape cyl = AnalyticShape::cylinder({0, 0, 0}, {0, 0, 1}, 1.0, 1.0);
  for (const AnalyticShape* s : {&quad, &disk}) {
    EXPECT_FALSE(s->intersect({{-5, 0, 0}, {1, 0, 0}}));  // in the plane
    EXPECT_FALSE(s->intersect({{-5, 0, 1e-9}, {1, 0, 0}}));
    EXPECT_TRUE(s->intersect({{0.2, 0.1, 1}, {0, 0, -1}}));
  }
  EXPECT_FALSE(cyl.intersect({{0.5, 0, -5}, {0, 0, 1}}));  // along the axis, inside: no caps
  EXPECT_FALSE(cyl.intersect({{2, 0, -5}, {0, 0, 1}}));
  const std::optional<HitRecord> hit = cyl.intersect({{0.5, 0, 0.5}, {1, 0, 0}});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 0.5, 1e-15);
}

TEST(AnalyticShapes, TnearTfarAndBounds) {
  const AnalyticShape s = AnalyticShape::sphere({0, 0, 0}, 1.0);
  EXPECT_NEAR(s.intersect({{-3, 0, 0}, {1, 0, 0}})->t, 2.0, 1e-15);
  EXPECT_NEAR(s.intersect({{-3, 0, 0}, {1, 0, 0}, 2.5})->t, 4.0, 1e-15);  // far side
  EXPECT_FALSE(s.intersect({{-3, 0, 0}, {1, 0, 0}, 0.0, 1.9}));
  EXPECT_TRUE(s.occluded({{-3, 0, 0}, {1, 0, 0}, 0.0, 2.1}));
  EXPECT_NEAR(s.intersect({{-3, 0, 0}, {2, 0, 0}})->t, 1.0, 1e-15);  // t in units of dir
  Rng rng(8);
  const glm::dmat3 a(glm::dvec3(1, 0.3, 0), glm::dvec3(0, 2, 0.5), glm::dvec3(0.2, 0, 0.7));
  for (auto kind : {AnalyticShape::Kind::kSphere, AnalyticShape::Kind::kCylinder,
                    AnalyticShape::Kind::kQuad, AnalyticShape::Kind::kDisk}) {
    const AnalyticShape sh(kind, a, {1, 2, 3});
    const Aabb b = sh.bounds();
    for (int i = 0; i < 500; ++i) {
      const glm::dvec3 o = glm::dvec3(1, 2, 3) + rng.unit() * 10.0;
      const std::optional<HitRecord> hit =
          sh.intersect({o, glm::normalize(rng.box(1.0) + glm::dvec3(1, 2, 3) - o)});
      if (!hit) continue;
      for (int c = 0; c < 3; ++c) {
        EXPECT_GE(hit->p[c], b.min[c]);
        EXPECT_LE(hit->p[c], b.max[c]);
      }
    }
  }
  EXPECT_THROW(AnalyticShape(AnalyticShape::Kind::kSphere, glm::dmat3(0.0), {}),
               std::invalid_argument);
}

}  // namespace
}  // namespace speclink
