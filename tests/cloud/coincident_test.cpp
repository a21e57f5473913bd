// Coincident points: found exactly, estimated once per position, oriented with their position.
#include "speclink/cloud/coincident.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include <glm/geometric.hpp>

#include "cloud/wild_clouds.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/surface_samples.h"

namespace speclink {
namespace {

TEST(Coincident, FindsEqualPositionsInOrderOfTheirFirstPoint) {
  const std::vector<glm::dvec3> p = {{1, 2, 3},       {0, 0, 0},         {1, 2, 3},
                                     {-0.0, 0, -0.0}, {1, 2, 3 + 1e-15}, {1, 2, 3}};
  const Coincident co = find_coincident(p);
  EXPECT_EQ(co.first, (std::vector<std::uint32_t>{0, 1, 4}));
  EXPECT_EQ(co.position_of, (std::vector<std::uint32_t>{0, 1, 0, 1, 2, 0}));
  EXPECT_EQ(co.largest, 3u);
  EXPECT_EQ(co.largest_position, 0u);
  EXPECT_EQ(co.repeats(p.size()), 3u);
  const std::vector<glm::dvec3> distinct = {{0, 0, 0}, {1, 0, 0}};
  const Coincident none = find_coincident(distinct);
  EXPECT_TRUE(none.all_distinct());
  EXPECT_EQ(none.positions(), 2u);
  EXPECT_TRUE(find_coincident(std::vector<glm::dvec3>{}).all_distinct());
}

// Every point written 5 times (as a careless merge does): with k 16, each copy gets the estimate
// of the cloud without repeats, bit for bit, not "coincident points".
TEST(Coincident, RepeatedPointsGetTheEstimatesOfTheCloudWithoutRepeats) {
  const PointCloud once = sample_surface(Surface::torus(), 3000, 0.002, Density::kUniform, 3);
  PointCloud five;
  for (int r = 0; r < 5; ++r)
    five.positions.insert(five.positions.end(), once.positions.begin(), once.positions.end());
  for (const int k : {16, 0}) {
    NormalOptions o;
    o.k = k;
    const SurfaceEstimates a = estimate_normals(once, o);
    const SurfaceEstimates b = estimate_normals(five, o);
    ASSERT_EQ(b.size(), five.size());
    EXPECT_EQ(b.status_counts()[0], five.size()) << "k " << k;
    for (std::size_t i = 0; i < five.size(); ++i) {
      const std::size_t j = i % once.size();
      ASSERT_EQ(b.normal[i], a.normal[j]) << i;
      ASSERT_EQ(b.k1[i], a.k1[j]) << i;
      ASSERT_EQ(b.variation[i], a.variation[j]) << i;
      ASSERT_EQ(b.k_used[i], a.k_used[j]) << i;
    }
    EXPECT_EQ(select_scales(five, o, KdTree(five.positions))[once.size() + 7],
              select_scales(once, o, KdTree(once.positions))[7]);
  }
}

TEST(Coincident, OrientationTurnsCopiesWithTheirPosition) {
  std::vector<glm::dvec3> truth;
  const PointCloud once =
      sample_surface(Surface::sphere(1.0), 2000, 0.0, Density::kUniform, 5, &truth);
  PointCloud cloud = once;
  for (int r = 0; r < 10; ++r)  // 11 copies: they would fill the graph's 10 neighbours
    cloud.positions.insert(cloud.positions.end(), once.positions.begin(), once.positions.end());
  NormalOptions no;
  no.k = 16;
  SurfaceEstimates e = estimate_normals(cloud, no);
  OrientOptions oo;
  oo.method = OrientOptions::Method::kOutward;
  const OrientReport rep = orient_normals(cloud, e, oo);
  EXPECT_EQ(rep.components, 1u);
  std::size_t out = 0, flipped_expected = 0;
  SurfaceEstimates fresh = estimate_normals(cloud, no);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    out += glm::dot(glm::dvec3(e.normal[i]), truth[i % once.size()]) > 0.0;
    flipped_expected += e.normal[i] != fresh.normal[i];
  }
  EXPECT_EQ(out, cloud.size());
  EXPECT_EQ(rep.flipped, flipped_expected);
  // Bare normals: copies that disagree with their position's first point are turned to it.
  std::vector<glm::vec3> n(cloud.size());
  for (std::size_t i = 0; i < n.size(); ++i)
    n[i] = glm::vec3(truth[i % once.size()]) * (i % 3 == 0 ? -1.0f : 1.0f);
  orient_normals(cloud, n, oo);
  for (std::size_t i = 0; i < n.size(); ++i)
    ASSERT_GT(glm::dot(glm::dvec3(n[i]), truth[i % once.size()]), 0.0) << i;
}

// A Kinect-style run of copies beside a plane: the copies fill their own neighbourhood and are
// coincident points; the plane's points near them count them as one neighbour.
TEST(Coincident, ManyCopiesBesideAPlane) {
  const PointCloud cloud = test::copies_and_plane(5000, 2500);
  NormalOptions no;
  no.k = 16;
  const SurfaceEstimates e = estimate_normals(cloud, no);
  std::size_t plane = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.positions[i] == glm::dvec3(0.5, 0.5, 0.0)) {
      ASSERT_EQ(e.status[i], EstimateStatus::kCoincidentPoints) << i;
      ASSERT_EQ(e.normal[i], glm::vec3(0.0f)) << i;
      continue;
    }
    ++plane;
    ASSERT_EQ(e.status[i], EstimateStatus::kOk) << i;
    ASSERT_NEAR(std::abs(e.normal[i].z), 1.0f, 1e-5f) << i;
    ASSERT_EQ(e.k_used[i], 16) << i;
  }
  EXPECT_EQ(plane, 2500u);
  // Fewer copies than the neighbourhood: they share a plane estimate.
  const PointCloud few = test::copies_and_plane(5, 2500);
  const SurfaceEstimates f = estimate_normals(few, no);
  for (std::size_t i = 0; i < few.size(); ++i) ASSERT_EQ(f.status[i], EstimateStatus::kOk) << i;
}

}  // namespace
}  // namespace speclink
