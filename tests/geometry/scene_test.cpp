#include "speclink/geometry/scene.h"

#include <atomic>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/geometry/splat_inspect.h"

namespace speclink {
namespace {

namespace inspect = splat_inspect;
using test::max_abs;
using test::Rng;

struct Mixed {
  std::vector<AnalyticShape> shapes;
  TriangleMesh mesh;
  SplatCloud splats;
  Scene scene;
  std::vector<std::uint32_t> shape_ids;
  std::uint32_t mesh_id = 0, splat_id = 0;

  Mixed() {
    shapes.push_back(AnalyticShape::sphere({0, 0, 0}, 1.0));
    shapes.push_back(AnalyticShape::quad({-4, -4, -2}, {8, 0, 0}, {0, 8, 0}));
    shapes.push_back(AnalyticShape::disk({2.5, 0, 0}, {1, 0, 0}, 0.8));
    shapes.push_back(AnalyticShape::cylinder({-2.5, 0, 0}, {0, 1, 1}, 0.7, 0.8));
    shapes.push_back(AnalyticShape(
        AnalyticShape::Kind::kSphere,
        glm::dmat3(glm::dvec3(0.5, 0, 0), glm::dvec3(0.1, 0.3, 0), glm::dvec3(0, 0, 0.8)),
        {0, 2.5, 0}));
    for (std::size_t i = 0; i < shapes.size(); ++i)
      shape_ids.push_back(scene.add(shapes[i], std::uint32_t(10 + i)));
    mesh.positions = {{-1, -1, 2}, {1, -1, 2}, {1, 1, 2.5}, {-1, 1, 2.5}};
    mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
    mesh.normals = {{0, -0.2, 1}, {0.1, -0.2, 1}, {0, 0.2, 1}, {-0.1, 0.3, 1}};
    mesh_id = scene.add(mesh, 20);
    std::vector<glm::dvec3> c, n;
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) {
        c.push_back({-1 + 0.1 * i, -2.5 + 0.02 * std::sin(i + 0.3 * j), -1 + 0.1 * j});
        n.push_back({0.05 * std::cos(j), 1, 0});
      }
    splats = SplatCloud::build(c, n, {});
    splat_id = scene.add(splats, 30);
    scene.commit();
  }

  // Nearest hit over all backends, each intersected on its own.
  std::optional<HitRecord> reference(const Ray& ray) const {
    std::optional<HitRecord> best;
    auto consider = [&](std::optional<HitRecord> h, std::uint32_t id, std::uint32_t material) {
      if (h && (!best || h->t < best->t)) {
        h->object_id = id;
        h->material_id = material;
        best = h;
      }
    };
    for (std::size_t i = 0; i < shapes.size(); ++i)
      consider(shapes[i].intersect(ray), shape_ids[i], std::uint32_t(10 + i));
    consider(intersect_brute_force(mesh, ray), mesh_id, 20);
    consider(splats.intersect_brute_force(ray), splat_id, 30);
    return best;
  }
};

TEST(SceneMixed, MatchesEachBackendOnItsOwn) {
  const Mixed m;
  EXPECT_EQ(m.scene.object_count(), 7u);
  Rng rng(41);
  int hits[8] = {};
  for (int k = 0; k < 5000; ++k) {
    const glm::dvec3 o = rng.box(4.0);
    Ray ray{o, rng.unit()};
    if (k % 3 == 0) ray.tfar = rng.uniform(0.5, 4.0);
    const std::optional<HitRecord> want = m.reference(ray);
    const std::optional<HitRecord> got = m.scene.intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << k;
    EXPECT_EQ(m.scene.occluded(ray), want.has_value()) << k;
    if (!got) continue;
    ++hits[got->object_id];
    EXPECT_EQ(got->object_id, want->object_id) << k;
    EXPECT_EQ(got->material_id, want->material_id);
    EXPECT_EQ(got->prim_id, want->prim_id);
    EXPECT_NEAR(got->t, want->t, 1e-12 * (1 + want->t));
    EXPECT_LT(glm::length(got->ns - want->ns), 1e-12);
    EXPECT_LT(glm::length(got->ng - want->ng), 1e-12);
    EXPECT_LT(max_abs(got->dn_dp - want->dn_dp), 1e-9);
    EXPECT_LT(glm::length(got->p - (ray.origin + got->t * ray.dir)), 1e-12);
  }
  for (int id = 0; id < 7; ++id) EXPECT_GT(hits[id], 10) << id;
}

TEST(SceneMixed, TnearAndTfarAreExactInDouble) {
  const Mixed m;
  // From (0, 0, -1.5): the unit sphere's front is at t = 0.5 upwards, its back at t = 2.5; the
  // floor (z = -2) is at t = 0.5 downwards. A bound a hair either side decides.
  const glm::dvec3 o(0, 0, -1.5), up(0, 0, 1), down(0, 0, -1);
  std::optional<HitRecord> hit = m.scene.intersect({o, up, 0.0, 0.5 + 1e-12});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->t, 0.5);
  EXPECT_EQ(hit->object_id, m.shape_ids[0]);
  EXPECT_FALSE(m.scene.intersect({o, up, 0.0, 0.5 - 1e-12}));
  hit = m.scene.intersect({o, up, 0.5 + 1e-12});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 2.5, 1e-15);
  hit = m.scene.intersect({o, down, 0.0, 0.5 + 1e-12});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->object_id, m.shape_ids[1]);
  EXPECT_FALSE(m.scene.intersect({o, down, 0.0, 0.5 - 1e-12}));
  EXPECT_FALSE(m.scene.occluded({o, down, 0.0, 0.5 - 1e-12}));
  EXPECT_TRUE(m.scene.occluded({o, down, 0.0, 0.5 + 1e-12}));
  EXPECT_FALSE(m.scene.occluded({o, up, 0.0, 0.5 - 1e-12}));
  EXPECT_TRUE(m.scene.occluded({o, up, 0.0, 0.5 + 1e-12}));
  // The mesh (z = 2 .. 2.5 over [-1, 1]^2) from above: exact double plane hit.
  hit = m.scene.intersect({{0, 0, 5}, down});
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit->object_id, m.mesh_id);
  EXPECT_NEAR(hit->t, 2.75, 1e-15);
  EXPECT_FALSE(m.scene.intersect({{0, 0, 5}, down, 0.0, 2.75 - 1e-12}));
  EXPECT_FALSE(m.scene.occluded({{0, 0, 5}, down, 0.0, 2.75 - 1e-12}));
}

TEST(SceneMixed, ParallelTracingMatchesSerial) {
  const Mixed m;
  Rng rng(42);
  std::vector<Ray> rays(20000);
  for (Ray& r : rays) r = {rng.box(4.0), rng.unit()};
  std::vector<std::optional<HitRecord>> serial(rays.size()), parallel(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) serial[i] = m.scene.intersect(rays[i]);
  parallel_for(rays.size(), 256, [&](std::size_t b, std::size_t e) {
    DenormalsZeroScope denormals;
    for (std::size_t i = b; i < e; ++i) parallel[i] = m.scene.intersect(rays[i]);
  });
  for (std::size_t i = 0; i < rays.size(); ++i) {
    ASSERT_EQ(serial[i].has_value(), parallel[i].has_value());
    if (serial[i]) {
      EXPECT_EQ(serial[i]->t, parallel[i]->t);
      EXPECT_EQ(serial[i]->object_id, parallel[i]->object_id);
    }
  }
}

TEST(SceneBasics, EmptyUncommittedAndMoved) {
  Scene scene;
  scene.commit();
  EXPECT_FALSE(scene.intersect({{0, 0, 0}, {1, 0, 0}}));
  EXPECT_FALSE(scene.occluded({{0, 0, 0}, {1, 0, 0}}));
  Scene other;
  other.add(AnalyticShape::sphere({5, 0, 0}, 1.0));
  EXPECT_FALSE(other.intersect({{0, 0, 0}, {1, 0, 0}}));  // not committed yet
  other.commit();
  Scene moved = std::move(other);
  const std::optional<HitRecord> hit = moved.intersect({{0, 0, 0}, {1, 0, 0}});
  ASSERT_TRUE(hit);
  EXPECT_DOUBLE_EQ(hit->t, 4.0);
}

// Rays Embree cannot take (an origin beyond kMaxCoordinate, a NaN or zero direction, a NaN
// tnear) meet nothing, one at a time and as packet lanes beside valid rays, which still hit.
TEST(SceneBasics, UntraceableRaysMeetNothing) {
  Scene scene;
  scene.add(AnalyticShape::sphere({5, 0, 0}, 1.0));
  scene.commit();
  const double nan = std::nan("");
  const Ray good{{0, 0, 0}, {1, 0, 0}};
  const std::vector<Ray> bad = {{{-1e20, 0, 0}, {1, 0, 0}},
                                {{0, 0, 0}, {nan, 0, 0}},
                                {{0, 0, 0}, {0, 0, 0}},
                                {{0, 0, 0}, {1, 0, 0}, nan},
                                {{nan, 0, 0}, {1, 0, 0}}};
  for (const Ray& r : bad) {
    EXPECT_FALSE(traceable(r));
    EXPECT_FALSE(scene.intersect(r));
    EXPECT_FALSE(scene.occluded(r));
  }
  EXPECT_TRUE(traceable(good));
  std::vector<Ray> mixed;
  for (const Ray& r : bad) {
    mixed.push_back(r);
    mixed.push_back(good);
  }
  for (const int width : {1, 4, 8, 16}) {
    std::vector<std::optional<HitRecord>> hits(mixed.size());
    std::vector<std::uint8_t> blocked(mixed.size());
    scene.intersect(mixed, hits, width);
    scene.occluded(mixed, blocked, width);
    for (std::size_t i = 0; i < mixed.size(); ++i) {
      EXPECT_EQ(hits[i].has_value(), i % 2 == 1) << width << " " << i;
      EXPECT_EQ(blocked[i], i % 2 == 1 ? 1 : 0) << width << " " << i;
      if (hits[i]) EXPECT_DOUBLE_EQ(hits[i]->t, 4.0);
    }
  }
}

TEST(SceneBasics, FarFromTheOriginAnalyticHitsStayExact) {
  Scene scene;
  const glm::dvec3 c(2e5, -3e5, 1e5);
  const AnalyticShape s = AnalyticShape::sphere(c, 1.0);
  scene.add(s);
  scene.commit();
  Rng rng(43);
  for (int k = 0; k < 2000; ++k) {
    const glm::dvec3 o = c + rng.unit() * 5.0;
    const Ray ray{o, glm::normalize(c + rng.box(0.9) - o)};
    const std::optional<HitRecord> want = s.intersect(ray);
    const std::optional<HitRecord> got = scene.intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << k;
    if (got) {
      EXPECT_EQ(got->t, want->t);
    }
  }
}

TEST(GeometryDenormals, ScopeSetsAndRestoresFlags) {
#ifdef SPECLINK_HAS_MXCSR
  const unsigned before = _mm_getcsr();
  {
    DenormalsZeroScope scope;
    EXPECT_EQ(_MM_GET_FLUSH_ZERO_MODE(), unsigned(_MM_FLUSH_ZERO_ON));
    EXPECT_EQ(_MM_GET_DENORMALS_ZERO_MODE(), unsigned(_MM_DENORMALS_ZERO_ON));
  }
  EXPECT_EQ(_mm_getcsr(), before);
#endif
}

// The oblique projection along n onto the plane of ng, over 100 random Jacobians: S n = 0,
// S^T n = 0, and a vector u of the plane maps to (J u)'s part off n over the scale 2. The
// shading normal is side x (ng + spread x a random unit vector), normalized.
void check_oblique_projection(std::uint64_t seed, double side, double spread, double tol) {
  Rng rng(seed);
  for (int k = 0; k < 100; ++k) {
    glm::dmat3 j;
    for (int c = 0; c < 3; ++c) j[c] = rng.box(1.0);
    const glm::dvec3 ng = rng.unit(), n = side * glm::normalize(ng + spread * rng.unit());
    ASSERT_GT(side * glm::dot(ng, n), 1e-3);
    const glm::dmat3 s = tangent_shape_operator(j, 2.0, n, ng);
    EXPECT_LT(glm::length(s * n), tol);
    EXPECT_LT(glm::length(glm::transpose(s) * n), tol);
    const glm::dvec3 u = test::tangent_of(ng, rng.unit());
    const glm::dvec3 want = (j * u - n * glm::dot(n, j * u)) / 2.0;
    EXPECT_LT(glm::length(s * u - want), tol);
  }
}

TEST(HitRecordShapeOperator, ObliqueProjectionKeepsPlaneVectors) {
  check_oblique_projection(44, 1.0, 0.2, 1e-14);
}

// The same with the shading normal on the other side of the geometric normal (ng . n < 0, as
// on splat clouds' thin features): the oblique projection still keeps the plane of ng.
TEST(HitRecordShapeOperator, ObliqueProjectionKeepsPlaneVectorsWhenTheNormalsOppose) {
  check_oblique_projection(46, -1.0, 0.5, 1e-13);
}

// A scene in Embree's default traversal (SceneOptions::robust = false, the benchmark's baseline
// for Embree's discs) finds the same disc hits as a robust one on rays that do not graze.
TEST(SceneBasics, DefaultEmbreeTraversalFindsTheSameDiscHits) {
  std::vector<glm::dvec3> c, n;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      c.push_back({0.1 * i, 0.1 * j, 0.01 * std::sin(i * j)});
      n.push_back({0.0, 0.02 * std::cos(i), 1.0});
    }
  const SplatCloud cloud = SplatCloud::build(c, n, {});
  SceneOptions fast;
  fast.robust = false;
  Scene robust_scene, fast_scene(fast);
  robust_scene.add_embree_discs(cloud);
  fast_scene.add_embree_discs(cloud);
  robust_scene.commit();
  fast_scene.commit();
  Rng rng(49);
  int hits = 0;
  for (int k = 0; k < 500; ++k) {
    const glm::dvec3 o = glm::dvec3(1.0, 1.0, 3.0) + rng.box(1.0);
    const Ray ray{o, glm::normalize(glm::dvec3(1.0, 1.0, 0.0) + rng.box(0.8) - o)};
    const std::optional<HitRecord> want = robust_scene.intersect(ray);
    const std::optional<HitRecord> got = fast_scene.intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << k;
    if (!got) continue;
    ++hits;
    EXPECT_EQ(got->prim_id, want->prim_id) << k;
    EXPECT_EQ(got->t, want->t) << k;
  }
  EXPECT_GT(hits, 300);
}

TEST(SceneMixed, PacketQueriesMatchSingleRays) {
  // Every backend (analytic user geometry, triangles with the double filter, splats, Embree
  // discs) through rtcIntersect4/8/16 and rtcOccluded4/8/16: lane for lane the single-ray
  // answer, including partial last packets and rays with tnear / tfar cutting the scene.
  Mixed m;
  std::vector<glm::dvec3> c, n;
  for (int i = 0; i < 15; ++i)
    for (int j = 0; j < 15; ++j) {
      c.push_back({3.0 + 0.1 * i, 2.5 + 0.1 * j, 0.01 * std::cos(i + j)});
      n.push_back({0.02 * std::sin(i), 0.0, 1.0});
    }
  const std::uint32_t discs = m.scene.add_embree_discs(SplatCloud::build(c, n, {}), 40);
  m.scene.commit();
  Rng rng(47);
  std::vector<Ray> rays(1003);
  for (Ray& r : rays) {
    const glm::dvec3 o = rng.box(4.0);
    r = {o, rng.unit()};
    if (rng.uniform() < 0.3) r.dir = glm::normalize(glm::dvec3(3.7, 3.2, 0.0) - o);
    if (rng.uniform() < 0.2) r.tnear = rng.uniform(0.0, 2.0);
    if (rng.uniform() < 0.2) r.tfar = rng.uniform(r.tnear + 0.1, 6.0);
  }
  std::vector<std::optional<HitRecord>> want(rays.size());
  std::vector<std::uint8_t> want_occ(rays.size());
  for (std::size_t i = 0; i < rays.size(); ++i) {
    want[i] = m.scene.intersect(rays[i]);
    want_occ[i] = m.scene.occluded(rays[i]);
  }
  int per_object[9] = {};
  for (const auto& h : want)
    if (h) ++per_object[std::min<std::uint32_t>(h->object_id, 8)];
  for (std::uint32_t id : {m.shape_ids[0], m.mesh_id, m.splat_id, discs})
    EXPECT_GT(per_object[id], 5) << id;
  for (int width : {1, 4, 8, 16}) {
    std::vector<std::optional<HitRecord>> got(rays.size());
    std::vector<std::uint8_t> occ(rays.size(), 7);
    m.scene.intersect(rays, got, width);
    m.scene.occluded(rays, occ, width);
    for (std::size_t i = 0; i < rays.size(); ++i) {
      ASSERT_EQ(got[i].has_value(), want[i].has_value()) << width << " " << i;
      EXPECT_EQ(occ[i], want_occ[i]) << width << " " << i;
      if (!got[i]) continue;
      EXPECT_EQ(got[i]->object_id, want[i]->object_id) << width << " " << i;
      EXPECT_EQ(got[i]->prim_id, want[i]->prim_id) << width << " " << i;
      EXPECT_EQ(got[i]->t, want[i]->t) << width << " " << i;
      EXPECT_EQ(got[i]->ns, want[i]->ns) << width << " " << i;
      EXPECT_EQ(got[i]->material_id, want[i]->material_id);
    }
  }
  std::vector<std::optional<HitRecord>> wrong(3);
  EXPECT_THROW(m.scene.intersect(rays, wrong), std::invalid_argument);
  std::vector<std::optional<HitRecord>> some(rays.size());
  EXPECT_THROW(m.scene.intersect(rays, some, 3), std::invalid_argument);
}

TEST(SplatPretest, FloatTestNeverRejectsADoubleHit) {
  // The traversal's float pre-test (splat_inspect::may_hit) must be conservative: every (splat,
  // ray) pair hit_splat accepts passes, including grazing rays, rays from far away, disks behind
  // the origin with tnear < 0 just below their t, and a cloud far from the origin.
  Rng rng(48);
  for (const glm::dvec3 offset : {glm::dvec3(0.0), glm::dvec3(4e5, -3e5, 120.0)}) {
    std::vector<glm::dvec3> c, n;
    for (int i = 0; i < 400; ++i) {
      c.push_back(offset + rng.box(1.0) * glm::dvec3(1.0, 1.0, 0.05));
      n.push_back(glm::normalize(glm::dvec3(0, 0, 1) + 0.3 * rng.unit()));
    }
    const SplatCloud s = SplatCloud::build(c, n, {});
    int accepted = 0, rejected = 0;
    for (int k = 0; k < 20000; ++k) {
      const std::uint32_t i = rng.index(std::uint32_t(s.size()));
      const SplatCloud::Splat& sp = s.splat(i);
      const glm::dvec3 ni = inspect::disk(s, i).normal;
      // Aim at (or just beside) the disk, from near or far, down to grazing.
      const glm::dvec3 target = sp.centre + test::tangent_of(ni, rng.unit()) *
                                                (double(sp.radius) * rng.uniform(0.9, 1.1));
      const double dist = std::pow(10.0, rng.uniform(-3.0, 3.0));
      const double graze = std::pow(10.0, rng.uniform(-7.0, 0.0));
      glm::dvec3 dir = glm::normalize(test::tangent_of(ni, rng.unit()) + graze * ni);
      if (rng.uniform() < 0.5) dir = -dir;
      Ray ray{target - dist * dir, dir * rng.uniform(0.5, 3.0)};
      const double behind = rng.uniform();
      if (behind < 0.3) {
        ray.tnear = rng.uniform(0.0, 1.0) * dist / glm::length(ray.dir);
      } else if (behind < 0.5) {  // the disk behind the origin, tnear just below its t < 0
        ray.origin = target + dist * dir;
        ray.tnear = -dist / glm::length(ray.dir) * (1.0 + std::pow(10.0, rng.uniform(-7.0, -1.0)));
      }
      const std::optional<double> t = s.hit_splat(i, ray);
      const double tfar = t ? *t : rng.uniform(0.0, 2.0) * dist;
      float tfar_f = float(tfar);
      if (double(tfar_f) < tfar) tfar_f = std::nextafter(tfar_f, 1e30f);
      const bool pass = inspect::may_hit(s, i, ray, tfar_f);
      if (t) {
        ++accepted;
        ASSERT_TRUE(pass) << k << " t " << *t << " graze " << graze << " dist " << dist;
      } else {
        rejected += !pass;
      }
    }
    EXPECT_GT(accepted, 3000);
    EXPECT_GT(rejected, 3000);  // and it does reject
  }
}

TEST(SplatPretest, ClusterTestEqualsPerSplatTest) {
  // may_hit_cluster is may_hit in SIMD: bit k set iff may_hit(kClusterSize c + k) passes.
  Rng rng(49);
  std::vector<glm::dvec3> c, n;
  for (int i = 0; i < 403; ++i) {
    c.push_back(rng.box(1.0) * glm::dvec3(1.0, 1.0, 0.05));
    n.push_back(glm::normalize(glm::dvec3(0, 0, 1) + 0.3 * rng.unit()));
  }
  const SplatCloud s = SplatCloud::build(c, n, {});
  ASSERT_EQ(inspect::cluster_count(s),
            (s.size() + inspect::kClusterSize - 1) / inspect::kClusterSize);
  int passes = 0;
  for (int k = 0; k < 5000; ++k) {
    const std::size_t cl = rng.index(std::uint32_t(inspect::cluster_count(s)));
    const glm::dvec3 target = s.splat(cl * inspect::kClusterSize).centre;
    const glm::dvec3 dir = rng.unit();
    const Ray ray{target - 2.0 * dir + 0.02 * rng.unit(), dir};
    const float tfar = rng.uniform() < 0.5 ? 1e30f : float(rng.uniform(0.0, 4.0));
    const unsigned mask = inspect::may_hit_cluster(s, cl, ray, tfar);
    for (std::size_t j = 0; j < inspect::kClusterSize; ++j) {
      const bool want = j < inspect::cluster_size(s, cl) &&
                        inspect::may_hit(s, cl * inspect::kClusterSize + j, ray, tfar);
      ASSERT_EQ(bool(mask >> j & 1u), want) << k << " " << j;
      passes += want;
    }
  }
  EXPECT_GT(passes, 500);
}

}  // namespace
}  // namespace speclink
