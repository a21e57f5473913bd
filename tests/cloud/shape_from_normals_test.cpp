// Shape operators fitted to given normals: exact on spheres and cylinders, sign from each
// point's own normal, statuses for missing normals and degenerate neighbourhoods.
#include "speclink/cloud/shape_from_normals.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/surface_samples.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink {
namespace {

std::vector<glm::vec3> to_float(const std::vector<glm::dvec3>& v) {
  return std::vector<glm::vec3>(v.begin(), v.end());
}

double max_abs(const glm::mat3& m) {
  double r = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) r = std::max(r, double(std::abs(m[c][k])));
  return r;
}

TEST(ShapeFromNormals, SphereIsExactWithOutwardSign) {
  const double r = 0.5;
  std::vector<glm::dvec3> truth;
  const PointCloud c = sample_surface(Surface::sphere(r), 20000, 0.0, Density::kUniform, 1, &truth);
  const SurfaceEstimates e = shape_from_normals(c, to_float(truth));
  ASSERT_EQ(e.size(), c.size());
  EXPECT_TRUE(e.has_curvature());
  EXPECT_EQ(e.status_counts()[0], c.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    worst = std::max({worst, std::abs(e.k1[i] - 1 / r), std::abs(e.k2[i] - 1 / r)});
    const glm::dvec3 n = truth[i];
    const glm::dmat3 expect = (glm::dmat3(1.0) - glm::outerProduct(n, n)) / r;
    ASSERT_LT(max_abs(e.shape_operator(i) - glm::mat3(expect)), 1e-3 / r) << i;
    ASSERT_LT(glm::length(e.normal[i] - glm::vec3(truth[i])), 1e-7f);
    ASSERT_EQ(e.k_used[i], 16);
  }
  // Only the float rounding of the given normals limits it.
  EXPECT_LT(worst * r, 1e-3);
  RecordProperty("max_relative_curvature_error", std::to_string(worst * r));
}

TEST(ShapeFromNormals, InwardNormalsGiveNegativeCurvature) {
  const double r = 2.0;
  std::vector<glm::dvec3> truth;
  const PointCloud c = sample_surface(Surface::sphere(r), 5000, 0.0, Density::kUniform, 2, &truth);
  std::vector<glm::vec3> inward(truth.size());
  for (std::size_t i = 0; i < truth.size(); ++i) inward[i] = glm::vec3(-truth[i]);
  const SurfaceEstimates e = shape_from_normals(c, inward);
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_NEAR(e.k1[i], -1 / r, 1e-3 / r);
    ASSERT_NEAR(e.k2[i], -1 / r, 1e-3 / r);
  }
}

TEST(ShapeFromNormals, CylinderPrincipalDirections) {
  const double r = 0.7;
  std::vector<glm::dvec3> truth;
  std::vector<double> k1, k2;
  const PointCloud c =
      sample_surface(Surface::cylinder(r, 1.0), 20000, 0.0, Density::kUniform, 3, &truth, &k1, &k2);
  ShapeFromNormalsOptions o;
  o.k = 12;
  const SurfaceEstimates e = shape_from_normals(c, to_float(truth), o);
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_EQ(e.status[i], EstimateStatus::kOk);
    ASSERT_NEAR(e.k1[i], k1[i], 1e-3 / r) << i;
    ASSERT_NEAR(e.k2[i], k2[i], 1e-3 / r) << i;
    ASSERT_LT(std::abs(e.dir1[i].z), 1e-2) << i;  // k1 around the axis, k2 = 0 along it
  }
}

TEST(ShapeFromNormals, TorusErrorIsSmall) {
  // Not exact off spheres and cylinders: the normal field is fitted as linear over the
  // neighbourhood, so the error is first order in its radius.
  std::vector<glm::dvec3> truth;
  std::vector<double> k1, k2;
  const Surface torus = Surface::torus(2.0, 0.7);
  const PointCloud c = sample_surface(torus, 30000, 0.0, Density::kNonUniform, 4, &truth, &k1, &k2);
  const SurfaceEstimates e = shape_from_normals(c, to_float(truth));
  std::vector<double> err;
  for (std::size_t i = 0; i < e.size(); ++i)
    err.push_back(std::max(std::abs(e.k1[i] - k1[i]), std::abs(e.k2[i] - k2[i])) * torus.r);
  std::sort(err.begin(), err.end());
  const double median = err[err.size() / 2], p99 = err[err.size() * 99 / 100];
  RecordProperty("torus_median_error_times_r", std::to_string(median));
  RecordProperty("torus_p99_error_times_r", std::to_string(p99));
  EXPECT_LT(median, 0.01);
  EXPECT_LT(p99, 0.05);
}

TEST(ShapeFromNormals, InconsistentSignsFollowEachPointsNormal) {
  const double r = 1.0;
  std::vector<glm::dvec3> truth;
  const PointCloud c = sample_surface(Surface::sphere(r), 8000, 0.0, Density::kUniform, 5, &truth);
  std::vector<glm::vec3> n = to_float(truth);
  for (std::size_t i = 0; i < n.size(); i += 3) n[i] = -n[i];
  const SurfaceEstimates e = shape_from_normals(c, n);
  for (std::size_t i = 0; i < e.size(); ++i) {
    const double expect = i % 3 == 0 ? -1 / r : 1 / r;
    ASSERT_NEAR(e.k1[i], expect, 1e-3) << i;
    ASSERT_NEAR(e.k2[i], expect, 1e-3) << i;
  }
}

TEST(ShapeFromNormals, MissingNormalsAndDegenerateNeighbourhoods) {
  std::vector<glm::dvec3> truth;
  PointCloud c = sample_surface(Surface::sphere(1.0), 2000, 0.0, Density::kUniform, 6, &truth);
  std::vector<glm::vec3> n = to_float(truth);
  n[7] = glm::vec3(0.0f);
  n[9] = glm::vec3(std::nanf(""), 0.0f, 1.0f);
  const SurfaceEstimates e = shape_from_normals(c, n);
  for (std::size_t i : {7u, 9u}) {
    EXPECT_EQ(e.status[i], EstimateStatus::kTooFewNeighbours);
    EXPECT_EQ(e.normal[i], glm::vec3(0.0f));
    EXPECT_EQ(e.k1[i], 0.0f);
  }
  EXPECT_EQ(e.status_counts()[0], c.size() - 2);
  // Splats keep the points with a normal.
  EXPECT_EQ(SplatCloud::from_estimates(c, e).size(), c.size() - 2);

  // Points on a line: the tangent fit is ill-conditioned; the normal is kept, S = 0.
  PointCloud line;
  std::vector<glm::vec3> up;
  for (int i = 0; i < 40; ++i) {
    line.positions.push_back({0.01 * i, 0.0, 0.0});
    up.push_back({0.0f, 0.0f, 1.0f});
  }
  const SurfaceEstimates l = shape_from_normals(line, up);
  for (std::size_t i = 0; i < l.size(); ++i) {
    ASSERT_EQ(l.status[i], EstimateStatus::kIllConditionedFit);
    ASSERT_EQ(l.normal[i], glm::vec3(0, 0, 1));
    ASSERT_EQ(l.shape[i], (std::array<float, 6>{}));
  }
}

TEST(ShapeFromNormals, ScaleInvariantAndBadArguments) {
  std::vector<glm::dvec3> truth;
  PointCloud c = sample_surface(Surface::sphere(1.0), 3000, 0.0, Density::kUniform, 7, &truth);
  const SurfaceEstimates a = shape_from_normals(c, to_float(truth));
  for (glm::dvec3& p : c.positions) p = p * 1e-3 + glm::dvec3(1e5, 0, 0);
  const SurfaceEstimates b = shape_from_normals(c, to_float(truth));
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_NEAR(b.k1[i], a.k1[i] * 1e3, 5.0) << i;

  const std::vector<glm::vec3> few(10);
  EXPECT_THROW(shape_from_normals(c, few), std::invalid_argument);
  ShapeFromNormalsOptions o;
  o.k = 2;
  EXPECT_THROW(shape_from_normals(c, to_float(truth), o), std::invalid_argument);
  const PointCloud empty;
  EXPECT_EQ(shape_from_normals(empty, {}).size(), 0u);
}

}  // namespace
}  // namespace speclink
