#include "speclink/geometry/splat_cloud.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "geometry/geometry_test_util.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/splat_inspect.h"

namespace speclink {
namespace {

namespace inspect = splat_inspect;
using test::max_abs;
using test::Rng;
using test::sphere_splats;

class SplatSphere : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    splats_ = new SplatCloud(sphere_splats(20000, 21));
    scene_ = new Scene;
    scene_->add(*splats_, 3);
    scene_->commit();
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete splats_;
  }
  static SplatCloud* splats_;
  static Scene* scene_;
};
SplatCloud* SplatSphere::splats_ = nullptr;
Scene* SplatSphere::scene_ = nullptr;

TEST_F(SplatSphere, RadiiOverlapsAndThickness) {
  double r_mean = 0, h_mean = 0;
  for (std::size_t i = 0; i < splats_->size(); ++i) {
    const SplatCloud::Splat& s = splats_->splat(i);
    r_mean += s.radius;
    EXPECT_GT(s.radius, 0.0f);
    EXPECT_GE(splats_->reach(i), s.radius);
    EXPECT_LT(splats_->thickness(i), 0.03f);  // ~ 2 r_max^2 / R on the unit sphere
    h_mean += splats_->thickness(i);
  }
  // Every overlapping pair is in the rows: the cluster of j in the row of i's cluster (brute
  // force over a sample of splats i), and the rows list each cluster once, sorted.
  std::size_t row_entries = 0;
  for (std::size_t c = 0; c < inspect::cluster_count(*splats_); ++c) {
    const std::vector<std::uint32_t> row = inspect::neighbours(*splats_, c);
    row_entries += row.size();
    EXPECT_TRUE(std::is_sorted(row.begin(), row.end()));
    EXPECT_EQ(std::adjacent_find(row.begin(), row.end()), row.end());
    EXPECT_NE(std::find(row.begin(), row.end(), std::uint32_t(c)), row.end());
  }
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < splats_->size(); i += 97) {
    const SplatCloud::Splat& s = splats_->splat(i);
    const std::vector<std::uint32_t> row = inspect::neighbours(*splats_, i / inspect::kClusterSize);
    for (std::size_t j = 0; j < splats_->size(); ++j) {
      const SplatCloud::Splat& o = splats_->splat(j);
      if (!(glm::length(o.centre - s.centre) < double(s.radius) + double(o.radius))) continue;
      ++pairs;
      EXPECT_NE(std::find(row.begin(), row.end(), std::uint32_t(j / inspect::kClusterSize)),
                row.end())
          << i << " " << j;
    }
  }
  r_mean /= double(splats_->size());
  h_mean /= double(splats_->size());
  EXPECT_LT(h_mean, 0.3 * r_mean);
  std::printf(
      "mean radius %.4f, mean thickness %.4f, overlapping splats per sampled splat %.1f, "
      "neighbour clusters per cluster %.1f, %.1f bytes/splat\n",
      r_mean, h_mean, double(pairs) / double((splats_->size() + 96) / 97),
      double(row_entries) / double(inspect::cluster_count(*splats_)),
      double(splats_->memory_bytes()) / double(splats_->size()));
  // Spacing of 20000 points on the unit sphere ~ sqrt(4 pi / 20000) = 0.025.
  EXPECT_GT(r_mean, 0.03);
  EXPECT_LT(r_mean, 0.08);
  EXPECT_GT(double(pairs) / double((splats_->size() + 96) / 97), 8.0);
}

TEST_F(SplatSphere, ShadingDerivativeMatchesFiniteDifferences) {
  Rng rng(22);
  for (int k = 0; k < 500; ++k) {
    const std::uint32_t i = rng.index(std::uint32_t(splats_->size()));
    const SplatCloud::Splat& s = splats_->splat(i);
    const glm::dvec3 n = glm::normalize(glm::dvec3(s.normal));
    const glm::dvec3 u = test::tangent_of(n, rng.unit());
    const glm::dvec3 x =
        s.centre + rng.uniform(0.0, 0.7) * s.radius * test::tangent_of(n, rng.unit());
    HitRecord hit, a, b;
    splats_->shade(i, x, hit);
    EXPECT_LT(glm::length(hit.dn_dp * hit.ns), 1e-12);
    const double h = 1e-6 * s.radius;
    splats_->shade(i, x + h * u, a);
    splats_->shade(i, x - h * u, b);
    const glm::dvec3 fd = (a.ns - b.ns) / (2 * h), predicted = hit.dn_dp * u;
    EXPECT_LT(glm::length(fd - predicted), 1e-5 * (1 + glm::length(predicted))) << k;
    // The blend of the linear fields is close to the true normal and shape operator.
    EXPECT_LT(glm::length(hit.ns - glm::normalize(x)), 2e-3);
    const glm::dmat3 p = glm::dmat3(1.0) - glm::outerProduct(hit.ns, hit.ns);
    EXPECT_LT(max_abs(hit.dn_dp - p), 0.3) << k;
  }
}

TEST_F(SplatSphere, NoLeaksFromInside) {
  Rng rng(23);
  for (int k = 0; k < 20000; ++k) {
    const Ray ray{rng.unit() * rng.uniform(0.0, 0.9), rng.unit()};
    const std::optional<HitRecord> hit = scene_->intersect(ray);
    ASSERT_TRUE(hit) << k;
    EXPECT_NEAR(glm::length(hit->p), 1.0, 5e-3);
    EXPECT_GT(glm::dot(hit->ns, ray.dir), 0.0);
    EXPECT_EQ(hit->material_id, 3u);
    ASSERT_TRUE(scene_->occluded(ray));
  }
}

TEST_F(SplatSphere, SceneMatchesBruteForce) {
  Rng rng(24);
  for (int k = 0; k < 200; ++k) {
    const glm::dvec3 o = rng.unit() * rng.uniform(0.0, 3.0);
    const Ray ray{o, glm::normalize(rng.box(1.2) - o)};
    const std::optional<HitRecord> want = splats_->intersect_brute_force(ray);
    const std::optional<HitRecord> got = scene_->intersect(ray);
    ASSERT_EQ(got.has_value(), want.has_value()) << k;
    if (!got) continue;
    EXPECT_EQ(got->prim_id, want->prim_id);
    EXPECT_EQ(got->t, want->t);
    EXPECT_EQ(got->ns, want->ns);
  }
}

TEST_F(SplatSphere, NormalAndHitPointAreContinuousAcrossSplatBoundaries) {
  // Sweep parallel rays across the sphere in tiny steps: the splat that is hit changes many
  // times. On the disks themselves the per-splat normal jumps by ~ radius / R and the hit point
  // by ~ radius^2 / (2 R) where the nearest disk changes; on the smooth surface neither jumps.
  SplatOptions disk_options;
  disk_options.surface = SplatOptions::Surface::kDisks;
  Scene disks;
  disks.add(sphere_splats(20000, 21, disk_options), 3);
  disks.commit();
  Rng rng(25);
  double max_blend = 0, max_facet = 0, max_step_smooth = 0, max_step_disks = 0;
  int switches = 0;
  const double step = 2e-4;
  for (int line = 0; line < 20; ++line) {
    const glm::dvec3 d = rng.unit();
    const glm::dvec3 a = test::tangent_of(d, rng.unit()), b = glm::cross(d, a);
    const double y = rng.uniform(-0.5, 0.5);
    std::optional<HitRecord> prev, prev_disk;
    for (double x = -0.6; x <= 0.6; x += step) {
      const Ray ray{-3.0 * d + x * a + y * b, d};
      const std::optional<HitRecord> hit = scene_->intersect(ray);
      const std::optional<HitRecord> disk = disks.intersect(ray);
      ASSERT_TRUE(hit);
      ASSERT_TRUE(disk);
      if (prev) {
        max_blend = std::max(max_blend, glm::length(hit->ns - prev->ns));
        max_facet = std::max(max_facet, glm::length(disk->ng - prev_disk->ng));
        max_step_smooth = std::max(max_step_smooth, glm::length(hit->p - prev->p));
        max_step_disks = std::max(max_step_disks, glm::length(disk->p - prev_disk->p));
        switches += hit->prim_id != prev->prim_id;
      }
      prev = hit;
      prev_disk = disk;
    }
  }
  EXPECT_GT(switches, 1000);
  EXPECT_GT(max_facet, 0.02);
  std::printf(
      "max jump between rays 2e-4 apart: normal blended %.2e / per-disk %.2e; hit point "
      "smooth %.2e / disks %.2e\n",
      max_blend, max_facet, max_step_smooth, max_step_disks);
  // The smooth field changes by ~ step / R between samples.
  EXPECT_LT(max_blend, 0.03 * max_facet) << max_blend << " " << max_facet;
  // Hit points move by step / cos(incidence) <= 1.6 step here; the disks' jump more.
  EXPECT_LT(max_step_smooth, 1.7 * step);
  EXPECT_GT(max_step_disks, 2.0 * step);
}

TEST_F(SplatSphere, SmoothSurfaceIsSecondOrderCloseToTheSphere) {
  // Hits on the blended quadrics lie much closer to the sampled sphere than the disks do.
  SplatOptions disk_options;
  disk_options.surface = SplatOptions::Surface::kDisks;
  Scene disks;
  disks.add(sphere_splats(20000, 21, disk_options), 3);
  disks.commit();
  Rng rng(26);
  double smooth_max = 0, disk_max = 0;
  for (int k = 0; k < 2000; ++k) {
    const glm::dvec3 o = rng.unit() * 3.0;
    // Aimed inside the ball (|box corner| = 0.87): incidence cosines >= 0.5, no grazing rays
    // (those may cross a disk's rim outside the smooth surface; see SplatCloud::surface_hit).
    const Ray ray{o, glm::normalize(rng.box(0.5) - o)};
    const auto s = scene_->intersect(ray);
    const auto d = disks.intersect(ray);
    ASSERT_TRUE(s) << k;
    ASSERT_TRUE(d) << k;
    smooth_max = std::max(smooth_max, std::abs(glm::length(s->p) - 1.0));
    disk_max = std::max(disk_max, std::abs(glm::length(d->p) - 1.0));
    // ng is the smooth surface's normal there: close to the sphere's.
    EXPECT_GT(glm::dot(s->ng, glm::normalize(s->p)), 1.0 - 1e-6);
  }
  std::printf("max distance to the sphere: smooth %.2e, disks %.2e\n", smooth_max, disk_max);
  EXPECT_LT(smooth_max, 0.1 * disk_max);
}

TEST_F(SplatSphere, RaysLeavingTheSurfaceDoNotSelfHit) {
  Rng rng(26);
  int grazing = 0;
  for (int k = 0; k < 2000; ++k) {
    const glm::dvec3 o = rng.unit() * 3.0;
    const glm::dvec3 target = rng.unit() * rng.uniform(0.0, 0.9);
    const std::optional<HitRecord> hit = scene_->intersect({o, glm::normalize(target - o)});
    ASSERT_TRUE(hit);
    // Reflected about the shading normal, or any outward direction down to grazing.
    glm::dvec3 d = glm::normalize(rng.unit() + hit->ng * rng.uniform(0.0, 0.5));
    if (glm::dot(d, hit->ng) < 0) d = d - 2.0 * glm::dot(d, hit->ng) * hit->ng;
    grazing += glm::dot(d, hit->ng) < 0.05;
    EXPECT_FALSE(scene_->intersect({hit->p, d})) << k;
    EXPECT_FALSE(scene_->occluded({hit->p, d})) << k;
    // Continuing inwards: the far side, not a neighbour at t ~ 0.
    const glm::dvec3 in = -hit->ng;
    const std::optional<HitRecord> far = scene_->intersect({hit->p, in});
    ASSERT_TRUE(far) << k;
    EXPECT_GT(far->t, 1.9);
  }
  EXPECT_GT(grazing, 20);
}

TEST_F(SplatSphere, GrazingRaysFromOutside) {
  Rng rng(27);
  for (int k = 0; k < 2000; ++k) {
    const glm::dvec3 d = rng.unit();
    const glm::dvec3 a = test::tangent_of(d, rng.unit());
    const double b = rng.uniform(0.9, 0.995);  // impact parameter: passes through the sphere
    const std::optional<HitRecord> hit = scene_->intersect({-3.0 * d + b * a, d});
    ASSERT_TRUE(hit) << k;
    EXPECT_NEAR(glm::length(hit->p), 1.0, 5e-3);
    EXPECT_FALSE(scene_->intersect({-3.0 * d + 1.02 * a, d}));
  }
}

TEST(SplatSingle, ParallelAndSelfHitRays) {
  const std::vector<glm::dvec3> c{{0, 0, 0}}, n{{0, 0, 1}};
  const std::vector<double> r{1.0};
  const SplatCloud s = SplatCloud::build_with_radii(c, n, {}, r);
  Scene scene;
  scene.add(s);
  scene.commit();
  EXPECT_FALSE(scene.intersect({{-5, 0, 0}, {1, 0, 0}}));     // in the plane
  EXPECT_FALSE(scene.intersect({{-5, 0, 1e-6}, {1, 0, 0}}));  // parallel above it
  EXPECT_FALSE(scene.intersect({{0.2, 0, 0}, glm::normalize(glm::dvec3(1, 0, -1e-3))}));
  std::optional<HitRecord> hit = scene.intersect({{0.5, 0.2, 2}, {0, 0, -1}});
  ASSERT_TRUE(hit);
  EXPECT_DOUBLE_EQ(hit->t, 2.0);
  EXPECT_EQ(hit->ns, glm::dvec3(0, 0, 1));
  EXPECT_EQ(max_abs(hit->dn_dp), 0.0);
  // Grazing from above: still a hit, in double.
  hit = scene.intersect({{-3, 0, 1e-3}, glm::normalize(glm::dvec3(3, 0, -1e-3))});
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->p.x, 0.0, 1e-9);
  EXPECT_FALSE(scene.intersect({{1.01, 0, 1}, {0, 0, -1}}));  // outside the disk
}

TEST(SplatSingle, PrimIdIsTheInputIndex) {
  Rng rng(28);
  std::vector<glm::dvec3> c, n;
  for (int i = 0; i < 500; ++i) {
    c.push_back({rng.uniform(-1, 1), rng.uniform(-1, 1), 0.0});
    n.push_back({0, 0, 1});
  }
  const SplatCloud s = SplatCloud::build(c, n, {});
  // Small arrays too are aligned for their type (a cluster is two aligned 128-byte pairs of
  // lines).
  EXPECT_TRUE(inspect::aligned(s));
  std::vector<int> seen(c.size(), 0);
  for (std::size_t i = 0; i < s.size(); ++i) {
    ASSERT_LT(s.source(i), c.size());
    ++seen[s.source(i)];
    EXPECT_EQ(s.splat(i).centre, c[s.source(i)]);
    // The exact test's disk: the centre as a float offset, within an ulp of the extent (1).
    EXPECT_LT(glm::length(inspect::disk(s, i).centre - c[s.source(i)]), 2e-7);
  }
  for (int v : seen) EXPECT_EQ(v, 1);
  Scene scene;
  scene.add(s);
  scene.commit();
  for (std::size_t k = 0; k < 20; ++k) {  // straight down onto a centre: that splat or one
    const std::optional<HitRecord> hit = scene.intersect({c[k] + glm::dvec3(0, 0, 1), {0, 0, -1}});
    ASSERT_TRUE(hit);
    EXPECT_LT(glm::length(c[hit->prim_id] - c[k]), 0.5);
  }
}

// Two scans of a plane, registered 0.7 spacings apart (what merged range scans look like): the
// blended surface lies midway, half a layer gap below the top disks. Oblique rays cross it 2-4
// radii from their disk hit, outside the hit splat's ball: the Newton iteration has to move on
// to the splats whose balls it reaches, and still end on f = 0 and not on the disk.
TEST(SplatSmooth, ObliqueRaysFollowTheSurfaceAcrossSplats) {
  Rng rng(41);
  const double h = 0.02, gap = 0.7 * h;
  std::vector<glm::dvec3> c, n;
  for (int layer = 0; layer < 2; ++layer)
    for (int ix = -60; ix <= 60; ++ix)
      for (int iy = -60; iy <= 60; ++iy) {
        const double shift = layer * 0.5 * h;
        c.push_back({ix * h + shift + rng.uniform(-0.1, 0.1) * h,
                     iy * h + shift + rng.uniform(-0.1, 0.1) * h, layer ? -gap / 2 : gap / 2});
        n.push_back({0, 0, 1});
      }
  SplatCloud cloud = SplatCloud::build(c, n, {});
  const double r = cloud.splat(0).radius;
  ASSERT_LT(gap, 0.6 * r);  // the layers overlap: one blended sheet
  Scene scene;
  scene.add(cloud);
  scene.commit();
  int smooth = 0, near_mid = 0;
  const int rays = 2000;
  for (int k = 0; k < rays; ++k) {
    const double cos_t = rng.uniform(0.15, 0.3), phi = rng.uniform(0.0, 2.0 * std::numbers::pi);
    const double sin_t = std::sqrt(1.0 - cos_t * cos_t);
    const glm::dvec3 d(sin_t * std::cos(phi), sin_t * std::sin(phi), -cos_t);
    const glm::dvec3 target(rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), 0.0);
    const std::optional<HitRecord> hit = scene.intersect({target - 0.1 / cos_t * d, d});
    ASSERT_TRUE(hit) << k;
    const std::optional<double> f = cloud.implicit_brute_force(hit->p);
    ASSERT_TRUE(f) << k;
    // On the blended surface (to the solver's tolerance, 1e-13 r), not on the top disk
    // (f = +gap / 2 there).
    smooth += std::abs(*f) <= 1e-12 * r;
    near_mid += std::abs(hit->p.z) < 0.25 * gap;
    EXPECT_GT(glm::dot(hit->ng, glm::dvec3(0, 0, 1)), 0.9) << k;
  }
  std::printf("on the blended surface: %d of %d oblique rays\n", smooth, rays);
  EXPECT_GE(smooth, rays * 99 / 100);
  EXPECT_GE(near_mid, rays * 99 / 100);
}

// A knife edge (geometry_test_util.h) whose faces' disks overlap near the edge: the blended
// shading normal there can point to the other side of the geometric normal (ns . ng < 0), on
// the disks (ng = the hit disk's normal) as on the smooth surface (ng = grad f). The record
// stays exact there: ns unit, dn_dp tangent to ns and, along the plane of ng, the derivative
// of ns (the oblique projection of hit_record.h divides by ng . ns < 0).
TEST(SplatKnifeEdge, ShadingNormalOpposingTheGeometricNormalKeepsItsDerivative) {
  Rng rng(45);
  auto check = [](const SplatCloud& cloud, std::size_t i, const glm::dvec3& x, const HitRecord& hit,
                  const glm::dvec3& u) {
    EXPECT_NEAR(glm::length(hit.ns), 1.0, 1e-14);
    EXPECT_LT(glm::length(hit.dn_dp * hit.ns), 1e-12);
    EXPECT_LT(glm::length(glm::transpose(hit.dn_dp) * hit.ns), 1e-12);
    const double h = 1e-6 * cloud.splat(i).radius;
    HitRecord a, b;
    cloud.shade(i, x + h * u, a);
    cloud.shade(i, x - h * u, b);
    const glm::dvec3 fd = (a.ns - b.ns) / (2 * h), predicted = hit.dn_dp * u;
    EXPECT_LT(glm::length(fd - predicted), 1e-5 * (1 + glm::length(predicted)));
  };
  // On the disks: points of every disk.
  const SplatCloud disks = test::knife_edge_splats(SplatOptions::Surface::kDisks);
  int opposed = 0;
  for (std::size_t i = 0; i < disks.size(); ++i) {
    const SplatCloud::Splat& s = disks.splat(i);
    const glm::dvec3 n = glm::normalize(glm::dvec3(s.normal));
    for (int k = 0; k < 20; ++k) {
      const glm::dvec3 x =
          s.centre + rng.uniform(0.0, 0.7) * s.radius * test::tangent_of(n, rng.unit());
      HitRecord hit;
      disks.shade(i, x, hit);
      if (!(glm::dot(hit.ns, hit.ng) < 0.0)) continue;
      ++opposed;
      SCOPED_TRACE(i);
      check(disks, i, x, hit, test::tangent_of(hit.ng, rng.unit()));
    }
  }
  // On the smooth surface: ray hits near the edge, shaded by the splat they report.
  const SplatCloud smooth = test::knife_edge_splats(SplatOptions::Surface::kSmooth);
  std::vector<std::size_t> index(smooth.size());
  for (std::size_t i = 0; i < smooth.size(); ++i) index[smooth.source(i)] = i;
  Scene scene;
  scene.add(smooth);
  scene.commit();
  int opposed_smooth = 0, on_surface = 0;
  for (int k = 0; k < 4000; ++k) {
    const glm::dvec3 d = rng.unit(), aim(rng.uniform(-0.15, 0.0), rng.uniform(-0.8, 0.8), 0.0);
    const std::optional<HitRecord> hit = scene.intersect({aim - 3.0 * d, d});
    if (!hit || !(glm::dot(hit->ns, hit->ng) < 0.0)) continue;
    ++opposed_smooth;
    const std::size_t i = index[hit->prim_id];
    on_surface += std::abs(*smooth.implicit_brute_force(hit->p)) <= 1e-12 * smooth.splat(i).radius;
    SCOPED_TRACE(k);
    check(smooth, i, hit->p, *hit, test::tangent_of(hit->ng, rng.unit()));
  }
  std::printf("ns . ng < 0 at %d disk points, %d smooth hits (%d on f = 0)\n", opposed,
              opposed_smooth, on_surface);
  EXPECT_GE(opposed, 200);
  EXPECT_GE(opposed_smooth, 300);
  EXPECT_GE(on_surface, 30);  // the others are disk hits where Newton's method gave up
}

TEST(SplatSmooth, ImplicitFunctionIsTheWeightedDistance) {
  // Two parallel unit disks at z = +-0.1: f = (w1 (z - 0.1) + w2 (z + 0.1)) / (w1 + w2) with
  // w_j = (1 - rho^2 - (z - z_j)^2)^2, zero on the midplane; outside both balls no surface.
  const std::vector<glm::dvec3> c{{0, 0, 0.1}, {0, 0, -0.1}}, n{{0, 0, 1}, {0, 0, 1}};
  const std::vector<double> r{1.0, 1.0};
  const SplatCloud s = SplatCloud::build_with_radii(c, n, {}, r);
  EXPECT_NEAR(*s.implicit_brute_force({-0.5, 0.1, 0.0}), 0.0, 1e-16);
  const double rho2 = 0.13, z = 0.05;
  const double w1 = std::pow(1 - rho2 - 0.05 * 0.05, 2), w2 = std::pow(1 - rho2 - 0.15 * 0.15, 2);
  EXPECT_NEAR(*s.implicit_brute_force({0.3, 0.2, z}), (w1 * (z - 0.1) + w2 * (z + 0.1)) / (w1 + w2),
              1e-15);
  EXPECT_FALSE(s.implicit_brute_force({2.0, 0.0, 0.0}));
}

TEST(SplatSingle, BuildRejectsBadInput) {
  const std::vector<glm::dvec3> c{{0, 0, 0}, {1, 0, 0}}, n{{0, 0, 1}, {0, 0, 0}};
  EXPECT_THROW(SplatCloud::build(c, n, {}), std::invalid_argument);
  const std::vector<glm::dvec3> n1{{0, 0, 1}};
  EXPECT_THROW(SplatCloud::build(c, n1, {}), std::invalid_argument);
  const std::vector<glm::dvec3> n2{{0, 0, 1}, {0, 0, 2}};
  SplatOptions bad;
  bad.k = 0;
  EXPECT_THROW(SplatCloud::build(c, n2, {}, bad), std::invalid_argument);
  EXPECT_NO_THROW(SplatCloud::build(c, n2, {}));
}

// --- the cloud's own BVH (SplatCloud::bvh, closest_hit, occluded)

TEST(SplatEstimates, EstimatedNormalsCloseAJetSampledSphere) {
  std::vector<glm::dvec3> truth;
  const PointCloud cloud =
      sample_surface(Surface::sphere(1.0), 20000, 0.0, Density::kUniform, 31, &truth);
  NormalOptions options;
  options.k = 20;
  SurfaceEstimates est = estimate_normals(cloud, options);
  for (std::size_t i = 0; i < est.size(); ++i)  // orient outwards
    if (glm::dot(glm::dvec3(est.normal[i]), cloud.positions[i]) < 0) est.flip(i);
  const SplatCloud splats = SplatCloud::from_estimates(cloud, est);
  ASSERT_GT(splats.size(), 19900u);
  Scene scene;
  scene.add(splats);
  scene.commit();
  Rng rng(32);
  double max_err = 0;
  for (int k = 0; k < 5000; ++k) {
    const Ray ray{rng.unit() * rng.uniform(0.0, 0.9), rng.unit()};
    const std::optional<HitRecord> hit = scene.intersect(ray);
    ASSERT_TRUE(hit) << k;
    max_err = std::max(max_err, glm::length(hit->ns - glm::normalize(hit->p)));
  }
  EXPECT_LT(max_err, 1e-2);
}

}  // namespace
}  // namespace speclink
