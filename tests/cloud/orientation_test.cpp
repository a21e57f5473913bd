#include "speclink/cloud/orientation.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/io/cloud_io.h"
#include "test_paths.h"

namespace speclink {
namespace {

using Method = OrientOptions::Method;

SurfaceEstimates jet16(const PointCloud& c) {
  NormalOptions o;
  o.k = 16;
  return estimate_normals(c, o);
}

OrientOptions orient(Method m, glm::dvec3 viewpoint = glm::dvec3(0.0)) {
  OrientOptions o;
  o.method = m;
  o.viewpoint = viewpoint;
  return o;
}

// Fraction of points with a normal whose normal has a positive dot product with dir(i).
template <class Dir>
double fraction_facing(const SurfaceEstimates& e, Dir dir) {
  std::size_t yes = 0, all = 0;
  for (std::size_t i = 0; i < e.size(); ++i) {
    if (!has_normal(e.status[i])) continue;
    ++all;
    yes += glm::dot(glm::dvec3(e.normal[i]), dir(i)) > 0.0;
  }
  return all ? double(yes) / double(all) : 0.0;
}

TEST(Orientation, ClosedSphereMstIsOutward) {
  const double r = 0.5;
  const PointCloud c = sample_surface(Surface::sphere(r), 20000, 0.0, Density::kUniform, 3);
  SurfaceEstimates e = jet16(c);
  const OrientReport rep = orient_normals(c, e, orient(Method::kMst));
  EXPECT_EQ(rep.components, 1u);
  EXPECT_GT(rep.flipped, 5000u);  // the canonical hemisphere points inward on the lower half
  EXPECT_EQ(fraction_facing(e, [&](std::size_t i) { return c.positions[i]; }), 1.0);
  // Outward normals: S = (I - n n^T) / r, k1 = k2 = +1/r.
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_NEAR(e.k1[i], 1 / r, 0.05 / r);
    ASSERT_NEAR(e.k2[i], 1 / r, 0.05 / r);
    ASSERT_LT(glm::length(e.shape_operator(i) * e.normal[i]), 1e-4f);
  }
}

TEST(Orientation, ViewpointInsideTurnsEverythingInward) {
  const double r = 0.5;
  const PointCloud c = sample_surface(Surface::sphere(r), 5000, 0.0, Density::kUniform, 4);
  SurfaceEstimates e = jet16(c);
  orient_normals(c, e, orient(Method::kViewpoint, glm::dvec3(0.0)));
  EXPECT_EQ(fraction_facing(e, [&](std::size_t i) { return -c.positions[i]; }), 1.0);
  // Inward normals: the sphere bends towards them, k1 = k2 = -1/r, S = -(I - n n^T) / r.
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_NEAR(e.k1[i], -1 / r, 0.05 / r);
    ASSERT_NEAR(e.k2[i], -1 / r, 0.05 / r);
    const glm::vec3 t = glm::normalize(glm::cross(e.normal[i], glm::vec3(0.3f, 0.5f, 0.8f)));
    ASSERT_NEAR(glm::dot(t, e.shape_operator(i) * t), -1 / r, 0.05 / r);
  }
  // From outside, every normal visible from the viewpoint faces it; MST then viewpoint at the
  // centre flips all of them.
  SurfaceEstimates m = jet16(c);
  orient_normals(c, m, orient(Method::kMst));
  const OrientReport inside = orient_normals(c, m, orient(Method::kViewpoint));
  EXPECT_EQ(inside.flipped, m.size());
}

TEST(Orientation, TorusMstIsOutward) {
  // The propagation has to go around the hole and through the inner equator.
  const PointCloud c =
      sample_surface(Surface::torus(2.0, 0.7), 30000, 0.0, Density::kNonUniform, 5);
  SurfaceEstimates e = jet16(c);
  std::vector<glm::dvec3> truth;
  sample_surface(Surface::torus(2.0, 0.7), 30000, 0.0, Density::kNonUniform, 5, &truth);
  orient_normals(c, e, orient(Method::kMst));
  EXPECT_EQ(fraction_facing(e, [&](std::size_t i) { return truth[i]; }), 1.0);
}

TEST(Orientation, EachComponentIsSeededAtItsTop) {
  // Two spheres far apart: two components, both outward.
  PointCloud c = sample_surface(Surface::sphere(1), 4000, 0.0, Density::kUniform, 1);
  const PointCloud d = sample_surface(Surface::sphere(1), 4000, 0.0, Density::kUniform, 2);
  for (const glm::dvec3& p : d.positions) c.positions.push_back(p + glm::dvec3(10, 0, -3));
  SurfaceEstimates e = jet16(c);
  const OrientReport rep = orient_normals(c, e, orient(Method::kMst));
  EXPECT_EQ(rep.components, 2u);
  EXPECT_EQ(fraction_facing(e,
                            [&](std::size_t i) {
                              return c.positions[i] -
                                     (i < 4000 ? glm::dvec3(0.0) : glm::dvec3(10, 0, -3));
                            }),
            1.0);
}

TEST(Orientation, SensorKinds) {
  PointCloud c = sample_surface(Surface::plane(1), 1000, 0.0, Density::kUniform, 1);
  // A second scan of the same plane, lower, seen from below.
  const PointCloud d = sample_surface(Surface::plane(1), 1000, 0.0, Density::kUniform, 2);
  for (const glm::dvec3& p : d.positions) c.positions.push_back(p - glm::dvec3(0, 0, 5));
  c.scans.resize(2);
  c.scans[0].sensor.kind = Sensor::Kind::kDirection;
  c.scans[0].sensor.direction = {0, 0, 1};
  c.scans[1].sensor.kind = Sensor::Kind::kPoint;
  c.scans[1].sensor.origin = {0.2, 0.1, -20};
  c.scan_of_point.assign(2000, 0);
  std::fill(c.scan_of_point.begin() + 1000, c.scan_of_point.end(), 1);
  SurfaceEstimates e = jet16(c);
  const OrientReport rep = orient_normals(c, e, orient(Method::kSensor));
  EXPECT_EQ(rep.flipped, 1000u);
  EXPECT_EQ(rep.unoriented, 0u);
  for (std::size_t i = 0; i < 2000; ++i) ASSERT_EQ(e.normal[i].z, i < 1000 ? 1.0f : -1.0f);
  // Without sensors nothing moves.
  c.scans[0].sensor.kind = c.scans[1].sensor.kind = Sensor::Kind::kNone;
  const OrientReport none = orient_normals(c, e, orient(Method::kSensor));
  EXPECT_EQ(none.flipped, 0u);
  EXPECT_EQ(none.unoriented, 2000u);
  EXPECT_EQ(orient_normals(c, e, orient(Method::kNone)).flipped, 0u);
}

TEST(Orientation, BareNormalsAndBadArguments) {
  const PointCloud c = sample_surface(Surface::sphere(1), 3000, 0.0, Density::kUniform, 7);
  const SurfaceEstimates e = jet16(c);
  std::vector<glm::vec3> n = e.normal;
  n[5] = glm::vec3(0.0f);  // missing
  orient_normals(c, n, orient(Method::kMst));
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (i == 5) {
      EXPECT_EQ(n[i], glm::vec3(0.0f));
      continue;
    }
    ASSERT_GT(glm::dot(glm::dvec3(n[i]), c.positions[i]), 0.0);
  }
  std::vector<glm::vec3> short_list(10);
  EXPECT_THROW(orient_normals(c, short_list, orient(Method::kMst)), std::invalid_argument);
  OrientOptions bad = orient(Method::kMst);
  bad.k = 0;
  SurfaceEstimates copy = e;
  EXPECT_THROW(orient_normals(c, copy, bad), std::invalid_argument);
}

// A raw Cyberware range scan: the scanner looks along -z, so every normal must face +z. Read
// with the project's PLY reader (range grid and sensor from the file).
TEST(Orientation, RawBunnyScanFacesTheScanner) {
  const PointCloud c = read_cloud(test::data_dir() / "stanford-bunny/scans/bun000.ply");
  ASSERT_GT(c.size(), 30000u);
  ASSERT_EQ(c.scans.size(), 1u);
  ASSERT_EQ(c.scans[0].sensor.kind, Sensor::Kind::kDirection);
  const KdTree tree(c.positions);
  NormalOptions no;  // defaults: jet, automatic scales
  SurfaceEstimates sensor = estimate_normals(c, no, &tree);
  const auto counts = sensor.status_counts();
  EXPECT_GT(double(counts[0]) / double(c.size()), 0.99);
  orient_normals(c, sensor, orient(Method::kSensor));
  EXPECT_EQ(fraction_facing(sensor, [](std::size_t) { return glm::dvec3(0, 0, 1); }), 1.0);
  // Propagation alone (no sensor used) agrees with the scanner nearly everywhere.
  SurfaceEstimates mst = estimate_normals(c, no, &tree);
  orient_normals(c, mst, orient(Method::kMst));
  const double agree =
      fraction_facing(mst, [&](std::size_t i) { return glm::dvec3(sensor.normal[i]); });
  EXPECT_GT(agree, 0.99);
}

}  // namespace
}  // namespace speclink
