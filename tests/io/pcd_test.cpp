#include "speclink/io/pcd.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "speclink/core/error.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::size_t filled(const Grid& g) {
  std::size_t n = 0;
  for (std::int32_t i : g.cell_point) n += i >= 0;
  return n;
}

TEST(Pcd, OrganizedCompressedKinectFrameKeepsGrid) {
  SourceInfo info;
  const PointCloud c =
      read_pcd(test::data_dir() / "pcl" / "table_scene_mug_stereo_textured.pcd", {}, &info);
  EXPECT_EQ(info.format, "pcd");
  EXPECT_EQ(info.encoding, "binary_compressed");
  EXPECT_EQ(info.points_in_file, 640u * 480u);
  EXPECT_EQ(c.grid.width, 640u);
  EXPECT_EQ(c.grid.height, 480u);
  EXPECT_GT(c.nonfinite_dropped, 0u);  // the frame has holes
  EXPECT_EQ(c.size() + c.nonfinite_dropped, 640u * 480u);
  EXPECT_EQ(filled(c.grid), c.size());
  // The grid maps back to the points in order.
  std::int32_t last = -1;
  for (std::int32_t i : c.grid.cell_point)
    if (i >= 0) {
      EXPECT_EQ(i, last + 1);
      last = i;
    }
  for (const glm::dvec3& p : c.positions) ASSERT_TRUE(std::isfinite(p.x + p.y + p.z));
  ASSERT_NE(c.find_channel("red"), nullptr);
  ASSERT_NE(c.find_channel("blue"), nullptr);
  EXPECT_EQ(c.find_channel("red")->type, ScalarType::kUInt8);
  ASSERT_EQ(c.scans.size(), 1u);
  EXPECT_EQ(c.scans[0].sensor.kind, Sensor::Kind::kPoint);
}

TEST(Pcd, ViewpointBecomesSensorPose) {
  const PointCloud c = read_pcd(test::data_dir() / "pcl" / "office1.pcd");
  ASSERT_EQ(c.scans.size(), 1u);
  const Sensor& s = c.scans[0].sensor;
  EXPECT_EQ(s.origin, glm::dvec3(0.0));
  // VIEWPOINT 0 0 0 0 1 0 0: w = 0, x = 1.
  EXPECT_DOUBLE_EQ(s.orientation.w, 0.0);
  EXPECT_DOUBLE_EQ(s.orientation.x, 1.0);
}

// PCL writes VIEWPOINT 0 0 0 1 0 0 0 into every file without a pose; in an unorganized cloud
// (bun0.pcd: the whole bunny, merged) it is no sensor, and PCD 0.5 files (bunny.pcd) have no
// VIEWPOINT at all. Any other VIEWPOINT is one, default or not in an organized frame (above).
TEST(Pcd, DefaultViewpointOfAnUnorganizedCloudIsNoSensor) {
  for (const char* file : {"bun0.pcd", "bunny.pcd"}) {
    SCOPED_TRACE(file);
    const PointCloud c = read_pcd(test::data_dir() / "pcl" / file);
    ASSERT_EQ(c.scans.size(), 1u);
    EXPECT_EQ(c.scans[0].sensor.kind, Sensor::Kind::kNone);
    EXPECT_EQ(c.scans[0].point_count, 397u);
  }
  const auto path = test::scratch_dir() / "vp.pcd";
  for (const char* viewpoint : {"0 0 0 1 0 0 0", "0 0 0 0 1 0 0", "0 0 0.5 1 0 0 0"}) {
    SCOPED_TRACE(viewpoint);
    std::ofstream(path) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                           "WIDTH 2\nHEIGHT 1\nVIEWPOINT "
                        << viewpoint << "\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
    const PointCloud c = read_pcd(path);
    ASSERT_EQ(c.scans.size(), 1u);
    const bool is_default = std::string(viewpoint) == "0 0 0 1 0 0 0";
    EXPECT_EQ(c.scans[0].sensor.kind, is_default ? Sensor::Kind::kNone : Sensor::Kind::kPoint);
  }
  // Organized, with the default VIEWPOINT: the camera at the origin.
  std::ofstream(path) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                         "WIDTH 1\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
                         "1 2 3\n4 5 6\n";
  const PointCloud frame = read_pcd(path);
  EXPECT_EQ(frame.scans[0].sensor.kind, Sensor::Kind::kPoint);
  EXPECT_EQ(frame.scans[0].sensor.origin, glm::dvec3(0.0));
}

TEST(Pcd, AsciiWithNormalsAndCurvature) {
  SourceInfo info;
  const PointCloud c = read_pcd(test::data_dir() / "pcl" / "bun0.pcd", {}, &info);
  EXPECT_EQ(info.encoding, "ascii");
  EXPECT_EQ(c.size(), 397u);
  ASSERT_TRUE(c.has_normals());
  ASSERT_NE(c.find_channel("curvature"), nullptr);
  EXPECT_TRUE(c.grid.empty());
  // First line of the file.
  EXPECT_NEAR(c.positions[0].x, 0.0054215998, 1e-9);
  EXPECT_NEAR(c.normals[0].z, -0.87609947, 1e-7);
  EXPECT_NEAR(c.find_channel("curvature")->values[0], 0.0030943851, 1e-9);
}

// A binary PCD written by hand: double x y z, a uint16 field and a 2-element float field.
TEST(Pcd, BinaryDoublesAndMultiCountFields) {
  const auto dir = test::scratch_dir();
  const auto path = dir / "b.pcd";
  {
    std::ofstream f(path, std::ios::binary);
    f << "VERSION 0.7\nFIELDS x y z label h\nSIZE 8 8 8 2 4\nTYPE F F F U F\nCOUNT 1 1 1 1 2\n"
         "WIDTH 2\nHEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS 2\nDATA binary\n";
    for (int i = 0; i < 2; ++i) {
      const double xyz[3] = {1e6 + 0.125 * i, -2.5, 3.0 + i};
      const std::uint16_t label = 7 + i;
      const float h[2] = {0.5f, 1.5f + i};
      f.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
      f.write(reinterpret_cast<const char*>(&label), sizeof label);
      f.write(reinterpret_cast<const char*>(h), sizeof h);
    }
  }
  const PointCloud c = read_pcd(path);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.position_type, ScalarType::kFloat64);
  EXPECT_EQ(c.positions[1], glm::dvec3(1e6 + 0.125, -2.5, 4.0));  // exact: kept as double
  ASSERT_NE(c.find_channel("label"), nullptr);
  EXPECT_EQ(c.find_channel("label")->type, ScalarType::kUInt16);
  EXPECT_EQ(c.find_channel("label")->values[1], 8.0);
  ASSERT_NE(c.find_channel("h_1"), nullptr);
  EXPECT_EQ(c.find_channel("h_1")->values[1], 2.5);
  EXPECT_EQ(c.scans[0].sensor.kind, Sensor::Kind::kPoint);
  EXPECT_EQ(c.scans[0].sensor.origin, glm::dvec3(1, 2, 3));
}

TEST(Pcd, StrictRejectsNanInUnorganizedCloud) {
  const auto path = test::scratch_dir() / "n.pcd";
  std::ofstream(path) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nHEIGHT 1\n"
                         "POINTS 2\nDATA ascii\n1 2 3\nnan 0 0\n";
  EXPECT_EQ(read_pcd(path).size(), 1u);
  ReadOptions strict;
  strict.reject_nonfinite = true;
  EXPECT_THROW(read_pcd(path, strict), FileError);
}

}  // namespace
}  // namespace speclink
