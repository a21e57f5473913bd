// Text clouds: XYZ, CSV and Leica PTS, columns named by a header, by the caller, or by their
// values (normals only where they are unit vectors; 0-255 integers are colour).
#include "speclink/io/xyz.h"

#include <gtest/gtest.h>

#include <fstream>
#include <stdexcept>

#include "speclink/core/error.h"
#include "test_paths.h"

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

std::vector<double> values(const PointCloud& c, const char* channel) {
  const Channel* ch = c.find_channel(channel);
  return ch ? ch->values : std::vector<double>{};
}

std::string error_of(std::string_view text, const ReadOptions& options = {},
                     std::string* where = nullptr) {
  try {
    read_xyz_buffer(text, "t.xyz", options);
  } catch (const FileError& e) {
    if (where) *where = e.where();
    return e.message();
  }
  return "";
}

// x y z r g b: colour, never normals (a scene with "source": "auto" would shade by them).
TEST(Xyz, RgbColumnsAreColourNotNormals) {
  SourceInfo info;
  const PointCloud c =
      read_xyz_buffer("0.1 0.2 0.3 255 128 0\n0.4 0.5 0.6 12 0 7\n", "scan.xyz", {}, &info);
  EXPECT_FALSE(c.has_normals());
  EXPECT_EQ(values(c, "red"), (std::vector<double>{255, 12}));
  EXPECT_EQ(values(c, "green"), (std::vector<double>{128, 0}));
  EXPECT_EQ(values(c, "blue"), (std::vector<double>{0, 7}));
  EXPECT_EQ(c.find_channel("red")->type, ScalarType::kUInt8);
  EXPECT_EQ(info.columns,
            (std::vector<std::string>{
                "1-3 x y z", "4-6 red green blue (colour: integers 0-255, not unit vectors)"}));
}

// Unit vectors are normals, even written to three decimals, and 0 0 0 marks a missing one.
TEST(Xyz, UnitVectorsAreNormals) {
  SourceInfo info;
  const PointCloud c = read_xyz_buffer("0 0 0 0.577 0.577 0.577 7\n1 0 0 0 0 0 8\n0 1 0 0 -1 0 9\n",
                                       "n.xyz", {}, &info);
  ASSERT_TRUE(c.has_normals());
  EXPECT_EQ(c.normals[2], glm::vec3(0, -1, 0));
  EXPECT_EQ(values(c, "scalar_7"), (std::vector<double>{7, 8, 9}));
  EXPECT_EQ(info.columns[1], "4-6 nx ny nz (normals: every row a unit vector)");
  EXPECT_EQ(info.columns[2], "7 scalar_7");

  // One row that is not unit, and they are channels.
  const PointCloud d = read_xyz_buffer("0 0 0 0.577 0.577 0.577\n1 0 0 0.5 0.5 0\n", "d.xyz");
  EXPECT_FALSE(d.has_normals());
  EXPECT_EQ(values(d, "scalar_4"), (std::vector<double>{0.577, 0.5}));
  EXPECT_EQ(d.find_channel("scalar_4")->type, ScalarType::kFloat64);
}

// Leica's column order, in a plain text file: x y z intensity r g b.
TEST(Xyz, SevenColumnsAreIntensityAndColour) {
  SourceInfo info;
  const PointCloud c =
      read_xyz_buffer("1.5 2.5 3.5 -1024 10 20 30\n4 5 6 2047 255 0 1\n", "s.txt", {}, &info);
  EXPECT_FALSE(c.has_normals());
  EXPECT_EQ(values(c, "intensity"), (std::vector<double>{-1024, 2047}));
  EXPECT_EQ(c.find_channel("intensity")->type, ScalarType::kInt16);
  EXPECT_EQ(values(c, "blue"), (std::vector<double>{30, 1}));
  EXPECT_EQ(info.columns[1], "4 intensity (Leica's x y z intensity r g b)");
}

// A Leica PTS file: a count line, then the points; one block per scan position.
TEST(Xyz, PtsBlocks) {
  SourceInfo info;
  const PointCloud c = read_xyz_buffer(
      "3\n"
      "-1.2344 0.5331 2.0101 -1490 71 80 92\n"
      "-1.2355 0.5329 2.0118 -1502 70 79 91\n"
      "-1.2361 0.5334 2.0125 -1488 72 81 93\n"
      "2\r\n"
      "10.5 -3.25 0.125 12 200 201 202\r\n"
      "10.6 -3.25 0.126 15 199 200 201\r\n",
      "scan.pts", {}, &info);
  ASSERT_EQ(c.size(), 5u);
  EXPECT_EQ(c.positions[4], glm::dvec3(10.6, -3.25, 0.126));
  EXPECT_EQ(values(c, "intensity"), (std::vector<double>{-1490, -1502, -1488, 12, 15}));
  EXPECT_EQ(values(c, "red"), (std::vector<double>{71, 70, 72, 200, 199}));
  EXPECT_EQ(info.format, "pts");
  EXPECT_EQ(info.points_in_file, 5u);

  // x y z and x y z intensity.
  const PointCloud plain = read_xyz_buffer("2\n1 2 3\n4 5 6\n", "p.pts");
  EXPECT_EQ(plain.size(), 2u);
  EXPECT_TRUE(plain.channels.empty());
  const PointCloud with_i = read_xyz_buffer("1\n1 2 3 -7\n0\n1\n4 5 6 9\n", "i.pts");
  EXPECT_EQ(values(with_i, "intensity"), (std::vector<double>{-7, 9}));
}

// Counts that disagree with the points say which block and where.
TEST(Xyz, PtsCountsMustMatch) {
  std::string where;
  EXPECT_NE(error_of("3\n1 2 3\n4 5 6\n", {}, &where)
                .find("the file ends 2 points into the 3 "
                      "the PTS block at line 1 announces"),
            std::string::npos);
  EXPECT_EQ(where, "line 3");
  EXPECT_NE(error_of("3\n1 2 3\n4 5 6\n2\n1 2 3\n", {}, &where)
                .find("1 values, expected 3 like the first line (point 3 of the 3 the PTS "
                      "block at line 1 announces)"),
            std::string::npos);
  EXPECT_EQ(where, "line 4");
  EXPECT_NE(error_of("1\n1 2 3\n4 5 6\n", {}, &where)
                .find("expected a PTS point count (a line holding one whole number) after the "
                      "1 points of the block at line 1, found 3 values"),
            std::string::npos);
  EXPECT_EQ(where, "line 3");
  ReadOptions small;
  small.max_points = 10;
  EXPECT_NE(error_of("11\n1 2 3\n", small).find("PTS block of 11 points, more than the 10"),
            std::string::npos);
}

// Names from the caller win over the values and over the file's own header line.
TEST(Xyz, ColumnNamesFromTheCaller) {
  ReadOptions o;
  o.columns = parse_column_names("x,y,z,nx,ny,nz");
  SourceInfo info;
  const PointCloud c = read_xyz_buffer("1 2 3 255 128 0\n", "a.xyz", o, &info);
  ASSERT_TRUE(c.has_normals());
  EXPECT_EQ(c.normals[0], glm::vec3(255, 128, 0));
  EXPECT_EQ(info.columns, (std::vector<std::string>{"1-6 x y z nx ny nz (as given)"}));

  o.columns = parse_column_names("z y x _ intensity");
  const PointCloud d = read_xyz_buffer("X,Y,Z,skip,I\n3,2,1,9,0.5\n", "a.csv", o);
  EXPECT_EQ(d.positions[0], glm::dvec3(1, 2, 3));
  ASSERT_EQ(d.channels.size(), 1u);
  EXPECT_EQ(d.channels[0].name, "intensity");

  std::string where;
  EXPECT_NE(error_of("1 2 3 4\n", o, &where).find("4 values, but 5 columns are named (as given)"),
            std::string::npos);
  EXPECT_EQ(where, "line 1");
}

TEST(Xyz, HeaderNames) {
  SourceInfo info;
  const PointCloud c =
      read_xyz_buffer("\"X\",\"Y\",\"Z\",R,G,B,nx\n1,2,3,4,5,6,0.5\n", "h.csv", {}, &info);
  EXPECT_EQ(values(c, "red"), (std::vector<double>{4}));
  EXPECT_EQ(values(c, "nx"), (std::vector<double>{0.5}));  // alone: a channel
  EXPECT_FALSE(c.has_normals());
  EXPECT_EQ(info.columns[0], "1-7 x y z red green blue nx (header line 1)");
  EXPECT_EQ(info.columns[1], "nx ny nz are channels: not all three are named");
  EXPECT_NE(
      error_of("x,y,x\n1,2,3\n").find("header line: expected the column x once, found it 2 times"),
      std::string::npos);
}

TEST(Xyz, ColumnNameLists) {
  EXPECT_EQ(parse_column_names("X Y Z r g b"),
            (std::vector<std::string>{"x", "y", "z", "red", "green", "blue"}));
  for (const char* bad : {"", "x,y", "x,y,z,nx", "x,y,z,i,i", "x,y,z,z"})
    EXPECT_THROW(parse_column_names(bad), std::invalid_argument) << bad;
  EXPECT_EQ(parse_column_names("x,y,z,_,_").size(), 5u);
}

TEST(Xyz, ChannelTypesAreTheNarrowestThatHoldTheValues) {
  const PointCloud c = read_xyz_buffer(
      "0 0 0 1 -1 300 70000 -70000 5000000000 0.5\n"
      "1 0 0 2 -2 65535 70001 -1 1 1\n",
      "t.xyz");
  const ScalarType expected[] = {ScalarType::kUInt8,  ScalarType::kInt16, ScalarType::kUInt16,
                                 ScalarType::kInt32,  ScalarType::kInt32, ScalarType::kFloat64,
                                 ScalarType::kFloat64};
  ASSERT_EQ(c.channels.size(), 7u);
  for (std::size_t i = 0; i < 7; ++i) EXPECT_EQ(c.channels[i].type, expected[i]) << i;
}

// Column names for a file that is not text are an error, not ignored.
TEST(Xyz, ColumnNamesForAPlyFileFail) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "a.ply") << "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                  "property float y\nproperty float z\nend_header\n1 2 3\n";
  ReadOptions o;
  o.columns = parse_column_names("x,y,z");
  EXPECT_THROW(read_cloud(dir / "a.ply", o), FileError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace speclink
