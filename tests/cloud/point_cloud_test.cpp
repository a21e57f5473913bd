// PointCloud's own operations: cropping to a box keeps every per-point array in step.
#include "speclink/cloud/point_cloud.h"

#include <gtest/gtest.h>

namespace speclink {
namespace {

// A 3 x 2 organized cloud with normals, a channel, two scans and one empty grid cell.
PointCloud small_cloud() {
  PointCloud c;
  c.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 1, 0}, {1, 1, 5}};
  c.normals = {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}, {0, 0, -1}, {0, -1, 0}};
  c.channels.push_back({"intensity", ScalarType::kFloat32, {10, 11, 12, 13, 14}});
  c.scans.resize(2);
  c.scan_of_point = {0, 0, 1, 1, 1};
  c.grid.width = 3;
  c.grid.height = 2;
  c.grid.cell_point = {0, 1, 2, 3, -1, 4};
  return c;
}

TEST(PointCloud, CropKeepsThePointsInTheBoxWithTheirAttributes) {
  PointCloud c = small_cloud();
  // Keeps (1,0,0), (2,0,0) and (1,1,5) (the bounds are inclusive).
  const std::size_t removed = crop(c, {0.5, -1, -1}, {2, 1, 5});
  EXPECT_EQ(removed, 2u);
  c.check_consistent();
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.positions[0], glm::dvec3(1, 0, 0));
  EXPECT_EQ(c.positions[1], glm::dvec3(2, 0, 0));
  EXPECT_EQ(c.positions[2], glm::dvec3(1, 1, 5));
  EXPECT_EQ(c.normals[1], glm::vec3(1, 0, 0));
  EXPECT_EQ(c.channels[0].values, (std::vector<double>{11, 12, 14}));
  EXPECT_EQ(c.scan_of_point, (std::vector<std::uint16_t>{0, 1, 1}));
  EXPECT_EQ(c.grid.cell_point, (std::vector<std::int32_t>{-1, 0, 1, -1, -1, 2}));
  EXPECT_EQ(c.scans.size(), 2u);  // scans (and their sensors) are kept
}

TEST(PointCloud, CropToAnEmptyBoxLeavesNoPoints) {
  PointCloud c = small_cloud();
  EXPECT_EQ(crop(c, {10, 10, 10}, {11, 11, 11}), 5u);
  c.check_consistent();
  EXPECT_TRUE(c.empty());
  EXPECT_TRUE(c.normals.empty());
  for (std::int32_t cell : c.grid.cell_point) EXPECT_EQ(cell, -1);
}

}  // namespace
}  // namespace speclink
