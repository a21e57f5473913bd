// Normal maps: each map's derivatives against central differences, C1 across texels, lattice
// lines and tile seams, and the shading normal and shape operator of mapped quads and meshes
// against central differences of the hit's normal, through the Embree scene too.
#include "speclink/geometry/normal_map.h"

#include <cmath>
#include <memory>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/geometry/analytic.h"
#include "speclink/geometry/mesh.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/tessellate.h"
#include "speclink/io/texture.h"

namespace speclink {
namespace {

using test::max_abs;
using test::Rng;

// A smooth-ish random image: unit normals tilted up to ~40 degrees, independent per texel (the
// hardest case for continuity: neighbouring texels disagree).
NormalImage random_image(int w, int h, std::uint32_t seed) {
  Rng rng(seed);
  NormalImage image;
  image.width = w;
  image.height = h;
  for (int i = 0; i < w * h; ++i)
    image.normals.push_back(
        glm::vec3(glm::normalize(glm::dvec3(rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8), 1.0))));
  return image;
}

std::vector<NormalMap> test_maps() {
  std::vector<NormalMap> maps;
  maps.emplace_back(GaussianBumps{7, 40, 0.02, 0.05});                 // grid of cells
  maps.emplace_back(GaussianBumps{8, 5, 0.2, 0.2}, glm::dvec2(2, 3));  // big bumps, all copies
  maps.emplace_back(FractalNoise{3, 4, 0.02, 0.25, 0.6});
  maps.emplace_back(random_image(7, 5, 4));
  maps.emplace_back(random_image(16, 16, 5), glm::dvec2(1.5, 0.5));
  return maps;
}

TEST(NormalMap, DerivativesMatchCentralDifferences) {
  Rng rng(11);
  for (const NormalMap& map : test_maps()) {
    SCOPED_TRACE(map.describe());
    double worst = 0.0;
    for (int i = 0; i < 400; ++i) {
      const glm::dvec2 st(rng.uniform(-2, 3), rng.uniform(-2, 3));
      const NormalSample s = map.sample(st);
      EXPECT_GT(s.m.z, 0.0);
      const double h = 1e-6;
      const glm::dvec3 ds =
          (map.sample(st + glm::dvec2(h, 0)).m - map.sample(st - glm::dvec2(h, 0)).m) / (2 * h);
      const glm::dvec3 dt =
          (map.sample(st + glm::dvec2(0, h)).m - map.sample(st - glm::dvec2(0, h)).m) / (2 * h);
      const double scale = 1.0 + glm::length(s.dm_ds) + glm::length(s.dm_dt);
      worst =
          std::max({worst, glm::length(ds - s.dm_ds) / scale, glm::length(dt - s.dm_dt) / scale});
    }
    EXPECT_LT(worst, 1e-6);
  }
}

// The largest jump of m and of its derivatives across s = x (or t = x) over many lines.
struct Jumps {
  double value = 0.0, derivative = 0.0, derivative_size = 0.0;
};
Jumps jumps_across(const NormalMap& map, bool along_s, const std::vector<double>& lines,
                   double eps) {
  Jumps j;
  Rng rng(3);
  for (double x : lines)
    for (int k = 0; k < 20; ++k) {
      const double y = rng.uniform();
      const glm::dvec2 lo = along_s ? glm::dvec2(x - eps, y) : glm::dvec2(y, x - eps);
      const glm::dvec2 hi = along_s ? glm::dvec2(x + eps, y) : glm::dvec2(y, x + eps);
      const NormalSample a = map.sample(lo), b = map.sample(hi);
      j.value = std::max(j.value, glm::length(a.m - b.m));
      j.derivative =
          std::max({j.derivative, glm::length(a.dm_ds - b.dm_ds), glm::length(a.dm_dt - b.dm_dt)});
      j.derivative_size = std::max(j.derivative_size, glm::length(a.dm_ds) + glm::length(a.dm_dt));
    }
  return j;
}

TEST(NormalMap, ImageIsC1AcrossTexelsAndTheSeam) {
  // The B-spline's knots are the texel centres (i + 0.5) / W; the tile seam is s = 0 = 1.
  const NormalMap map(random_image(8, 6, 9));
  std::vector<double> knots_s, knots_t;
  for (int i = 0; i < 8; ++i) knots_s.push_back((i + 0.5) / 8.0);
  for (int i = 0; i < 6; ++i) knots_t.push_back(1.0 - (i + 0.5) / 6.0);
  knots_s.push_back(0.0);
  knots_t.push_back(0.0);
  for (const double eps : {1e-5, 1e-7}) {
    for (bool along_s : {true, false}) {
      const Jumps j = jumps_across(map, along_s, along_s ? knots_s : knots_t, eps);
      SCOPED_TRACE(testing::Message() << "eps " << eps << (along_s ? " across s" : " across t"));
      ASSERT_GT(j.derivative_size, 1.0);  // the map does vary
      // Continuous derivatives: jumps of order eps x the second derivative (~ 64 x 1 here).
      EXPECT_LT(j.value, 100 * eps);
      EXPECT_LT(j.derivative, 1e3 * eps * j.derivative_size);
    }
  }
  // A bilinear blend's derivative would jump by the texel differences: show the test can tell,
  // by the jump of the derivative across a knot against its jump inside a texel span.
  const Jumps inside = jumps_across(map, true, {0.25 + 0.5 / 8.0 + 0.03}, 1e-7);
  const Jumps at_knot = jumps_across(map, true, {0.25 + 0.5 / 8.0}, 1e-7);
  EXPECT_LT(at_knot.derivative, 10 * inside.derivative + 1e-6);
}

TEST(NormalMap, ProceduralMapsAreC1AcrossLatticeLinesAndTheSeam) {
  const NormalMap fractal(FractalNoise{5, 3, 0.02, 0.25, 0.5});
  std::vector<double> lattice;  // the finest octave's lines include the coarser ones'
  for (int i = 0; i <= 16; ++i) lattice.push_back(i / 16.0);
  const NormalMap bumps(GaussianBumps{2, 12, 0.05, 0.1});  // reach 0.91: every copy summed
  for (bool along_s : {true, false}) {
    const Jumps f = jumps_across(fractal, along_s, lattice, 1e-8);
    EXPECT_GT(f.derivative_size, 1.0);
    EXPECT_LT(f.value, 1e-5);
    EXPECT_LT(f.derivative, 1e-4 * f.derivative_size);
    const Jumps g = jumps_across(bumps, along_s, {0.0, 0.5}, 1e-8);
    EXPECT_GT(g.derivative_size, 1.0);
    EXPECT_LT(g.value, 1e-5);
    EXPECT_LT(g.derivative, 1e-4 * g.derivative_size);
  }
}

TEST(NormalMap, GaussianBumpHasItsClosedForm) {
  const NormalMap map(GaussianBumps{1, 1, 0.03, 0.04});
  // Find the bump's centre: -laplacian(h) = dm_ds.x + dm_dt.y peaks there (2 a / sigma^2),
  // then Newton on grad h = 0 from the best sample; compare the slope at one standard deviation
  // east of it.
  Rng rng(1);
  glm::dvec2 c(0.5);
  double best = -1e300;
  for (int i = 0; i < 20000; ++i) {
    const glm::dvec2 p(rng.uniform(), rng.uniform());
    const NormalSample s = map.sample(p);
    const double curvature = s.dm_ds.x + s.dm_dt.y;
    if (curvature > best) best = curvature, c = p;
  }
  for (int it = 0; it < 20; ++it) {  // Newton on the gradient of h: m.xy = -grad h
    const NormalSample s = map.sample(c);
    const glm::dmat2 hess(-s.dm_ds.x, -s.dm_ds.y, -s.dm_dt.x, -s.dm_dt.y);
    c -= glm::inverse(hess) * glm::dvec2(-s.m.x, -s.m.y);
  }
  const double a = 0.03, sigma = 0.04;
  const NormalSample at = map.sample(c + glm::dvec2(sigma, 0));
  // dh/ds at one sigma: -a / sigma e^{-1/2}, so m.x = a / sigma e^{-1/2}.
  EXPECT_NEAR(at.m.x, a / sigma * std::exp(-0.5), 1e-12);
  EXPECT_NEAR(at.m.y, 0.0, 1e-12);
  const NormalSample top = map.sample(c);
  EXPECT_NEAR(top.dm_ds.x, a / (sigma * sigma), 1e-9);  // -h_ss = a / sigma^2 at the top
}

TEST(NormalMap, RejectsParametersOutOfRange) {
  EXPECT_THROW(NormalMap(GaussianBumps{1, 0, 0.01, 0.05}), std::invalid_argument);
  EXPECT_THROW(NormalMap(GaussianBumps{1, 8, 0.0, 0.05}), std::invalid_argument);
  EXPECT_THROW(NormalMap(GaussianBumps{1, 8, 0.01, 0.3}), std::invalid_argument);
  EXPECT_THROW(NormalMap(GaussianBumps{1, 8, NAN, 0.05}), std::invalid_argument);
  EXPECT_THROW(NormalMap(FractalNoise{1, 13, 0.01, 0.1, 0.5}), std::invalid_argument);
  EXPECT_THROW(NormalMap(FractalNoise{1, 3, 0.01, 1e-3, 0.5}), std::invalid_argument);
  EXPECT_THROW(NormalMap(FractalNoise{1, 3, 0.01, 0.1, 1.5}), std::invalid_argument);
  EXPECT_THROW(NormalMap(GaussianBumps{}, glm::dvec2(0, 1)), std::invalid_argument);
  EXPECT_THROW(NormalMap(NormalImage{}), std::invalid_argument);
  NormalImage bad = random_image(2, 2, 1);
  bad.normals[3] = glm::vec3(0, 0, -1);
  EXPECT_THROW(NormalMap(std::move(bad)), std::invalid_argument);
}

TEST(NormalMap, DecodesTexelsAndNamesTheBadPixel) {
  TextureImage t;
  t.width = 2;
  t.height = 1;
  t.channels = 3;
  t.format = "PNG";
  t.texels = {glm::vec3(0.5f, 0.5f, 1.0f), glm::vec3(1.0f, 0.5f, 0.5f + 0.5f / 1.5f)};
  const NormalImage n = decode_normal_image(t, {});
  EXPECT_NEAR(n.normals[0].z, 1.0f, 1e-6f);
  EXPECT_NEAR(n.normals[1].x, 1.0f / std::sqrt(1.0f + 1.0f / 2.25f), 1e-5f);
  const NormalImage strong = decode_normal_image(t, {2.0, false});
  EXPECT_GT(strong.normals[1].x, n.normals[1].x);
  const NormalImage flipped = decode_normal_image(
      TextureImage{1, 1, 3, 8, "PNG", {glm::vec3(0.5f, 0.75f, 1.0f)}}, {1.0, true});
  EXPECT_LT(flipped.normals[0].y, 0.0f);
  t.texels[1] = glm::vec3(0.5f, 0.5f, 0.25f);
  try {
    decode_normal_image(t, {});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("pixel (1, 0)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("does not point out of the surface"), std::string::npos);
  }
  t.channels = 1;
  EXPECT_THROW(decode_normal_image(t, {}), std::invalid_argument);
}

// --- on surfaces

// Central differences of the shading normal at p along unit tangent e, from `shade_at` (the
// shading normal at a point of the surface).
template <typename Shade>
glm::dvec3 normal_difference(Shade&& shade_at, const glm::dvec3& p, const glm::dvec3& e, double h) {
  return (shade_at(p + h * e) - shade_at(p - h * e)) / (2.0 * h);
}

void expect_tangent(const HitRecord& hit) {
  const double size = 1.0 + max_abs(hit.dn_dp);
  EXPECT_LT(glm::length(hit.dn_dp * hit.ns), 1e-12 * size);
  EXPECT_LT(glm::length(hit.ns * hit.dn_dp), 1e-12 * size);
  EXPECT_NEAR(glm::length(hit.ns), 1.0, 1e-12);
}

TEST(NormalMappedQuad, ShapeOperatorMatchesCentralDifferences) {
  Rng rng(21);
  const std::vector<NormalMap> maps = test_maps();
  for (int i = 0; i < 60; ++i) {
    const auto map = std::make_shared<const NormalMap>(maps[std::size_t(i) % maps.size()]);
    // Sheared and scaled quads; every other one mirrored (its normal along -(e1 x e2), as a
    // transform with a negative determinant makes it: the map's +t then lies on -(n x e1)).
    const glm::dvec3 corner = rng.box(2.0), e1 = rng.box(2.0), e2 = rng.box(2.0);
    const bool mirrored = i % 2 == 1;
    const glm::dvec3 w = (mirrored ? -1.0 : 1.0) * glm::cross(e1, e2);
    const AnalyticShape quad =
        AnalyticShape(AnalyticShape::Kind::kQuad, glm::dmat3(0.5 * e1, 0.5 * e2, w),
                      corner + 0.5 * (e1 + e2))
            .with_normal_map(map);
    const glm::dvec3 n = glm::normalize(w);
    double worst = 0.0;
    for (int k = 0; k < 20; ++k) {
      const glm::dvec3 p = corner + rng.uniform(0.05, 0.95) * e1 + rng.uniform(0.05, 0.95) * e2;
      const auto hit = quad.intersect(Ray{p + n, -n});
      ASSERT_TRUE(hit);
      EXPECT_LT(glm::length(hit->ng - n), 1e-15);
      expect_tangent(*hit);
      const auto shade_at = [&](const glm::dvec3& x) {
        HitRecord h;
        quad.shade(x, h);
        return h.ns;
      };
      for (const glm::dvec3& dir : {e1, e2, rng.unit()}) {
        const glm::dvec3 e = test::tangent_of(n, dir);
        const glm::dvec3 fd = normal_difference(shade_at, hit->p, e, 1e-6 * glm::length(e1));
        worst = std::max(worst, glm::length(fd - hit->dn_dp * e) / (1.0 + glm::length(fd)));
      }
    }
    EXPECT_LT(worst, 1e-5) << i << " " << map->describe();
  }
}

TEST(NormalMappedQuad, FollowsTheMapAtItsTextureCoordinates) {
  // An axis-aligned square quad: (s, t) = ((x + 1) / 2, (y + 1) / 2), tangent +x, bitangent +y,
  // so ns is the map's m normalized; its derivative is dm/ds ds/dx.
  const auto map = std::make_shared<const NormalMap>(FractalNoise{9, 3, 0.01, 0.125, 0.5});
  const AnalyticShape quad =
      AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}).with_normal_map(map);
  const auto hit = quad.intersect(Ray{{0.3, -0.2, 1}, {0, 0, -1}});
  ASSERT_TRUE(hit);
  const NormalSample s = map->sample({0.65, 0.4});
  EXPECT_LT(glm::length(hit->ns - glm::normalize(s.m)), 1e-14);
  // A plane without a map keeps ns = ng and no curvature.
  const auto plain = AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0})
                         .intersect(Ray{{0.3, -0.2, 1}, {0, 0, -1}});
  EXPECT_EQ(plain->ns, plain->ng);
  EXPECT_EQ(max_abs(plain->dn_dp), 0.0);
  EXPECT_GT(max_abs(hit->dn_dp), 0.1);
  EXPECT_THROW(AnalyticShape::sphere({0, 0, 0}, 1).with_normal_map(map), std::invalid_argument);
}

TEST(NormalMappedMesh, TessellatedQuadMatchesTheAnalyticQuad) {
  Rng rng(31);
  for (const NormalMap& m : test_maps()) {
    const auto map = std::make_shared<const NormalMap>(m);
    const glm::dvec3 corner(0.2, -0.4, 0.3), e1(1.5, 0.2, -0.1), e2(-0.3, 1.2, 0.4);
    const AnalyticShape quad = AnalyticShape::quad(corner, e1, e2).with_normal_map(map);
    TriangleMesh mesh = tessellate(quad, 6);
    set_normal_map(mesh, map);
    const glm::dvec3 n = glm::normalize(glm::cross(e1, e2));
    for (int k = 0; k < 100; ++k) {
      const glm::dvec3 p = corner + rng.uniform(0.01, 0.99) * e1 + rng.uniform(0.01, 0.99) * e2;
      const auto a = quad.intersect(Ray{p + n, -n});
      const auto b = intersect_brute_force(mesh, Ray{p + n, -n});
      ASSERT_TRUE(a && b);
      EXPECT_LT(glm::length(a->ns - b->ns), 1e-12) << m.describe();
      EXPECT_LT(max_abs(a->dn_dp - b->dn_dp), 1e-9 * (1.0 + max_abs(a->dn_dp))) << m.describe();
    }
  }
}

// A patch of a sphere (radius 1.5) with latitude-longitude texture coordinates, away from the
// poles and the seam: curved, with a tangent frame that turns.
TriangleMesh sphere_patch(int n) {
  TriangleMesh mesh;
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j <= n; ++j) {
      const double th = 0.6 + 1.2 * i / n, ph = 0.3 + 1.5 * j / n;
      const glm::dvec3 d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      mesh.positions.push_back(1.5 * d);
      mesh.normals.push_back(d);
      mesh.texcoords.emplace_back(ph / 2.0, 1.0 - th / 3.0);
    }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const unsigned a = unsigned(i * (n + 1) + j), b = a + 1, c = a + unsigned(n) + 1, d = c + 1;
      mesh.triangles.push_back({a, c, b});  // outward: (c - a) x (b - a) along d
      mesh.triangles.push_back({b, c, d});
    }
  return mesh;
}

TEST(NormalMappedMesh, CurvedMeshShapeOperatorMatchesCentralDifferences) {
  Rng rng(41);
  for (const NormalMap& m : test_maps()) {
    TriangleMesh mesh = sphere_patch(8);
    set_normal_map(mesh, std::make_shared<const NormalMap>(m));
    double worst = 0.0;
    for (int k = 0; k < 200; ++k) {
      const std::uint32_t prim = rng.index(std::uint32_t(mesh.triangles.size()));
      const double u = rng.uniform(0.05, 0.9), v = rng.uniform(0.05, 0.9 - u);
      HitRecord hit;
      shade_triangle(mesh, prim, u, v, hit);
      expect_tangent(hit);
      EXPECT_GT(glm::dot(hit.ng, hit.p), 0.0);  // outward
      const glm::uvec3 t = mesh.triangles[prim];
      const glm::dvec3 e1 = mesh.positions[t.y] - mesh.positions[t.x];
      const glm::dvec3 e2 = mesh.positions[t.z] - mesh.positions[t.x];
      const glm::dvec3 w = glm::cross(e1, e2);
      const double w2 = glm::dot(w, w);
      const auto shade_at = [&](const glm::dvec3& x) {  // the same triangle, extended
        const glm::dvec3 q = x - mesh.positions[t.x];
        HitRecord h;
        shade_triangle(mesh, prim, glm::dot(glm::cross(e2, w), q) / w2,
                       glm::dot(glm::cross(w, e1), q) / w2, h);
        return h.ns;
      };
      for (const glm::dvec3& dir : {e1, e2, rng.unit()}) {
        const glm::dvec3 e = test::tangent_of(hit.ng, dir);
        const glm::dvec3 fd = normal_difference(shade_at, hit.p, e, 1e-7);
        worst = std::max(worst, glm::length(fd - hit.dn_dp * e) / (1.0 + glm::length(fd)));
      }
    }
    EXPECT_LT(worst, 1e-5) << m.describe();
  }
}

TEST(NormalMappedMesh, ContinuousAcrossTriangleEdges) {
  // Per-vertex tangents: two triangles sharing an edge give the same mapped normal on it.
  const auto map = std::make_shared<const NormalMap>(FractalNoise{4, 4, 0.02, 0.25, 0.5});
  TriangleMesh mesh = sphere_patch(6);
  set_normal_map(mesh, map);
  Rng rng(5);
  double worst = 0.0;
  for (std::uint32_t q = 0; q + 1 < mesh.triangles.size(); q += 2) {
    // Triangles {a, c, b} and {b, c, d} share the edge c-b: in the first it is (u, v) = (1 - x,
    // x) ... with p = (1 - u - v) a + u c + v b; in the second (u, v) = (x, 0)... p = b + u (c -
    // b).
    const double x = rng.uniform(0.1, 0.9);
    HitRecord first, second;
    shade_triangle(mesh, q, x, 1.0 - x, first);   // x c + (1 - x) b
    shade_triangle(mesh, q + 1, x, 0.0, second);  // (1 - x) b + x c
    ASSERT_LT(glm::length(first.p - second.p), 1e-12);
    worst = std::max(worst, glm::length(first.ns - second.ns));
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(NormalMappedMesh, NeedsTextureCoordinates) {
  const auto map = std::make_shared<const NormalMap>(GaussianBumps{});
  TriangleMesh mesh = tessellate(AnalyticShape::sphere({0, 0, 0}, 1), 8);
  EXPECT_THROW(set_normal_map(mesh, map), std::invalid_argument);
  mesh.normal_map = map;
  EXPECT_THROW(mesh.check(), std::invalid_argument);
}

TEST(NormalMappedScene, EmbreeHitsCarryTheMappedNormal) {
  const auto map = std::make_shared<const NormalMap>(GaussianBumps{3, 30, 0.02, 0.06});
  const AnalyticShape quad =
      AnalyticShape::quad({-1, -1, 0}, {2, 0, 0}, {0, 2, 0}).with_normal_map(map);
  TriangleMesh mesh = tessellate(AnalyticShape::quad({-1, -1, 1}, {2, 0, 0}, {0, 2, 0}), 4);
  set_normal_map(mesh, map);
  Scene scene;
  scene.add(quad);
  scene.add(mesh);
  scene.commit();
  Rng rng(8);
  std::vector<Ray> rays;
  for (int i = 0; i < 64; ++i)
    rays.push_back(Ray{{rng.uniform(-0.9, 0.9), rng.uniform(-0.9, 0.9), 2}, {0, 0, -1}});
  std::vector<std::optional<HitRecord>> hits(rays.size());
  scene.intersect(rays, hits, 8);
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const auto one = scene.intersect(rays[i]);
    ASSERT_TRUE(one && hits[i]);
    EXPECT_EQ(one->object_id, 1u);  // the mesh at z = 1 is in front
    EXPECT_EQ(one->ns, hits[i]->ns);
    const auto direct = intersect_brute_force(mesh, rays[i]);
    EXPECT_LT(glm::length(one->ns - direct->ns), 1e-15);
    // Below the mesh, the quad: the same map at the same (s, t).
    Ray below = rays[i];
    below.origin.z = 0.5;
    const auto q = scene.intersect(below);
    ASSERT_TRUE(q);
    EXPECT_EQ(q->object_id, 0u);
    EXPECT_LT(glm::length(q->ns - one->ns), 1e-12);
    EXPECT_GT(glm::length(q->ns - q->ng), 0.0);
  }
}

}  // namespace
}  // namespace speclink
