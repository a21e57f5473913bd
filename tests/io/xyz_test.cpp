#include "speclink/io/xyz.h"

#include <gtest/gtest.h>

#include "speclink/core/error.h"

namespace speclink {
namespace {

TEST(Xyz, PlainColumnsWithNormals) {
  SourceInfo info;
  const PointCloud c = read_xyz_buffer(
      "# comment\n1 2 3 0 0 1\n\n4.5\t5 6e-1 1 0 0  # trailing comment\r\n", "a.xyz", {}, &info);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[1], glm::dvec3(4.5, 5.0, 0.6));
  ASSERT_TRUE(c.has_normals());
  EXPECT_EQ(c.normals[0], glm::vec3(0, 0, 1));
  EXPECT_EQ(info.points_in_file, 2u);
  EXPECT_EQ(info.format, "xyz");
}

TEST(Xyz, CsvHeaderNamesColumns) {
  const PointCloud c = read_xyz_buffer("intensity,z,y,x\n0.5,3,2,1\n0.25,6,5,4\n", "a.csv");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.positions[0], glm::dvec3(1, 2, 3));
  EXPECT_FALSE(c.has_normals());
  ASSERT_NE(c.find_channel("intensity"), nullptr);
  EXPECT_EQ(c.find_channel("intensity")->values[1], 0.25);
}

TEST(Xyz, ExtraColumnsBecomeChannels) {
  const PointCloud c = read_xyz_buffer("1 2 3 9\n4 5 6 8\n", "a.xyz");
  EXPECT_FALSE(c.has_normals());
  ASSERT_NE(c.find_channel("scalar_4"), nullptr);
  EXPECT_EQ(c.find_channel("scalar_4")->values[1], 8.0);
}

TEST(Xyz, DoublePrecisionFarFromOrigin) {
  const PointCloud c = read_xyz_buffer("1000000.123456789 2000000.5 3.25\n", "a.xyz");
  EXPECT_EQ(c.positions[0].x, 1000000.123456789);
  EXPECT_EQ(c.position_type, ScalarType::kFloat64);
}

TEST(Xyz, RowLimitIsEnforced) {
  ReadOptions o;
  o.max_points = 2;
  EXPECT_THROW(read_xyz_buffer("1 2 3\n1 2 3\n1 2 3\n", "a.xyz", o), FileError);
}

}  // namespace
}  // namespace speclink
