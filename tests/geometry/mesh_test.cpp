#include "speclink/geometry/mesh.h"

#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/geometry/scene.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

using test::max_abs;
using test::Rng;

// A unit icosphere-like mesh: the octahedron subdivided `levels` times, projected on the sphere,
// with vertex normals = positions (smooth) or none.
TriangleMesh octa_sphere(int levels, bool smooth) {
  TriangleMesh m;
  m.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  m.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4},
                 {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int l = 0; l < levels; ++l) {
    std::vector<glm::uvec3> next;
    for (const glm::uvec3& t : m.triangles) {
      auto mid = [&](unsigned a, unsigned b) {
        m.positions.push_back(glm::normalize(m.positions[a] + m.positions[b]));
        return unsigned(m.positions.size() - 1);
      };
      const unsigned ab = mid(t.x, t.y), bc = mid(t.y, t.z), ca = mid(t.z, t.x);
      next.push_back({t.x, ab, ca});
      next.push_back({ab, t.y, bc});
      next.push_back({ca, bc, t.z});
      next.push_back({ab, bc, ca});
    }
    m.triangles = next;
  }
  if (smooth) m.normals = m.positions;
  return m;
}

TEST(MeshShading, NormalsInterpolateExactlyAtVertices) {
  TriangleMesh m = octa_sphere(1, true);
  Rng rng(11);
  for (glm::dvec3& n : m.normals) n = glm::normalize(n + rng.box(0.3)) * rng.uniform(0.5, 2.0);
  for (std::uint32_t i = 0; i < m.triangles.size(); ++i) {
    const glm::uvec3 t = m.triangles[i];
    const double uv[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    const unsigned idx[3] = {t.x, t.y, t.z};
    for (int k = 0; k < 3; ++k) {
      HitRecord hit;
      shade_triangle(m, i, uv[k][0], uv[k][1], hit);
      EXPECT_NEAR(glm::length(hit.ns - glm::normalize(m.normals[idx[k]])), 0.0, 1e-15);
      EXPECT_NEAR(glm::length(hit.p - m.positions[idx[k]]), 0.0, 1e-15);
      EXPECT_GT(glm::dot(hit.ng, hit.ns), 0.0);
    }
  }
}

TEST(MeshShading, ShapeOperatorMatchesFiniteDifferences) {
  TriangleMesh m = octa_sphere(2, true);
  Rng rng(12);
  for (glm::dvec3& n : m.normals) n = glm::normalize(n + rng.box(0.2));
  for (int i = 0; i < 500; ++i) {
    const std::uint32_t prim = rng.index(std::uint32_t(m.triangles.size()));
    double u = rng.uniform(0.05, 0.9), v = rng.uniform(0.05, 0.9);
    if (u + v > 0.95) {
      u *= 0.5;
      v *= 0.5;
    }
    HitRecord hit;
    shade_triangle(m, prim, u, v, hit);
    EXPECT_LT(glm::length(hit.dn_dp * hit.ns), 1e-13 * (1 + max_abs(hit.dn_dp)));
    const double du = rng.uniform(-1, 1), dv = rng.uniform(-1, 1), h = 1e-6;
    HitRecord a, b;
    shade_triangle(m, prim, u + h * du, v + h * dv, a);
    shade_triangle(m, prim, u - h * du, v - h * dv, b);
    const glm::dvec3 fd = a.ns - b.ns, predicted = hit.dn_dp * (a.p - b.p);
    EXPECT_LT(glm::length(fd - predicted), 1e-6 * glm::length(a.p - b.p) * (1 + max_abs(hit.dn_dp)))
        << i;
  }
}

TEST(MeshShading, FlatShadingHasZeroShapeOperator) {
  const TriangleMesh m = octa_sphere(1, false);
  HitRecord hit;
  shade_triangle(m, 3, 0.2, 0.3, hit);
  EXPECT_EQ(hit.ns, hit.ng);
  EXPECT_EQ(max_abs(hit.dn_dp), 0.0);
  EXPECT_NEAR(glm::length(hit.ng), 1.0, 1e-15);
  EXPECT_GT(glm::dot(hit.ng, hit.p), 0.0);  // counter-clockwise winding: outward
}

TEST(MeshShading, CheckRejectsBadMeshes) {
  TriangleMesh m = octa_sphere(0, true);
  m.triangles.push_back({0, 1, 99});
  EXPECT_THROW(m.check(), std::invalid_argument);
  m = octa_sphere(0, true);
  m.normals.pop_back();
  EXPECT_THROW(m.check(), std::invalid_argument);
}

TEST(MeshScene, MatchesBruteForceInDouble) {
  const TriangleMesh m = octa_sphere(3, true);
  Scene scene;
  const std::uint32_t id = scene.add(m, 7);
  scene.commit();
  Rng rng(13);
  int hits = 0;
  for (int i = 0; i < 2000; ++i) {
    const glm::dvec3 o = rng.unit() * rng.uniform(0.0, 3.0);
    const Ray ray{o, rng.unit()};
    const std::optional<HitRecord> want = intersect_brute_force(m, ray);
    const std::optional<HitRecord> got = scene.intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << i;
    EXPECT_EQ(scene.occluded(ray), want.has_value());
    if (!got) continue;
    ++hits;
    EXPECT_EQ(got->object_id, id);
    EXPECT_EQ(got->material_id, 7u);
    EXPECT_NEAR(got->t, want->t, 1e-12);
    if (got->prim_id == want->prim_id) {
      EXPECT_EQ(got->t, want->t);
      EXPECT_LT(glm::length(got->ns - want->ns), 1e-14);
      EXPECT_LT(max_abs(got->dn_dp - want->dn_dp), 1e-12);
    }
  }
  EXPECT_GT(hits, 700);
}

TEST(MeshScene, RaysLeavingTheSurfaceDoNotSelfHit) {
  // Far from the origin, where Embree's float hit is ~1e-3 off: the double filter decides.
  TriangleMesh m = octa_sphere(3, true);
  const glm::dvec3 centre(3e3, -1e3, 2e3);
  for (glm::dvec3& p : m.positions) p = centre + 10.0 * p;
  Scene scene;
  scene.add(m);
  scene.commit();
  Rng rng(14);
  int tested = 0;
  for (int i = 0; i < 1000; ++i) {
    const glm::dvec3 o = centre + rng.unit() * 30.0;
    const std::optional<HitRecord> hit =
        scene.intersect({o, glm::normalize(centre + rng.box(5.0) - o)});
    if (!hit) continue;
    ++tested;
    // Outwards along the geometric normal: the convex mesh is left for good.
    const glm::dvec3 out = glm::normalize(hit->ng + 0.5 * rng.unit());
    if (glm::dot(out, hit->ng) > 0.05) {
      const Ray leave{hit->p, out, 1e-9 * 10.0};
      EXPECT_FALSE(scene.intersect(leave)) << i;
      EXPECT_FALSE(scene.occluded(leave)) << i;
    }
    // Inwards: the far side, never t ~ 0.
    const std::optional<HitRecord> far = scene.intersect({hit->p, -hit->ng, 1e-9 * 10.0});
    ASSERT_TRUE(far) << i;
    EXPECT_GT(far->t, 1.0);
  }
  EXPECT_GT(tested, 500);
}

TEST(MeshShading, VertexNormalGroupsJoinSplitCopies) {
  // A tent of two faces meeting along the edge 1-2; the edge's vertices are duplicated for the
  // second face (as an OBJ texture seam does). Without groups the copies keep their own face's
  // normal; grouped by position they share the tent's smooth edge normal.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, -1, 0}, {1, 1, 0}, {2, 0, 1}, {1, -1, 0}, {1, 1, 0}};
  m.triangles = {{0, 1, 2}, {4, 3, 5}};
  compute_vertex_normals(m);
  EXPECT_NE(m.normals[1], m.normals[4]);
  const std::vector<std::uint32_t> groups = {0, 1, 2, 3, 1, 2};
  compute_vertex_normals(m, groups);
  EXPECT_EQ(m.normals[1], m.normals[4]);
  EXPECT_EQ(m.normals[2], m.normals[5]);
  const glm::dvec3 a =
      glm::normalize(glm::cross(m.positions[1] - m.positions[0], m.positions[2] - m.positions[0]));
  const glm::dvec3 b =
      glm::normalize(glm::cross(m.positions[3] - m.positions[4], m.positions[5] - m.positions[4]));
  EXPECT_LT(glm::length(m.normals[1] - glm::normalize(a * 2.0 + b * std::sqrt(8.0))), 1e-12);
  EXPECT_THROW(compute_vertex_normals(m, std::vector<std::uint32_t>{0, 1}), std::invalid_argument);
}

TEST(MeshScene, StanfordBunnyFromPlySmoothShaded) {
  std::vector<glm::uvec3> tris;
  const PointCloud cloud = read_ply(
      test::data_dir() / "stanford-bunny/reconstruction/bun_zipper_res4.ply", {}, nullptr, &tris);
  ASSERT_GT(tris.size(), 100u);
  TriangleMesh m = make_mesh(cloud, tris);
  EXPECT_TRUE(m.normals.empty());  // this file has none
  compute_vertex_normals(m);
  Scene scene;
  scene.add(m);
  scene.commit();
  const Bounds b = compute_bounds(cloud);
  const glm::dvec3 mid = 0.5 * (b.min + b.max);
  Rng rng(15);
  int hits = 0;
  for (int i = 0; i < 500; ++i) {
    const glm::dvec3 o = mid + rng.unit() * b.diagonal();
    const Ray ray{o, glm::normalize(mid + rng.box(0.3 * b.diagonal()) - o)};
    const std::optional<HitRecord> want = intersect_brute_force(m, ray);
    const std::optional<HitRecord> got = scene.intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << i;
    if (!got) continue;
    ++hits;
    EXPECT_NEAR(got->t, want->t, 1e-12 * b.diagonal());
    EXPECT_LT(glm::length(got->dn_dp * got->ns), 1e-9 / b.diagonal());
    // dn/dx against central differences on the hit triangle's plane.
    const TriangleHit th = intersect_triangle(m, got->prim_id, ray);
    if (std::min({th.u, th.v, 1 - th.u - th.v}) < 0.05) continue;
    const double h = 1e-4;
    HitRecord pa, pb;
    shade_triangle(m, got->prim_id, th.u + h, th.v - 0.5 * h, pa);
    shade_triangle(m, got->prim_id, th.u - h, th.v + 0.5 * h, pb);
    const glm::dvec3 fd = pa.ns - pb.ns, predicted = got->dn_dp * (pa.p - pb.p);
    EXPECT_LT(glm::length(fd - predicted), 1e-6 * (1 + glm::length(fd))) << i;
  }
  EXPECT_GT(hits, 100);
}

}  // namespace
}  // namespace speclink
