#include "speclink/cloud/normals.h"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/local_fit.h"
#include "speclink/cloud/reference_surface.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/core/parallel.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
using Method = NormalOptions::Method;

struct Sample {
  PointCloud cloud;
  std::vector<glm::dvec3> normal, dir1;
  std::vector<double> k1, k2;
};

Sample sample(const Surface& s, std::size_t n, double noise = 0.0,
              Density density = Density::kUniform, std::uint64_t seed = 1) {
  Sample out;
  out.cloud = sample_surface(s, n, noise, density, seed, &out.normal, &out.k1, &out.k2, &out.dir1);
  return out;
}

bool finite(const glm::vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

// Every value is finite; entries without a valid estimate are exactly zero.
void expect_well_formed(const SurfaceEstimates& e) {
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_TRUE(finite(e.normal[i])) << i;
    ASSERT_TRUE(std::isfinite(e.variation[i])) << i;
    if (has_normal(e.status[i])) {
      ASSERT_NEAR(glm::length(e.normal[i]), 1.0f, 1e-5f) << i;
    } else {
      ASSERT_EQ(e.normal[i], glm::vec3(0.0f)) << i;
      ASSERT_EQ(e.variation[i], 0.0f) << i;
    }
    if (!e.has_curvature()) continue;
    ASSERT_TRUE(std::isfinite(e.k1[i]) && std::isfinite(e.k2[i]) && finite(e.dir1[i])) << i;
    for (float x : e.shape[i]) ASSERT_TRUE(std::isfinite(x)) << i;
    if (e.status[i] == EstimateStatus::kOk) {
      ASSERT_GE(e.k1[i], e.k2[i]) << i;
      const glm::mat3 s = e.shape_operator(i);
      ASSERT_LT(glm::length(s * e.normal[i]),
                1e-4f * (1.0f + std::abs(e.k1[i]) + std::abs(e.k2[i])))
          << i;
    } else {
      ASSERT_EQ(e.k1[i], 0.0f) << i;
      ASSERT_EQ(e.k2[i], 0.0f) << i;
      ASSERT_EQ(e.dir1[i], glm::vec3(0.0f)) << i;
      for (float x : e.shape[i]) ASSERT_EQ(x, 0.0f) << i;
    }
  }
}

// Orients estimate i like the truth; returns whether it was flipped.
void align(SurfaceEstimates& e, const std::vector<glm::dvec3>& truth) {
  for (std::size_t i = 0; i < e.size(); ++i)
    if (has_normal(e.status[i]) && glm::dot(glm::dvec3(e.normal[i]), truth[i]) < 0) e.flip(i);
}

double rms_angle_deg(const SurfaceEstimates& e, const std::vector<glm::dvec3>& truth) {
  double sum = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    double a = std::numbers::pi / 2;
    if (has_normal(e.status[i])) {
      const glm::dvec3 n(e.normal[i]);
      a = std::atan2(glm::length(glm::cross(n, truth[i])), std::abs(glm::dot(n, truth[i])));
    }
    sum += a * a;
  }
  return std::sqrt(sum / double(e.size())) * kDeg;
}

NormalOptions options(Method method, int k) {
  NormalOptions o;
  o.method = method;
  o.k = k;
  return o;
}

// --- surface samples: the ground truth itself

TEST(SurfaceSamples, DeterministicPerSeed) {
  const Surface t = Surface::torus();
  const PointCloud a = sample_surface(t, 1000, 0.01, Density::kUniform, 5);
  const PointCloud b = sample_surface(t, 1000, 0.01, Density::kUniform, 5);
  const PointCloud c = sample_surface(t, 1000, 0.01, Density::kUniform, 6);
  ASSERT_EQ(a.size(), 1000u);
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_NE(a.positions, c.positions);
  EXPECT_EQ(a.position_type, ScalarType::kFloat64);
  ASSERT_EQ(a.scans.size(), 1u);
  EXPECT_EQ(a.scans[0].sensor.kind, Sensor::Kind::kNone);
  EXPECT_THROW(sample_surface(Surface::sphere(-1), 10, 0, Density::kUniform, 1),
               std::invalid_argument);
  EXPECT_THROW(sample_surface(t, 10, -0.1, Density::kUniform, 1), std::invalid_argument);
}

// The truth is self-consistent: points on the surface, unit normals orthogonal to the surface,
// and S = k1 d1 d1^T + k2 d2 d2^T equal to the derivative of the exact normal field.
TEST(SurfaceSamples, TruthIsExactGeometry) {
  const Surface surfaces[] = {Surface::plane(),          Surface::sphere(0.8),
                              Surface::cylinder(0.6, 1), Surface::torus(2.0, 0.7),
                              Surface::paraboloid(1.5),  Surface::saddle(0.7)};
  for (const Surface& sf : surfaces) {
    SCOPED_TRACE(to_string(sf.kind));
    for (int trial = 0; trial < 50; ++trial) {
      const double s = 0.3 + 0.017 * trial * (sf.kind == Surface::Kind::kTorus ? 7 : 1);
      const double t = (sf.kind == Surface::Kind::kSphere ? 0.2 : -0.5) + 0.021 * trial;
      const SurfacePoint p = surface_point(sf, s, t);
      EXPECT_NEAR(glm::length(p.normal), 1.0, 1e-14);
      EXPECT_GE(p.k1, p.k2);
      const double eps = 1e-6;
      const SurfacePoint ps = surface_point(sf, s + eps, t), ms = surface_point(sf, s - eps, t);
      const SurfacePoint pt = surface_point(sf, s, t + eps), mt = surface_point(sf, s, t - eps);
      const glm::dvec3 xs = (ps.position - ms.position) / (2 * eps);
      const glm::dvec3 xt = (pt.position - mt.position) / (2 * eps);
      EXPECT_NEAR(glm::dot(xs, p.normal), 0.0, 1e-8);
      EXPECT_NEAR(glm::dot(xt, p.normal), 0.0, 1e-8);
      const glm::dvec3 d2 = glm::cross(p.normal, p.dir1);
      const glm::dmat3 shape =
          p.k1 * glm::outerProduct(p.dir1, p.dir1) + p.k2 * glm::outerProduct(d2, d2);
      EXPECT_NEAR(glm::length(shape * xs - (ps.normal - ms.normal) / (2 * eps)), 0.0, 1e-7);
      EXPECT_NEAR(glm::length(shape * xt - (pt.normal - mt.normal) / (2 * eps)), 0.0, 1e-7);
    }
  }
  // The closed forms the tests rely on.
  const SurfacePoint apex = surface_point(Surface::paraboloid(1.5), 0, 0);
  EXPECT_DOUBLE_EQ(apex.k1, -1.5);
  EXPECT_DOUBLE_EQ(apex.k2, -1.5);
  const SurfacePoint sp = surface_point(Surface::sphere(0.8), 1, 1);
  EXPECT_DOUBLE_EQ(sp.k1, 1.25);
  const SurfacePoint cy = surface_point(Surface::cylinder(0.5, 1), 1, 0.2);
  EXPECT_DOUBLE_EQ(cy.k1, 2.0);
  EXPECT_DOUBLE_EQ(cy.k2, 0.0);
  const SurfacePoint outer = surface_point(Surface::torus(2, 0.7), 0.4, 0.0);
  EXPECT_NEAR(outer.k1, 1 / 0.7, 1e-15);
  EXPECT_NEAR(outer.k2, 1 / 2.7, 1e-15);
  const SurfacePoint inner = surface_point(Surface::torus(2, 0.7), 0.4, std::numbers::pi);
  EXPECT_NEAR(inner.k2, -1 / 1.3, 1e-15);
  // Saddle z = c (x^2 - y^2) / 2: k1 = c along y, k2 = -c along x at the origin.
  const SurfacePoint saddle = surface_point(Surface::saddle(0.7), 0, 0);
  EXPECT_NEAR(saddle.k1, 0.7, 1e-15);
  EXPECT_NEAR(saddle.k2, -0.7, 1e-15);
  EXPECT_NEAR(std::abs(saddle.dir1.y), 1.0, 1e-15);
}

TEST(SurfaceSamples, AreaUniformAndNonUniformDensity) {
  // Torus: the outer half (cos t > 0) holds (pi R + 2 r) / (2 pi R) of the area.
  const Sample t = sample(Surface::torus(2, 0.7), 40000);
  std::size_t outer = 0;
  for (std::size_t i = 0; i < t.cloud.size(); ++i) {
    const glm::dvec3& p = t.cloud.positions[i];
    outer += std::hypot(p.x, p.y) > 2.0 ? 1 : 0;
  }
  const double want = (std::numbers::pi * 2.0 + 2 * 0.7) / (2 * std::numbers::pi * 2.0);
  EXPECT_NEAR(double(outer) / 40000, want, 0.01);
  // Sphere: z uniform in [-r, r] (Archimedes).
  const Sample s = sample(Surface::sphere(1), 40000);
  std::size_t cap = 0;
  for (const glm::dvec3& p : s.cloud.positions) cap += p.z > 0.5 ? 1 : 0;
  EXPECT_NEAR(double(cap) / 40000, 0.25, 0.01);
  // Non-uniform: density 0.1 + 0.9 x'^2 along x; the last tenth holds ~10x the first.
  const Sample pl = sample(Surface::plane(1), 40000, 0, Density::kNonUniform);
  std::size_t lo = 0, hi = 0;
  for (const glm::dvec3& p : pl.cloud.positions) lo += p.x<-0.8, hi += p.x> 0.8;
  EXPECT_GT(double(hi) / double(lo), 6.0);
  EXPECT_LT(double(hi) / double(lo), 9.0);  // integral ratio 0.1 + 0.9 (0.9^2 + ...) ~ 7.6
}

TEST(SurfaceSamples, NoiseIsAFractionOfTheDiagonal) {
  const Surface p = Surface::plane(1);
  EXPECT_NEAR(surface_bounds(p).diagonal(), std::sqrt(8.0), 1e-15);
  const Sample s = sample(p, 20000, 0.01);
  double sum2 = 0;
  for (const glm::dvec3& x : s.cloud.positions) sum2 += x.z * x.z;
  EXPECT_NEAR(std::sqrt(sum2 / 20000), 0.01 * std::sqrt(8.0), 0.03 * 0.01 * std::sqrt(8.0));
}

// --- estimation pipeline

// estimate_normals is exactly the local fits over each point's tree neighbourhood.
TEST(Normals, EqualsPerPointFits) {
  const Sample s = sample(Surface::torus(), 4000, 0.002, Density::kNonUniform);
  const KdTree tree(s.cloud.positions);
  for (const int k : {6, 16, 200}) {
    for (const double radius : {0.0, 0.3}) {
      NormalOptions o = options(Method::kJet, k);
      o.radius = radius;
      const SurfaceEstimates e = estimate_normals(s.cloud, o, &tree);
      std::vector<Neighbour> nb;
      std::vector<glm::dvec3> off;
      for (std::size_t i = 0; i < s.cloud.size(); ++i) {
        const glm::dvec3 q = s.cloud.positions[i];
        tree.hybrid(q, k, radius > 0 ? radius : INFINITY, nb);
        off.clear();
        for (const Neighbour& x : nb) off.push_back(s.cloud.positions[x.index] - q);
        const double res =
            8 * DBL_EPSILON * std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z)});
        const JetFit j = fit_jet(off, fit_pca(off, res));
        glm::dvec3 n = j.normal;
        double k1 = j.k1;
        if (n.z < 0) n = -n, k1 = -j.k2;
        ASSERT_EQ(e.k_used[i], nb.size()) << "k " << k << " point " << i;
        ASSERT_EQ(e.status[i], j.status);
        ASSERT_EQ(e.normal[i], glm::vec3(n)) << "k " << k << " point " << i;
        ASSERT_EQ(e.k1[i], float(k1));
      }
    }
  }
}

// Per-point sizes that vary inside every group of the shared candidate lists (GroupSearch: a
// member's expected k-th distance and reach scale with its own k), with and without a radius
// cap: every point's neighbourhood is still the tree's k nearest.
TEST(Normals, PerPointSizesEqualPerPointFits) {
  const Sample s = sample(Surface::torus(), 4000, 0.002, Density::kNonUniform);
  const KdTree tree(s.cloud.positions);
  std::vector<std::uint16_t> k(s.cloud.size());
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = std::uint16_t(33 + (i * 37) % 260);
  for (const double radius : {0.0, 0.3}) {
    NormalOptions o = options(Method::kJet, 0);
    o.radius = radius;
    const SurfaceEstimates e = estimate_normals(s.cloud, k, o, tree);
    std::vector<Neighbour> nb;
    std::vector<glm::dvec3> off;
    for (std::size_t i = 0; i < s.cloud.size(); ++i) {
      const glm::dvec3 q = s.cloud.positions[i];
      tree.hybrid(q, k[i], radius > 0 ? radius : INFINITY, nb);
      off.clear();
      for (const Neighbour& x : nb) off.push_back(s.cloud.positions[x.index] - q);
      const double res = 8 * DBL_EPSILON * std::max({std::abs(q.x), std::abs(q.y), std::abs(q.z)});
      const JetFit j = fit_jet(off, fit_pca(off, res));
      glm::dvec3 n = j.normal;
      if (n.z < 0) n = -n;
      ASSERT_EQ(e.k_used[i], nb.size()) << "radius " << radius << " point " << i;
      ASSERT_EQ(e.status[i], j.status) << "radius " << radius << " point " << i;
      ASSERT_LT(glm::length(glm::dvec3(e.normal[i]) - n), 1e-6)
          << "radius " << radius << " point " << i;
    }
  }
}

TEST(Normals, SphereCurvatureIsOneOverRadius) {
  const double r = 0.5;
  Sample s = sample(Surface::sphere(r), 20000);
  SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 16));
  expect_well_formed(e);
  EXPECT_EQ(e.status_counts()[0], e.size());
  align(e, s.normal);
  double worst = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    worst = std::max({worst, std::abs(e.k1[i] * r - 1), std::abs(e.k2[i] * r - 1)});
    const glm::dmat3 want = (glm::dmat3(1.0) - glm::outerProduct(s.normal[i], s.normal[i])) / r;
    const glm::mat3 got = e.shape_operator(i);
    for (int c = 0; c < 3; ++c)
      for (int j = 0; j < 3; ++j) ASSERT_NEAR(got[c][j], want[c][j], 0.05 / r) << i;
  }
  EXPECT_LT(worst, 0.05);  // relative, worst point
  EXPECT_LT(rms_angle_deg(e, s.normal), 0.01);
}

TEST(Normals, CylinderCurvatureAndAxisDirection) {
  const double r = 0.5;
  Sample s = sample(Surface::cylinder(r, 1.0), 20000);
  SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 16));
  expect_well_formed(e);
  align(e, s.normal);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    if (std::abs(s.cloud.positions[i].z) > 0.8) continue;  // away from the open ends
    ++checked;
    ASSERT_NEAR(e.k1[i], 1 / r, 0.02 / r) << i;
    ASSERT_NEAR(e.k2[i], 0.0, 0.02 / r) << i;
    // The zero curvature runs along the axis.
    ASSERT_GT(std::abs(e.dir2(i).z), 0.99f) << i;
    ASSERT_LT(std::abs(e.dir1[i].z), 0.15f) << i;
  }
  EXPECT_GT(checked, 15000u);
}

TEST(Normals, SaddleSignsAndPlane) {
  Sample s = sample(Surface::saddle(1.0, 1.0), 20000);
  const SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 16));
  expect_well_formed(e);
  // The canonical hemisphere (+z) is the saddle's own orientation.
  std::size_t near_origin = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_GT(glm::dot(glm::dvec3(e.normal[i]), s.normal[i]), 0.99);
    const glm::dvec3& p = s.cloud.positions[i];
    if (std::hypot(p.x, p.y) > 0.1) continue;
    ++near_origin;
    EXPECT_GT(e.k1[i], 0.0f);
    EXPECT_LT(e.k2[i], 0.0f);
    EXPECT_NEAR(e.k1[i], s.k1[i], 0.03);
    EXPECT_NEAR(e.k2[i], s.k2[i], 0.03);
    EXPECT_NEAR(e.mean_curvature(i), 0.0, 0.03);
  }
  EXPECT_GT(near_origin, 100u);

  const Sample plane = sample(Surface::plane(1.0), 5000);
  const SurfaceEstimates ep = estimate_normals(plane.cloud, options(Method::kJet, 16));
  expect_well_formed(ep);
  for (std::size_t i = 0; i < ep.size(); ++i) {
    ASSERT_EQ(ep.status[i], EstimateStatus::kOk);
    ASSERT_EQ(ep.normal[i], glm::vec3(0, 0, 1));
    ASSERT_EQ(ep.k1[i], 0.0f);
    ASSERT_EQ(ep.k2[i], 0.0f);
    ASSERT_LT(ep.variation[i], 1e-12f);
  }
}

TEST(Normals, ParaboloidAtApex) {
  // z = c (x^2 + y^2) / 2 with the +z normal curves towards the normal: k1 = k2 = -c.
  const double c = 2.0;
  const Sample s = sample(Surface::paraboloid(c, 0.5), 20000);
  const SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 16));
  expect_well_formed(e);
  std::size_t apex = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    const glm::dvec3& p = s.cloud.positions[i];
    if (std::hypot(p.x, p.y) > 0.02) continue;
    ++apex;
    EXPECT_NEAR(e.k1[i], -c, 0.01 * c);
    EXPECT_NEAR(e.k2[i], -c, 0.01 * c);
    EXPECT_NEAR(e.gaussian_curvature(i), c * c, 0.03 * c * c);
  }
  EXPECT_GT(apex, 5u);
}

// The brief's accuracy target: 50,000-point torus, noise-free, k = 16, jet.
TEST(Normals, TorusAccuracyAtK16) {
  Sample s = sample(Surface::torus(2.0, 0.7), 50000);
  SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 16));
  expect_well_formed(e);
  EXPECT_LE(rms_angle_deg(e, s.normal), 0.02);
  align(e, s.normal);
  double sum = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    const double h = e.mean_curvature(i), want = 0.5 * (s.k1[i] + s.k2[i]);
    const double rel = (h - want) / std::max(std::abs(s.k1[i]), std::abs(s.k2[i]));
    sum += rel * rel;
  }
  EXPECT_LE(std::sqrt(sum / double(e.size())), 0.005);
  // PCA is biased by curvature: about 0.8 degrees here, like PCL's estimator.
  const SurfaceEstimates p = estimate_normals(s.cloud, options(Method::kPca, 16));
  EXPECT_NEAR(rms_angle_deg(p, s.normal), 0.78, 0.05);
  EXPECT_FALSE(p.has_curvature());
}

TEST(Normals, DegenerateNeighbourhoodsAreFlagged) {
  auto run = [](std::vector<glm::dvec3> points, Method m, int k) {
    PointCloud c;
    c.positions = std::move(points);
    SurfaceEstimates e = estimate_normals(c, options(m, k));
    expect_well_formed(e);
    return e;
  };
  // All coincident.
  for (Method m : {Method::kPca, Method::kJet}) {
    const SurfaceEstimates e = run(std::vector<glm::dvec3>(12, glm::dvec3(1, 2, 3)), m, 8);
    for (std::size_t i = 0; i < e.size(); ++i)
      EXPECT_EQ(e.status[i], EstimateStatus::kCoincidentPoints);
  }
  // Collinear.
  std::vector<glm::dvec3> line;
  for (int i = 0; i < 30; ++i) line.push_back(glm::dvec3(0.1 * i, 0.2 * i, -0.05 * i));
  for (Method m : {Method::kPca, Method::kJet}) {
    const SurfaceEstimates e = run(line, m, 8);
    for (std::size_t i = 0; i < e.size(); ++i) EXPECT_EQ(e.status[i], EstimateStatus::kCollinear);
  }
  // Two points.
  const SurfaceEstimates two = run({{0, 0, 0}, {1, 0, 0}}, Method::kJet, 16);
  EXPECT_EQ(two.status[0], EstimateStatus::kTooFewNeighbours);
  EXPECT_EQ(two.status[1], EstimateStatus::kTooFewNeighbours);
  EXPECT_EQ(two.k_used[0], 2);
  // k > N: five coplanar points are enough for PCA, not for the quadric.
  const std::vector<glm::dvec3> five = {
      {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0.5, 0}, {0.3, -1, 0}};
  const SurfaceEstimates pca = run(five, Method::kPca, 16);
  const SurfaceEstimates jet = run(five, Method::kJet, 16);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(pca.status[i], EstimateStatus::kOk);
    EXPECT_EQ(pca.k_used[i], 5);
    EXPECT_EQ(pca.normal[i], glm::vec3(0, 0, 1));
    EXPECT_EQ(jet.status[i], EstimateStatus::kIllConditionedFit);
    EXPECT_EQ(jet.normal[i], glm::vec3(0, 0, 1));  // PCA's
  }
  // Empty and single-point clouds.
  EXPECT_EQ(run({}, Method::kJet, 16).size(), 0u);
  EXPECT_EQ(run({{1, 1, 1}}, Method::kJet, 16).status[0], EstimateStatus::kTooFewNeighbours);
  // A duplicate cluster inside a good cloud: the cluster is flagged, its surroundings not.
  Sample s = sample(Surface::plane(1), 2000);
  for (int i = 0; i < 20; ++i) s.cloud.positions.push_back({5, 5, 5});
  const SurfaceEstimates mixed = estimate_normals(s.cloud, options(Method::kJet, 10));
  expect_well_formed(mixed);
  for (std::size_t i = 0; i < 2000; ++i) EXPECT_EQ(mixed.status[i], EstimateStatus::kOk);
  for (std::size_t i = 2000; i < 2020; ++i)
    EXPECT_EQ(mixed.status[i], EstimateStatus::kCoincidentPoints);
  // Automatic scales on degenerate input too.
  const SurfaceEstimates auto_line = run(line, Method::kJet, 0);
  for (std::size_t i = 0; i < auto_line.size(); ++i)
    EXPECT_EQ(auto_line.status[i], EstimateStatus::kCollinear);
}

TEST(Normals, FarFromOriginGivesTheSameNormals) {
  const Sample s = sample(Surface::torus(), 10000, 0.001);
  PointCloud far = s.cloud;
  for (glm::dvec3& p : far.positions) p += glm::dvec3(1e6, 1e6, 1e6);
  for (Method m : {Method::kPca, Method::kJet}) {
    const SurfaceEstimates a = estimate_normals(s.cloud, options(m, 16));
    SurfaceEstimates b = estimate_normals(far, options(m, 16));
    std::size_t same_neighbourhood = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a.status[i], b.status[i]);
      if (glm::dot(a.normal[i], b.normal[i]) < 0) b.flip(i);  // only near n.z = 0
      const double d = glm::length(glm::dvec3(a.normal[i]) - glm::dvec3(b.normal[i]));
      ASSERT_LT(d, 1e-6) << i;
      ++same_neighbourhood;
      if (m == Method::kJet) {
        ASSERT_NEAR(a.k1[i], b.k1[i], 1e-4 * (1 + std::abs(a.k1[i])));
        ASSERT_NEAR(a.k2[i], b.k2[i], 1e-4 * (1 + std::abs(a.k2[i])));
      }
    }
    EXPECT_EQ(same_neighbourhood, a.size());
  }
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(Normals, BitwiseIdenticalForAnyThreadCount) {
  const Sample s = sample(Surface::torus(), 20000, 0.002, Density::kNonUniform);
  for (const int k : {16, 200, 0}) {
    SurfaceEstimates one, two;
    {
      ThreadLimit limit(1);
      one = estimate_normals(s.cloud, options(Method::kJet, k));
    }
    {
      ThreadLimit limit(2);
      two = estimate_normals(s.cloud, options(Method::kJet, k));
    }
    EXPECT_TRUE(same_bits(one.normal, two.normal)) << "k " << k;
    EXPECT_TRUE(same_bits(one.variation, two.variation));
    EXPECT_TRUE(same_bits(one.k1, two.k1));
    EXPECT_TRUE(same_bits(one.k2, two.k2));
    EXPECT_TRUE(same_bits(one.dir1, two.dir1));
    EXPECT_TRUE(same_bits(one.shape, two.shape));
    EXPECT_TRUE(same_bits(one.status, two.status));
    EXPECT_TRUE(same_bits(one.k_used, two.k_used));
  }
}

TEST(Normals, FlipReversesCurvatureConsistently) {
  const Sample s = sample(Surface::torus(), 3000);
  SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 16));
  const SurfaceEstimates before = e;
  for (std::size_t i = 0; i < e.size(); ++i) {
    e.flip(i);
    ASSERT_EQ(e.normal[i], -before.normal[i]);
    ASSERT_EQ(e.k1[i], -before.k2[i]);
    ASSERT_EQ(e.k2[i], -before.k1[i]);
    ASSERT_GE(e.k1[i], e.k2[i]);
    ASSERT_NEAR(glm::length(e.dir1[i] - before.dir2(i)), 0.0f, 1e-6f);
    ASSERT_NEAR(glm::length(e.dir2(i) - before.dir1[i]), 0.0f, 1e-6f);
    const glm::mat3 sa = e.shape_operator(i), sb = before.shape_operator(i);
    for (int c = 0; c < 3; ++c)
      for (int j = 0; j < 3; ++j) ASSERT_EQ(sa[c][j], -sb[c][j]);
    // S d = k d for the new directions too.
    ASSERT_NEAR(glm::length(sa * e.dir1[i] - e.k1[i] * e.dir1[i]), 0.0f, 1e-4f);
  }
  for (std::size_t i = 0; i < e.size(); ++i) e.flip(i);
  EXPECT_TRUE(same_bits(e.normal, before.normal));
  EXPECT_TRUE(same_bits(e.k1, before.k1));
}

TEST(Normals, RadiusCapsNeighbourhoods) {
  const Sample s = sample(Surface::plane(1), 10000);
  NormalOptions o = options(Method::kJet, 64);
  o.radius = 0.03;  // ~ 7 neighbours at this density
  const SurfaceEstimates e = estimate_normals(s.cloud, o);
  std::size_t capped = 0;
  for (std::size_t i = 0; i < e.size(); ++i) capped += e.k_used[i] < 64;
  EXPECT_EQ(capped, e.size());
  expect_well_formed(e);
}

TEST(Normals, RejectsBadArguments) {
  const Sample s = sample(Surface::plane(1), 100);
  EXPECT_THROW(estimate_normals(s.cloud, options(Method::kJet, -1)), std::invalid_argument);
  EXPECT_THROW(estimate_normals(s.cloud, options(Method::kJet, 70000)), std::invalid_argument);
  NormalOptions o = options(Method::kJet, 8);
  o.radius = std::nan("");
  EXPECT_THROW(estimate_normals(s.cloud, o), std::invalid_argument);
  const KdTree wrong(std::vector<glm::dvec3>(5, glm::dvec3(0.0)));
  EXPECT_THROW(estimate_normals(s.cloud, options(Method::kJet, 8), &wrong), std::invalid_argument);
  o = options(Method::kJet, 0);
  o.scale.k_max = 2;
  EXPECT_THROW(estimate_normals(s.cloud, o), std::invalid_argument);
}

// --- automatic scale selection

// The brief's target: with default settings (k = 0), noisy clouds come out at least as
// accurate as with the best single k from {8, ..., 256}, for each method.
TEST(NormalsAutoScale, AtLeastAsGoodAsTheBestFixedK) {
  struct Case {
    Surface surface;
    double noise;
  };
  const Case cases[] = {{Surface::torus(2.0, 0.7), 0.00125},
                        {Surface::torus(2.0, 0.7), 0.006},
                        {Surface::sphere(1.0), 0.00125},
                        {Surface::sphere(1.0), 0.006}};
  for (const Case& c : cases) {
    const Sample s = sample(c.surface, 20000, c.noise);
    const KdTree tree(s.cloud.positions);
    for (Method m : {Method::kJet, Method::kPca}) {
      double best = 1e9;
      int best_k = 0;
      for (int k : {8, 16, 32, 64, 128, 256}) {
        const double err = rms_angle_deg(estimate_normals(s.cloud, options(m, k), &tree), s.normal);
        if (err < best) best = err, best_k = k;
      }
      const SurfaceEstimates e = estimate_normals(s.cloud, options(m, 0), &tree);
      const double err = rms_angle_deg(e, s.normal);
      double mean_k = 0;
      for (std::uint16_t k : e.k_used) mean_k += k;
      mean_k /= double(e.size());
      SCOPED_TRACE(::testing::Message()
                   << to_string(c.surface.kind) << " noise " << c.noise
                   << (m == Method::kJet ? " jet" : " pca") << ": auto " << err << " deg (mean k "
                   << mean_k << "), best fixed k " << best_k << " " << best << " deg");
      EXPECT_LE(err, best);
      std::printf("  %-6s noise %.5f %s: auto %.4f deg (mean k %.0f), best fixed k=%d %.4f deg\n",
                  std::string(to_string(c.surface.kind)).c_str(), c.noise,
                  m == Method::kJet ? "jet" : "pca", err, mean_k, best_k, best);
      expect_well_formed(e);
    }
  }
}

// `speclink accuracy`'s raw-scan case: the ten Stanford bunny scans, each estimated alone, scored
// on their points within 1 mm of the zipper reconstruction against its interpolated normals
// (RMS, pooled). The default is at least as accurate as the best of k = 16 ... 128 (8 and 256
// are far behind on these scans).
TEST(NormalsAutoScale, RawScansAtLeastAsGoodAsTheBestFixedK) {
  std::vector<glm::uvec3> triangles;
  PointCloud mesh =
      read_ply(test::data_dir() / "stanford-bunny" / "reconstruction" / "bun_zipper.ply", {},
               nullptr, &triangles);
  const ReferenceSurface reference(std::move(mesh.positions), std::move(triangles), 0.001);
  const PointCloud merged = read_cloud(test::data_dir() / "stanford-bunny" / "scans" / "bun.conf");
  ASSERT_EQ(merged.scans.size(), 10u);
  std::vector<PointCloud> scans(merged.scans.size());
  std::vector<std::vector<glm::dvec3>> truth(scans.size());
  std::vector<std::vector<bool>> scored(scans.size());
  for (std::size_t i = 0; i < merged.size(); ++i) {
    const std::size_t s = merged.scan_index(i);
    const auto c = reference.closest(merged.positions[i]);
    scans[s].positions.push_back(merged.positions[i]);
    truth[s].push_back(c ? c->normal : glm::dvec3(0.0));
    scored[s].push_back(c.has_value());
  }
  const std::vector<int> ks = {0, 16, 32, 64, 128};
  std::vector<double> sum(ks.size(), 0.0);
  std::size_t count = 0;
  for (std::size_t s = 0; s < scans.size(); ++s) {
    const KdTree tree(scans[s].positions);
    for (std::size_t j = 0; j < ks.size(); ++j) {
      const SurfaceEstimates e = estimate_normals(scans[s], options(Method::kJet, ks[j]), &tree);
      for (std::size_t i = 0; i < e.size(); ++i) {
        if (!scored[s][i]) continue;
        ASSERT_TRUE(has_normal(e.status[i]));
        const double c = std::min(1.0, std::abs(glm::dot(glm::dvec3(e.normal[i]), truth[s][i])));
        const double deg = std::acos(c) * kDeg;
        sum[j] += deg * deg;
        count += j == 0;
      }
    }
  }
  ASSERT_GT(count, 300000u);
  const double automatic = std::sqrt(sum[0] / double(count));
  double best = 1e9;
  int best_k = 0;
  for (std::size_t j = 1; j < ks.size(); ++j) {
    const double rms = std::sqrt(sum[j] / double(count));
    std::printf("  raw scans: k = %d %.4f deg\n", ks[j], rms);
    if (rms < best) best = rms, best_k = ks[j];
  }
  std::printf("  raw scans: auto %.4f deg, best fixed k = %d %.4f deg\n", automatic, best_k, best);
  EXPECT_LE(automatic, best);
}

// A depth camera's view of a table: 320 x 240 pixels (focal length 285 px, baseline 7.5 cm,
// Kinect's geometry at half its resolution), a plane 1.2 m away tilted 50 degrees from the line
// of sight, depth from disparity rounded to 1/8 pixel as the sensor stores it, with
// `disparity_noise` pixels of noise before the rounding. Returns the points and the plane's normal.
std::vector<glm::dvec3> depth_camera_plane(double disparity_noise, glm::dvec3& normal) {
  const double f = 285.0, bf = 0.075 * f, tilt = 50.0 / kDeg;
  normal = glm::dvec3(0.0, -std::sin(tilt), -std::cos(tilt));
  const double offset = 1.2 * normal.z;  // the plane through (0, 0, 1.2)
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0.0, disparity_noise);
  std::vector<glm::dvec3> points;
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x) {
      const glm::dvec3 ray((x - 159.5) / f, (y - 119.5) / f, 1.0);
      const double z = offset / glm::dot(ray, normal);
      const double disparity = std::round((bf / z + noise(rng)) * 8.0) / 8.0;
      const double zq = bf / disparity;
      if (zq > 0.4 && zq < 4.0)
        points.push_back(glm::dvec3(glm::vec3(ray * zq)));  // float, as stored
    }
  return points;
}

// On depth levels (depth_step in scale_selection.cpp) the terraces' steps read as curvature
// and third-order terms; the default tells them from a surface's by their coherence across seeds
// and counts the rounding as noise, so on a plane it takes large neighbourhoods: at least as
// accurate as the best fixed k of 16 ... 256 on bare levels (a neighbourhood within a terrace or
// two fits it exactly) and on levels dithered by 0.1 pixel of noise.
TEST(NormalsAutoScale, DepthCameraPlane) {
  for (double disparity_noise : {0.1, 0.0}) {
    glm::dvec3 normal;
    PointCloud cloud;
    cloud.positions = depth_camera_plane(disparity_noise, normal);
    const KdTree tree(cloud.positions);
    auto rms = [&](const SurfaceEstimates& e) {
      double sum = 0.0;
      for (std::size_t i = 0; i < e.size(); ++i) {
        const double c = std::min(1.0, std::abs(glm::dot(glm::dvec3(e.normal[i]), normal)));
        sum += std::acos(c) * kDeg * std::acos(c) * kDeg;
      }
      return std::sqrt(sum / double(e.size()));
    };
    double best = 1e9;
    for (int k : {16, 64, 256})
      best = std::min(best, rms(estimate_normals(cloud, options(Method::kJet, k), &tree)));
    const SurfaceEstimates e = estimate_normals(cloud, options(Method::kJet, 0), &tree);
    EXPECT_GT(e.depth_levels, 0.9);  // the plane's seeds, bar the far rows' single terraces
    const double automatic = rms(e);
    std::printf("  depth camera plane, disparity noise %.1f: auto %.4f deg, best fixed %.4f\n",
                disparity_noise, automatic, best);
    SCOPED_TRACE(::testing::Message() << "disparity noise " << disparity_noise << ": auto "
                                      << automatic << " deg, best fixed k " << best << " deg");
    EXPECT_LE(automatic, best);
  }
}

// A depth frame moved (as a scene's transform moves it) is on levels in its file's z: with
// NormalOptions::file_from_cloud the default finds the same levels and the same normals (turned)
// as accurate as in the camera's frame; without it the moved z repeats nowhere.
TEST(NormalsAutoScale, DepthLevelsAreTheFilesZ) {
  glm::dvec3 normal;
  PointCloud camera;
  camera.positions = depth_camera_plane(0.1, normal);
  const glm::dmat3 turn = glm::dmat3(glm::rotate(glm::dmat4(1.0), 2.1, glm::dvec3(-1.0, 0.2, 0.1)));
  const glm::dvec3 offset(0.3, -1.7, 0.46);
  PointCloud moved;
  for (const glm::dvec3& p : camera.positions) moved.positions.push_back(turn * p + offset);
  NormalOptions o = options(Method::kJet, 0);
  const SurfaceEstimates in_camera = estimate_normals(camera, o);
  const SurfaceEstimates unknown = estimate_normals(moved, o);
  o.file_from_cloud = glm::dmat4(glm::transpose(turn));
  o.file_from_cloud[3] = glm::dvec4(-(glm::transpose(turn) * offset), 1.0);
  const SurfaceEstimates in_file = estimate_normals(moved, o);
  auto rms = [&](const SurfaceEstimates& e, const glm::dvec3& truth) {
    double sum = 0.0;
    for (std::size_t i = 0; i < e.size(); ++i) {
      const double c = std::min(1.0, std::abs(glm::dot(glm::dvec3(e.normal[i]), truth)));
      sum += std::acos(c) * kDeg * std::acos(c) * kDeg;
    }
    return std::sqrt(sum / double(e.size()));
  };
  const double camera_rms = rms(in_camera, normal), file_rms = rms(in_file, turn * normal),
               unknown_rms = rms(unknown, turn * normal);
  SCOPED_TRACE(::testing::Message()
               << "RMS deg: camera's frame " << camera_rms << ", moved " << file_rms
               << ", moved without the file's frame " << unknown_rms);
  // The seeds follow a space-filling curve through the positions, so the moved cloud's differ.
  EXPECT_GT(in_camera.depth_levels, 0.9);
  EXPECT_NEAR(in_file.depth_levels, in_camera.depth_levels, 0.01);
  EXPECT_LT(unknown.depth_levels, 0.01);
  EXPECT_NEAR(file_rms, camera_rms, 0.03 * camera_rms);
  EXPECT_GT(unknown_rms, 1.05 * file_rms);  // 1.07 against 0.98 deg
}

// A depth camera's view of a small sphere (radius 2 cm) or a cylinder along y (radius 1.5 cm),
// centred 0.5 m away: 640 x 480 pixels (focal length 570 px, baseline 7.5 cm), disparity rounded
// to 1/8 pixel after `disparity_noise` pixels of Gaussian noise, averaged over 3 x 3 pixels where
// `correlated` (as block matching correlates it). The surface's points facing the camera (|n.z| >
// 0.2), with their normals.
std::vector<glm::dvec3> depth_camera_curve(bool sphere, double disparity_noise, bool correlated,
                                           std::vector<glm::dvec3>& normals) {
  constexpr int kW = 640, kH = 480;
  const double f = 570.0, bf = 0.075 * f, radius = sphere ? 0.02 : 0.015;
  const glm::dvec3 centre(0.0, 0.0, 0.5);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> white((kW + 2) * (kH + 2));
  for (double& w : white) w = g(rng);
  std::vector<glm::dvec3> points;
  normals.clear();
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const glm::dvec3 ray((x - 0.5 * (kW - 1)) / f, (y - 0.5 * (kH - 1)) / f, 1.0);
      // The nearest root of |t ray - centre|^2 = radius^2 (the cylinder: in x and z only).
      const glm::dvec3 mask = sphere ? glm::dvec3(1.0) : glm::dvec3(1.0, 0.0, 1.0);
      const glm::dvec3 d = ray * mask, c = centre * mask;
      const double a = glm::dot(d, d), b = glm::dot(d, c),
                   disc = b * b - a * (glm::dot(c, c) - radius * radius);
      if (disc <= 0.0) continue;
      const double t = (b - std::sqrt(disc)) / a;
      const glm::dvec3 n = glm::normalize((t * ray - centre) * mask);
      if (std::abs(n.z) <= 0.2) continue;
      double e = white[(y + 1) * (kW + 2) + x + 1];
      if (correlated) {
        e = 0.0;
        for (int dy = 0; dy < 3; ++dy)
          for (int dx = 0; dx < 3; ++dx) e += white[(y + dy) * (kW + 2) + x + dx] / 3.0;
      }
      const double disparity = std::round((bf / (t * ray.z) + disparity_noise * e) * 8.0) / 8.0;
      points.push_back(glm::dvec3(glm::vec3(ray * (bf / disparity))));  // float, as stored
      normals.push_back(n);
    }
  return points;
}

// Curved surfaces on depth levels, whose best fixed k is below the largest: the noise the
// default counts there (the rounding, and the rest of the residual by its correlation) must not
// take it past the curvature's scale. At least as accurate as the best fixed k of 64 ... 512.
TEST(NormalsAutoScale, DepthCameraCurves) {
  for (const bool sphere : {true, false})
    for (const bool correlated : {false, true}) {
      std::vector<glm::dvec3> truth;
      PointCloud cloud;
      cloud.positions = depth_camera_curve(sphere, 0.02, correlated, truth);
      const KdTree tree(cloud.positions);
      auto rms = [&](const SurfaceEstimates& e) {
        double sum = 0.0;
        for (std::size_t i = 0; i < e.size(); ++i) {
          const double c = std::min(1.0, std::abs(glm::dot(glm::dvec3(e.normal[i]), truth[i])));
          sum += std::acos(c) * kDeg * std::acos(c) * kDeg;
        }
        return std::sqrt(sum / double(e.size()));
      };
      double best = 1e9;
      int best_k = 0;
      for (int k : {64, 128, 256, 512}) {
        const double err = rms(estimate_normals(cloud, options(Method::kJet, k), &tree));
        if (err < best) best = err, best_k = k;
      }
      const SurfaceEstimates e = estimate_normals(cloud, options(Method::kJet, 0), &tree);
      EXPECT_GT(e.depth_levels, 0.5);
      const double automatic = rms(e);
      std::printf("  depth camera %s%s: auto %.4f deg, best fixed k = %d %.4f\n",
                  sphere ? "sphere" : "cylinder", correlated ? ", correlated noise" : "", automatic,
                  best_k, best);
      SCOPED_TRACE(::testing::Message()
                   << (sphere ? "sphere" : "cylinder") << (correlated ? ", correlated" : "")
                   << ": auto " << automatic << " deg, best fixed k " << best_k << " " << best);
      EXPECT_LT(best_k, 512);
      EXPECT_LE(automatic, best);
    }
}

// A noisy torus (`speclink accuracy`'s 10k-point case at 0.6 % noise), where the jet's third-order
// terms measured over 64 neighbours are drowned in the noise: measured again at the chosen sizes
// they bring those down to where the default is at least as accurate as the best fixed k.
TEST(NormalsAutoScale, ThirdOrderTermsAreMeasuredAtTheChosenSize) {
  const Sample s = sample(Surface::torus(), 10000, 0.006);
  const KdTree tree(s.cloud.positions);
  double best = 1e9;
  for (int k : {128, 256}) {
    const double err =
        rms_angle_deg(estimate_normals(s.cloud, options(Method::kJet, k), &tree), s.normal);
    best = std::min(best, err);
  }
  const SurfaceEstimates e = estimate_normals(s.cloud, options(Method::kJet, 0), &tree);
  EXPECT_EQ(e.depth_levels, 0.0);  // random samples in double: no repeated z
  const double err = rms_angle_deg(e, s.normal);
  double mean_k = 0;
  for (std::uint16_t k : e.k_used) mean_k += k;
  mean_k /= double(e.size());
  SCOPED_TRACE(::testing::Message() << "auto " << err << " deg (mean k " << mean_k
                                    << "), best of k 128 and 256: " << best << " deg");
  EXPECT_LE(err, best);
}

TEST(NormalsAutoScale, LargeForNoiseSmallForCleanCurvature) {
  auto mean_k = [](const PointCloud& c) {
    const std::vector<std::uint16_t> k =
        select_scales(c, options(Method::kJet, 0), KdTree(c.positions));
    double m = 0;
    for (std::uint16_t x : k) m += x;
    return m / double(k.size());
  };
  const double clean = mean_k(sample(Surface::torus(), 20000).cloud);
  const double noisy = mean_k(sample(Surface::torus(), 20000, 0.00125).cloud);
  const double noisier = mean_k(sample(Surface::torus(), 20000, 0.006).cloud);
  EXPECT_LE(clean, 10);
  EXPECT_GT(noisy, 4 * clean);
  EXPECT_GT(noisier, 1.5 * noisy);
  // The same absolute noise on a small sphere and a large one (same density): the strongly
  // curved one gets smaller neighbourhoods.
  Sample small = sample(Surface::sphere(0.25), 8000, 0.002);
  Sample large = sample(Surface::sphere(1.0), 128000, 0.0005);
  EXPECT_LT(mean_k(small.cloud), 0.8 * mean_k(large.cloud));
}

// A noise-free cylinder (automatic sizes: small) crossed by a dense row of points along one of
// its straight lines, like one terrace of a noise-free depth frame: a row point's 8 nearest lie
// on the row. The automatic sizes fit those again over more neighbours until they span the
// surface; a fixed k keeps what was asked for; a cloud that is all one line stays collinear
// (the doubling stops at k_max).
TEST(NormalsAutoScale, NeighbourhoodsOnALineAreFittedAgainOverMore) {
  PointCloud c = sample(Surface::cylinder(1.0, 1.0), 20000).cloud;
  const std::size_t row = c.size();
  for (int i = 0; i < 60; ++i) c.positions.push_back({1.0, 0.0, -0.03 + 0.001 * i});
  const glm::vec3 truth(1.0f, 0.0f, 0.0f);
  const SurfaceEstimates fixed = estimate_normals(c, options(Method::kJet, 8));
  const SurfaceEstimates automatic = estimate_normals(c, options(Method::kJet, 0));
  expect_well_formed(automatic);
  std::size_t collinear_at_8 = 0;
  for (std::size_t i = row; i < c.size(); ++i) {
    collinear_at_8 += fixed.status[i] == EstimateStatus::kCollinear;
    ASSERT_TRUE(has_normal(automatic.status[i])) << i;
    EXPECT_GT(std::abs(glm::dot(automatic.normal[i], truth)), 0.999f) << i;
    EXPECT_GT(automatic.k_used[i], 8) << i;
  }
  EXPECT_GE(collinear_at_8, 40u);  // the row's inner points, at k = 8
  EXPECT_GT(automatic.refit, 0u);
  EXPECT_LE(automatic.refit, c.size() - row);
  EXPECT_EQ(fixed.refit, 0u);
  std::size_t small = 0;  // the automatic sizes on the cylinder
  for (std::size_t i = 0; i < row; ++i) small += automatic.k_used[i] <= 16;
  EXPECT_GT(small, row / 2);
  // One line only: no size spans a plane.
  PointCloud line;
  for (int i = 0; i < 300; ++i) line.positions.push_back({0.01 * i, 0.02 * i, 0.0});
  const SurfaceEstimates on_line = estimate_normals(line, options(Method::kJet, 0));
  for (std::size_t i = 0; i < line.size(); ++i)
    EXPECT_EQ(on_line.status[i], EstimateStatus::kCollinear);
}

// Two scans of one clean surface, the second misregistered by a small offset along the normal:
// as one unlabelled cloud the offset reads as noise; with scans, the noise is measured within
// each scan and the neighbourhoods stay those of the clean surface.
TEST(NormalsAutoScale, NoiseOfMergedScansIsMeasuredWithinEachScan) {
  PointCloud merged = sample(Surface::torus(), 20000).cloud;
  const PointCloud second = sample_surface(Surface::torus(), 20000, 0.0, Density::kUniform, 99);
  const std::size_t n = merged.size();
  for (const glm::dvec3& p : second.positions) {
    const glm::dvec3 ring(p.x, p.y, 0.0);
    const glm::dvec3 out = glm::normalize(p - 2.0 * glm::normalize(ring));  // the tube's normal
    merged.positions.push_back(p + 0.01 * out);
  }
  auto mean_k = [](const PointCloud& c) {
    const std::vector<std::uint16_t> k =
        select_scales(c, options(Method::kJet, 0), KdTree(c.positions));
    double m = 0;
    for (std::uint16_t x : k) m += x;
    return m / double(k.size());
  };
  PointCloud unlabelled = merged;
  unlabelled.scans.assign(1, Scan{});
  merged.scans = {Scan{"a", Sensor{}, n}, Scan{"b", Sensor{}, n}};
  merged.scan_of_point.assign(2 * n, 0);
  std::fill(merged.scan_of_point.begin() + std::ptrdiff_t(n), merged.scan_of_point.end(), 1);
  const double as_noise = mean_k(unlabelled), per_scan = mean_k(merged);
  EXPECT_GT(as_noise, 3.0 * per_scan) << as_noise << " " << per_scan;
  EXPECT_LE(per_scan, 40.0);
}

}  // namespace
}  // namespace speclink
