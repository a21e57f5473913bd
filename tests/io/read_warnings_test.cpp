// Files that are read with a warning rather than refused: PLY header lines of other writers
// (a Happy Buddha scan's `bye` lines), float coordinates far from the origin; and what still
// fails. Warnings read "FILE: WHERE: WHAT" and reach SourceInfo::warnings through read_cloud.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "speclink/core/error.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

// A Cyberware range scan's header (as the Stanford scans have it) with two `bye` lines.
constexpr const char* kBuddhaScan =
    "ply\n"
    "format ascii 1.0\n"
    "obj_info is_cyberware_data 1\n"
    "obj_info is_mesh 0\n"
    "obj_info is_warped 0\n"
    "obj_info is_interlaced 1\n"
    "obj_info num_cols 2\n"
    "obj_info num_rows 2\n"
    "element vertex 3\n"
    "property float x\n"
    "property float y\n"
    "property float z\n"
    "bye\n"
    "element range_grid 4\n"
    "property list uchar int vertex_indices\n"
    "bye\n"
    "end_header\n"
    "0 0 0\n1 0 0\n0 1 0.5\n"
    "1 0\n1 1\n0\n1 2\n";

TEST(ReadWarnings, UnknownPlyHeaderLinesAreSkippedWithTheirLine) {
  SourceInfo info;
  const PointCloud c = read_ply_buffer(kBuddhaScan, "happyStandRight_0.ply", {}, &info);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.positions[2], glm::dvec3(0, 1, 0.5));
  EXPECT_EQ(c.grid.width, 2u);
  EXPECT_EQ(c.grid.cell_point, (std::vector<std::int32_t>{0, 1, -1, 2}));
  EXPECT_EQ(c.scans[0].sensor.kind, Sensor::Kind::kDirection);
  ASSERT_EQ(info.warnings.size(), 2u);
  EXPECT_EQ(info.warnings[0],
            "happyStandRight_0.ply: line 13: unknown header keyword 'bye', line skipped");
  EXPECT_EQ(info.warnings[1],
            "happyStandRight_0.ply: line 16: unknown header keyword 'bye', line skipped");

  // The same through read_cloud, from a file.
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "happyStandRight_0.ply") << kBuddhaScan;
  SourceInfo file_info;
  EXPECT_EQ(read_cloud(dir / "happyStandRight_0.ply", {}, &file_info).size(), 3u);
  ASSERT_EQ(file_info.warnings.size(), 2u);
  EXPECT_NE(file_info.warnings[0].find("line 13: unknown header keyword 'bye'"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Thousands of unknown lines keep a bounded list and count the rest.
TEST(ReadWarnings, ManyUnknownLinesAreCountedNotListed) {
  std::string text =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\n";
  for (int i = 0; i < 5000; ++i) text += "bye\n";
  text += "end_header\n1 2 3\n";
  SourceInfo info;
  EXPECT_EQ(read_ply_buffer(text, "many.ply", {}, &info).size(), 1u);
  EXPECT_EQ(info.warnings.size(), SourceInfo::kMaxWarnings);
  EXPECT_EQ(info.warnings.size() + info.warnings_dropped, 5000u);
}

// What would change how the body is read still fails: a misspelt element or property, a
// keyword that is binary junk or a number (end_header missing).
TEST(ReadWarnings, MalformedElementsAndPropertiesStillFail) {
  const std::string head = "ply\nformat binary_little_endian 1.0\nelement vertex 1\n";
  const std::string xyz = "property float x\nproperty float y\nproperty float z\n";
  const std::pair<std::string, std::string> cases[] = {
      {head + xyz + "elemnt face 1\nproperty list uchar int vertex_indices\nend_header\n",
       "line 7: unknown header keyword 'elemnt' (a misspelt 'element'?)"},
      {head + "property float x\nproperty float y\npropety float z\nend_header\n",
       "line 6: unknown header keyword 'propety' (a misspelt 'property'?)"},
      {head + xyz + "element face 1\nproperty list uchar\nend_header\n",
       "line 8: expected 'property list <count type> <item type> <name>'"},
      {head + xyz + "element face\nend_header\n", "line 7: expected 'element <name> <count>'"},
      {head + xyz + "\x01\x02 junk\nend_header\n", "line 7: unknown header keyword '\\x01\\x02'"},
  };
  for (const auto& [text, message] : cases) {
    try {
      read_ply_buffer(text, "bad.ply");
      ADD_FAILURE() << text << " was read";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
}

std::string float_pcd(double x0, double y0) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n"
                "%.17g %.17g 3\n%.17g %.17g 3\n%.17g %.17g 4\n",
                x0, y0, x0 + 10, y0 + 1, x0 + 5, y0 + 10);
  return buf;
}

// A float PCD a million units from the origin holds coordinates in steps of 1/16: one warning
// saying so. The same cloud near the origin, and double coordinates, say nothing.
TEST(ReadWarnings, FloatCoordinatesFarFromTheOriginWarnOnce) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "far.pcd") << float_pcd(1e6, 2000);
  std::ofstream(dir / "near.pcd") << float_pcd(0, 0);
  SourceInfo far, near;
  EXPECT_EQ(read_cloud(dir / "far.pcd", {}, &far).size(), 3u);
  ASSERT_EQ(far.warnings.size(), 1u);
  EXPECT_NE(far.warnings[0].find("far.pcd: coordinates are 32-bit floats up to 1.00001e+06 from "
                                 "the origin, so they are quantized to steps of 0.0625 there"),
            std::string::npos)
      << far.warnings[0];
  read_cloud(dir / "near.pcd", {}, &near);
  EXPECT_TRUE(near.warnings.empty()) << near.warnings[0];

  // PLY alike; a double PLY at the same place is exact.
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty TYPE x\n"
      "property TYPE y\nproperty TYPE z\nend_header\n"
      "1000000 0 0\n1000001 1 0\n";
  for (const char* type : {"float", "double"}) {
    std::string text = ply;
    for (std::size_t at; (at = text.find("TYPE")) != std::string::npos;) text.replace(at, 4, type);
    std::ofstream(dir / "far.ply") << text;
    SourceInfo info;
    read_cloud(dir / "far.ply", {}, &info);
    EXPECT_EQ(info.warnings.size(), std::string(type) == "float" ? 1u : 0u) << type;
  }
  std::filesystem::remove_all(dir);
}

// Strict reading rejects non-finite points, except in an organized PCD, where they are the
// pixels that saw nothing (as the usage text of `speclink info` says).
TEST(ReadWarnings, StrictReadingExemptsOrganizedClouds) {
  const auto dir = test::scratch_dir();
  const std::string head =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  std::ofstream(dir / "frame.pcd") << head
                                   << "WIDTH 2\nHEIGHT 2\nPOINTS 4\nDATA ascii\n"
                                      "0 0 1\nnan nan nan\n1 0 1\n1 1 1\n";
  std::ofstream(dir / "list.pcd") << head
                                  << "WIDTH 4\nHEIGHT 1\nPOINTS 4\nDATA ascii\n"
                                     "0 0 1\nnan nan nan\n1 0 1\n1 1 1\n";
  ReadOptions strict;
  strict.reject_nonfinite = true;
  const PointCloud frame = read_cloud(dir / "frame.pcd", strict);
  EXPECT_EQ(frame.size(), 3u);
  EXPECT_EQ(frame.grid.cell_point[1], -1);
  EXPECT_THROW(read_cloud(dir / "list.pcd", strict), FileError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace speclink
