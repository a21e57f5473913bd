// OrientOptions::Method::kOutward: MST propagation, then each connected component turned so that
// its normals point away from its centroid on balance.
#include <gtest/gtest.h>

#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/surface_samples.h"

namespace speclink {
namespace {

OrientOptions outward() {
  OrientOptions o;
  o.method = OrientOptions::Method::kOutward;
  return o;
}

// The lower part (z < -0.2 r) of a sphere about `centre`: an open bowl whose highest points, the
// MST seeds, are on the rim where the normal is nearly horizontal.
PointCloud bowl(double r, std::size_t n, std::uint64_t seed, glm::dvec3 centre = {}) {
  const PointCloud s = sample_surface(Surface::sphere(r), n, 0.0, Density::kUniform, seed);
  PointCloud c;
  c.position_type = ScalarType::kFloat64;
  for (const glm::dvec3& p : s.positions)
    if (p.z < -0.2 * r) c.positions.push_back(p + centre);
  return c;
}

TEST(OrientOutward, InwardBowlIsTurnedOutward) {
  const PointCloud c = bowl(1.0, 20000, 1);
  std::vector<glm::vec3> n(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) n[i] = glm::vec3(-glm::normalize(c.positions[i]));
  // MST alone keeps them inward: the rim seed's normal (-p, pointing up) already has n.z > 0.
  std::vector<glm::vec3> mst = n;
  OrientOptions m = outward();
  m.method = OrientOptions::Method::kMst;
  EXPECT_EQ(orient_normals(c, mst, m).flipped, 0u);
  const OrientReport rep = orient_normals(c, n, outward());
  EXPECT_EQ(rep.components, 1u);
  EXPECT_EQ(rep.flipped, c.size());
  for (std::size_t i = 0; i < c.size(); ++i)
    ASSERT_GT(glm::dot(glm::dvec3(n[i]), c.positions[i]), 0.0) << i;
}

TEST(OrientOutward, ScrambledClosedSphereAndNetFlipCount) {
  const PointCloud c = sample_surface(Surface::sphere(0.5), 10000, 0.0, Density::kUniform, 2);
  std::vector<glm::vec3> n(c.size());
  std::size_t inward = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const bool flip = (i * 2654435761u) % 7 < 3;
    n[i] = glm::vec3((flip ? -1.0 : 1.0) * glm::normalize(c.positions[i]));
    inward += flip;
  }
  const OrientReport rep = orient_normals(c, n, outward());
  EXPECT_EQ(rep.flipped, inward);
  for (std::size_t i = 0; i < c.size(); ++i)
    ASSERT_GT(glm::dot(glm::dvec3(n[i]), c.positions[i]), 0.0) << i;
}

TEST(OrientOutward, EachComponentAboutItsOwnCentroid) {
  // A bowl and a sphere far apart, with inward normals: two components, each turned outward
  // about its own centroid.
  const glm::dvec3 far(6, 0, 0);
  PointCloud c = bowl(1.0, 8000, 3);
  const std::size_t split = c.size();
  const PointCloud s = sample_surface(Surface::sphere(1.0), 4000, 0.0, Density::kUniform, 4);
  for (const glm::dvec3& p : s.positions) c.positions.push_back(p + far);
  std::vector<glm::vec3> n(c.size());
  auto centre = [&](std::size_t i) { return i < split ? glm::dvec3(0.0) : far; };
  for (std::size_t i = 0; i < c.size(); ++i)
    n[i] = glm::vec3(-glm::normalize(c.positions[i] - centre(i)));
  const OrientReport rep = orient_normals(c, n, outward());
  EXPECT_EQ(rep.components, 2u);
  for (std::size_t i = 0; i < c.size(); ++i)
    ASSERT_GT(glm::dot(glm::dvec3(n[i]), c.positions[i] - centre(i)), 0.0) << i;
}

TEST(OrientOutward, EstimatesGetPositiveCurvatureOnASphere) {
  const double r = 0.5;
  const PointCloud c = sample_surface(Surface::sphere(r), 20000, 0.0, Density::kUniform, 5);
  NormalOptions no;
  no.k = 16;
  SurfaceEstimates e = estimate_normals(c, no);
  orient_normals(c, e, outward());
  for (std::size_t i = 0; i < e.size(); ++i) {
    ASSERT_GT(glm::dot(glm::dvec3(e.normal[i]), c.positions[i]), 0.0);
    ASSERT_NEAR(e.k1[i], 1 / r, 0.05 / r);
    ASSERT_NEAR(e.k2[i], 1 / r, 0.05 / r);
  }
  OrientOptions bad = outward();
  bad.k = 0;
  EXPECT_THROW(orient_normals(c, e, bad), std::invalid_argument);
}

}  // namespace
}  // namespace speclink
