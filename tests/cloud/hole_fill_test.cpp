// cloud/hole_fill.h: Poisson-based hole filling, on a unit sphere with a cap cut away.
#include "speclink/cloud/hole_fill.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <stdexcept>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/normals.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/geometry/scene.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink {
namespace {

struct Cloud {
  PointCloud cloud;
  SurfaceEstimates estimates;
};

// n samples of the unit sphere, those with z > z_cut dropped (below: z < -z_cut), jet normals
// oriented outward.
Cloud cut_sphere(std::size_t n, double z_cut, std::uint64_t seed, bool below = false) {
  const PointCloud s = sample_surface(Surface::sphere(1.0), n, 0.0, Density::kUniform, seed);
  Cloud c;
  for (const glm::dvec3& p : s.positions)
    if (below ? p.z >= -z_cut : p.z <= z_cut) c.cloud.positions.push_back(p);
  NormalOptions no;
  no.k = 16;
  c.estimates = estimate_normals(c.cloud, no);
  for (std::size_t i = 0; i < c.estimates.size(); ++i)
    if (glm::dot(glm::dvec3(c.estimates.normal[i]), c.cloud.positions[i]) < 0) c.estimates.flip(i);
  return c;
}

// Rays from random points within radius 0.5 in random directions that hit nothing.
int leaks(const PointCloud& cloud, const SurfaceEstimates& estimates, int rays,
          bool disks = false) {
  SplatOptions so;
  if (disks) so.surface = SplatOptions::Surface::kDisks;
  const SplatCloud splats = SplatCloud::from_estimates(cloud, estimates, so);
  Scene scene;
  scene.add(splats);
  scene.commit();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u;
  int missed = 0;
  for (int k = 0; k < rays; ++k) {
    const glm::dvec3 o =
        0.5 * std::cbrt(u(rng)) * glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    const glm::dvec3 d = glm::normalize(glm::dvec3(g(rng), g(rng), g(rng)));
    missed += !scene.intersect(Ray{o, d});
  }
  return missed;
}

TEST(HoleFill, ClosesACutSphereWithPointsOverTheCap) {
  const double z_cut = 0.6;
  const Cloud c = cut_sphere(20000, z_cut, 1);
  const std::size_t removed = 20000 - c.cloud.size();
  const HoleFill fill = fill_holes(c.cloud, c.estimates);
  std::printf("spacing %.4f, depth %d, mesh %zu vertices, %zu new points (%zu cut), %.2f s\n",
              fill.spacing, fill.depth, fill.mesh_vertices, fill.size(), removed, fill.seconds);
  EXPECT_NEAR(fill.spacing, std::sqrt(4.0 * M_PI / 20000.0), 0.3 * fill.spacing);
  ASSERT_EQ(fill.estimates.size(), fill.size());
  EXPECT_TRUE(fill.estimates.has_curvature());
  // About as many as were cut, all in the cap, on the sphere, facing out.
  EXPECT_GT(fill.size(), removed / 2);
  EXPECT_LT(fill.size(), 2 * removed);
  // Poisson's surface over a hole is smooth but not the sphere: over this cap (radius 0.8, height
  // 0.4) it runs up to 0.11 inside it, with normals up to 0.29 off.
  double worst_radius = 0.0, worst_normal = 0.0, mean_cos = 0.0;
  std::size_t outside_the_cap = 0;
  for (std::size_t i = 0; i < fill.size(); ++i) {
    const glm::dvec3 p = fill.positions[i];
    outside_the_cap += p.z < z_cut - 2.0 * fill.spacing;
    worst_radius = std::max(worst_radius, std::abs(glm::length(p) - 1.0));
    ASSERT_EQ(fill.estimates.status[i], EstimateStatus::kOk) << i;
    const glm::dvec3 n(fill.estimates.normal[i]);
    worst_normal = std::max(worst_normal, glm::length(n - glm::normalize(p)));
    mean_cos += glm::dot(n, glm::normalize(p)) / double(fill.size());
  }
  std::printf("worst |r - 1| %.4f, worst normal error %.4f, mean cosine %.4f\n", worst_radius,
              worst_normal, mean_cos);
  EXPECT_EQ(outside_the_cap, 0u);
  EXPECT_LT(worst_radius, 0.15);
  EXPECT_LT(worst_normal, 0.35);
  EXPECT_GT(mean_cos, 0.97);

  // Splats of the cloud alone leak through the cap; with the new points they do not.
  const int before = leaks(c.cloud, c.estimates, 20000);
  PointCloud closed = c.cloud;
  closed.positions.insert(closed.positions.end(), fill.positions.begin(), fill.positions.end());
  SurfaceEstimates closed_estimates = c.estimates;
  append(closed_estimates, fill.estimates);
  ASSERT_EQ(closed_estimates.size(), closed.size());
  const int after = leaks(closed, closed_estimates, 20000);
  const int after_disks = leaks(closed, closed_estimates, 20000, true);
  std::printf("leaks of 20000 rays: %d without the fill, %d with (%d on the disks)\n", before,
              after, after_disks);
  EXPECT_GT(before, 1000);  // the cap's solid angle, seen from within radius 0.5
  EXPECT_EQ(after, 0);
  EXPECT_EQ(after_disks, 0);
}

TEST(HoleFill, AHoleBelowTheCloudIsFilledToo) {
  // The cap cut from the bottom: the fill lies below the cloud's bounding box.
  const Cloud c = cut_sphere(20000, 0.6, 5, true);
  const std::size_t removed = 20000 - c.cloud.size();
  const HoleFill fill = fill_holes(c.cloud, c.estimates);
  EXPECT_GT(fill.size(), removed / 2);
  EXPECT_LT(fill.size(), 2 * removed);
  for (const glm::dvec3& p : fill.positions) ASSERT_LT(p.z, -0.6 + 2.0 * fill.spacing);
  PointCloud closed = c.cloud;
  closed.positions.insert(closed.positions.end(), fill.positions.begin(), fill.positions.end());
  SurfaceEstimates closed_estimates = c.estimates;
  append(closed_estimates, fill.estimates);
  EXPECT_EQ(leaks(closed, closed_estimates, 20000), 0);
}

TEST(HoleFill, AClosedSphereGetsNoPoints) {
  const Cloud c = cut_sphere(20000, 2.0, 2);
  const HoleFill fill = fill_holes(c.cloud, c.estimates);
  EXPECT_GT(fill.mesh_vertices, 1000u);
  EXPECT_LT(fill.size(), 20u);
}

TEST(HoleFill, PcaEstimatesGetFillWithoutCurvature) {
  Cloud c = cut_sphere(5000, 0.5, 3);
  NormalOptions no;
  no.method = NormalOptions::Method::kPca;
  no.k = 16;
  c.estimates = estimate_normals(c.cloud, no);
  for (std::size_t i = 0; i < c.estimates.size(); ++i)
    if (glm::dot(glm::dvec3(c.estimates.normal[i]), c.cloud.positions[i]) < 0) c.estimates.flip(i);
  const HoleFill fill = fill_holes(c.cloud, c.estimates);
  ASSERT_GT(fill.size(), 100u);
  EXPECT_FALSE(fill.estimates.has_curvature());
  SurfaceEstimates all = c.estimates;
  append(all, fill.estimates);
  EXPECT_EQ(all.size(), c.cloud.size() + fill.size());
  EXPECT_EQ(all.normal.size(), all.size());
}

TEST(HoleFill, AppendKeepsTheCloudConsistent) {
  Cloud c = cut_sphere(5000, 0.5, 7);
  const std::size_t n = c.cloud.size();
  c.cloud.normals.assign(n, glm::vec3(0, 0, 1));
  c.cloud.channels.push_back({"intensity", ScalarType::kFloat32, std::vector<double>(n, 7.0)});
  c.cloud.scans.push_back({"one.ply", Sensor{}, n});  // one scan: no scan_of_point
  const HoleFill fill = fill_holes(c.cloud, c.estimates);
  ASSERT_GT(fill.size(), 100u);
  PointCloud cloud = c.cloud;
  SurfaceEstimates estimates = c.estimates;
  append(cloud, estimates, fill);
  EXPECT_NO_THROW(cloud.check_consistent());
  ASSERT_EQ(cloud.size(), n + fill.size());
  ASSERT_EQ(estimates.size(), cloud.size());
  ASSERT_EQ(cloud.scans.size(), 2u);
  EXPECT_EQ(cloud.scans[1].source, "fill_holes");
  EXPECT_EQ(cloud.scans[1].point_count, fill.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const bool added = i >= n;
    ASSERT_EQ(cloud.scan_index(i), added ? 1u : 0u) << i;
    ASSERT_EQ(cloud.channels[0].values[i], added ? 0.0 : 7.0) << i;
    if (added) {
      ASSERT_EQ(cloud.positions[i], fill.positions[i - n]) << i;
      ASSERT_EQ(cloud.normals[i], fill.estimates.normal[i - n]) << i;
      ASSERT_EQ(estimates.normal[i], fill.estimates.normal[i - n]) << i;
    }
  }
  SurfaceEstimates shorter = c.estimates;
  shorter.status.pop_back();
  PointCloud again = c.cloud;
  EXPECT_THROW(append(again, shorter, fill), std::invalid_argument);
  EXPECT_EQ(again.size(), n);  // unchanged
}

TEST(HoleFill, AGivenDepthIsCappedTwoAboveTheAutomaticOne) {
  const Cloud c = cut_sphere(2000, 0.5, 6);
  const int automatic = fill_holes(c.cloud, c.estimates).depth;
  EXPECT_GE(automatic, 5);
  HoleFillOptions o;
  o.depth = 12;
  EXPECT_EQ(fill_holes(c.cloud, c.estimates, o).depth, automatic + 2);
  o.depth = 5;
  EXPECT_EQ(fill_holes(c.cloud, c.estimates, o).depth, 5);
}

TEST(HoleFill, RejectsBadInput) {
  const Cloud c = cut_sphere(2000, 0.5, 4);
  SurfaceEstimates shorter = c.estimates;
  shorter.status.pop_back();
  EXPECT_THROW(fill_holes(c.cloud, shorter), std::invalid_argument);
  HoleFillOptions o;
  o.depth = 13;
  EXPECT_THROW(fill_holes(c.cloud, c.estimates, o), std::invalid_argument);
  o = {};
  o.gap = 0.0;
  EXPECT_THROW(fill_holes(c.cloud, c.estimates, o), std::invalid_argument);
  o = {};
  o.k = 2;
  EXPECT_THROW(fill_holes(c.cloud, c.estimates, o), std::invalid_argument);
  // Too few points with a normal.
  SurfaceEstimates none = c.estimates;
  for (auto& s : none.status) s = EstimateStatus::kTooFewNeighbours;
  EXPECT_THROW(fill_holes(c.cloud, none), std::invalid_argument);
  // Estimates of different kinds do not append.
  NormalOptions no;
  no.method = NormalOptions::Method::kPca;
  no.k = 16;
  SurfaceEstimates pca = estimate_normals(c.cloud, no);
  SurfaceEstimates jet = c.estimates;
  EXPECT_THROW(append(jet, pca), std::invalid_argument);
}

}  // namespace
}  // namespace speclink
