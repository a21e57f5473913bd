// Tests of the PLY reader and writer on the Stanford bunny files and on synthetic files built
// byte by byte here (independently of the library's writer).
#include "speclink/io/ply.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "speclink/core/error.h"
#include "test_paths.h"

namespace speclink {
namespace {

static_assert(std::endian::native == std::endian::little, "these tests build bytes on x86");

constexpr PlyEncoding kEncodings[] = {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                      PlyEncoding::kBinaryBigEndian};

const char* encoding_text(PlyEncoding encoding) {
  switch (encoding) {
    case PlyEncoding::kAscii:
      return "ascii";
    case PlyEncoding::kBinaryLittleEndian:
      return "binary_little_endian";
    case PlyEncoding::kBinaryBigEndian:
      return "binary_big_endian";
  }
  return "";
}

// `v` rounded to float, the value a PLY float property holds. Through a volatile so that the
// rounding is not optimised away (GCC 12 -O2 dropped float(...) in glm::dvec3(float(...))).
double as_float(double v) {
  volatile float f = static_cast<float>(v);
  return f;
}

// --- A tiny PLY builder of the tests' own -------------------------------------------------

struct Prop {
  std::string type;  // PLY type name, as written in the header
  std::string name;
  std::string count_type;  // set for list properties
};

struct Elem {
  std::string name;
  std::vector<Prop> props;
  // Each row's values in order; a list contributes its count and then its items.
  std::vector<std::vector<double>> rows;
};

template <class T>
void put(std::string& out, double v, bool big_endian) {
  const T value = static_cast<T>(v);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if (big_endian) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

void put_value(std::string& out, const std::string& type, double v, PlyEncoding encoding) {
  const bool big = encoding == PlyEncoding::kBinaryBigEndian;
  if (encoding == PlyEncoding::kAscii) {
    char buf[64];
    if (type == "float" || type == "float32") {
      std::snprintf(buf, sizeof buf, "%.9g ", static_cast<double>(static_cast<float>(v)));
    } else if (type == "double" || type == "float64") {
      std::snprintf(buf, sizeof buf, "%.17g ", v);
    } else {
      std::snprintf(buf, sizeof buf, "%lld ", static_cast<long long>(v));
    }
    out += buf;
  } else if (type == "char" || type == "int8") {
    put<std::int8_t>(out, v, big);
  } else if (type == "uchar" || type == "uint8") {
    put<std::uint8_t>(out, v, big);
  } else if (type == "short" || type == "int16") {
    put<std::int16_t>(out, v, big);
  } else if (type == "ushort" || type == "uint16") {
    put<std::uint16_t>(out, v, big);
  } else if (type == "int" || type == "int32") {
    put<std::int32_t>(out, v, big);
  } else if (type == "uint" || type == "uint32") {
    put<std::uint32_t>(out, v, big);
  } else if (type == "float" || type == "float32") {
    put<float>(out, v, big);
  } else if (type == "double" || type == "float64") {
    put<double>(out, v, big);
  } else {
    ADD_FAILURE() << "test builder: unknown type " << type;
  }
}

std::string build_ply(PlyEncoding encoding, const std::vector<Elem>& elements,
                      const std::string& extra_header = "", const std::string& eol = "\n") {
  std::string out = "ply" + eol + "format " + encoding_text(encoding) + " 1.0" + eol;
  out += extra_header;
  for (const Elem& e : elements) {
    out += "element " + e.name + " " + std::to_string(e.rows.size()) + eol;
    for (const Prop& p : e.props) {
      out += p.count_type.empty()
                 ? "property " + p.type + " " + p.name + eol
                 : "property list " + p.count_type + " " + p.type + " " + p.name + eol;
    }
  }
  out += "end_header" + eol;
  for (const Elem& e : elements) {
    for (const std::vector<double>& row : e.rows) {
      std::size_t i = 0;
      for (const Prop& p : e.props) {
        if (p.count_type.empty()) {
          put_value(out, p.type, row.at(i++), encoding);
        } else {
          const std::size_t n = static_cast<std::size_t>(row.at(i));
          put_value(out, p.count_type, row.at(i++), encoding);
          for (std::size_t k = 0; k < n; ++k) put_value(out, p.type, row.at(i++), encoding);
        }
      }
      EXPECT_EQ(i, row.size()) << "test builder: row of element " << e.name;
      if (encoding == PlyEncoding::kAscii) out += eol;
    }
  }
  return out;
}

PointCloud read_bytes(const std::string& bytes, std::vector<glm::uvec3>* triangles = nullptr,
                      SourceInfo* info = nullptr, const ReadOptions& options = {}) {
  return read_ply_buffer(bytes, "test.ply", options, info, triangles);
}

void write_file(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

std::string read_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void expect_same_cloud(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.position_type, b.position_type);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.positions[i], b.positions[i]) << i;
  ASSERT_EQ(a.normals.size(), b.normals.size());
  if (a.has_normals()) {
    EXPECT_EQ(a.normal_type, b.normal_type);
  }
  for (std::size_t i = 0; i < a.normals.size(); ++i) ASSERT_EQ(a.normals[i], b.normals[i]) << i;
  ASSERT_EQ(a.channels.size(), b.channels.size());
  for (std::size_t c = 0; c < a.channels.size(); ++c) {
    EXPECT_EQ(a.channels[c].name, b.channels[c].name);
    EXPECT_EQ(a.channels[c].type, b.channels[c].type) << a.channels[c].name;
    EXPECT_EQ(a.channels[c].values, b.channels[c].values) << a.channels[c].name;
  }
  EXPECT_EQ(a.grid.width, b.grid.width);
  EXPECT_EQ(a.grid.height, b.grid.height);
  EXPECT_EQ(a.grid.cell_point, b.grid.cell_point);
  EXPECT_EQ(a.nonfinite_dropped, b.nonfinite_dropped);
}

// --- Real files ---------------------------------------------------------------------------

TEST(PlyRealFileTest, Bun000IsARangeScanWithGridAndSensor) {
  const auto path = test::data_dir() / "stanford-bunny/scans/bun000.ply";
  SourceInfo info;
  const PointCloud cloud = read_ply(path, {}, &info);
  ASSERT_EQ(cloud.size(), 40256u);
  EXPECT_NO_THROW(cloud.check_consistent());
  EXPECT_EQ(cloud.position_type, ScalarType::kFloat32);
  EXPECT_FALSE(cloud.has_normals());
  EXPECT_TRUE(cloud.channels.empty());
  EXPECT_EQ(cloud.nonfinite_dropped, 0u);
  // First vertex line: "-0.06325 0.0359793 0.0420873".
  EXPECT_EQ(cloud.positions[0], glm::dvec3(-0.06325f, 0.0359793f, 0.0420873f));

  ASSERT_EQ(cloud.grid.width, 512u);
  ASSERT_EQ(cloud.grid.height, 400u);
  ASSERT_EQ(cloud.grid.cell_point.size(), 512u * 400u);
  std::set<std::int32_t> seen;
  for (std::int32_t cell : cloud.grid.cell_point) {
    if (cell < 0) {
      EXPECT_EQ(cell, -1);
      continue;
    }
    EXPECT_LT(cell, 40256);
    EXPECT_TRUE(seen.insert(cell).second) << "point " << cell << " in two cells";
  }
  EXPECT_EQ(seen.size(), 40256u);  // every point sits in exactly one cell

  ASSERT_EQ(cloud.scans.size(), 1u);
  EXPECT_EQ(cloud.scans[0].source, path.string());
  EXPECT_EQ(cloud.scans[0].point_count, 40256u);
  EXPECT_EQ(cloud.scans[0].sensor.kind, Sensor::Kind::kDirection);
  EXPECT_EQ(cloud.scans[0].sensor.direction, glm::dvec3(0, 0, 1));

  EXPECT_EQ(info.format, "ply");
  EXPECT_EQ(info.encoding, "ascii");
  EXPECT_EQ(info.points_in_file, 40256u);
  EXPECT_EQ(info.other_elements, std::vector<std::string>{"range_grid 204800 (list)"});
}

TEST(PlyRealFileTest, BunZipperHasTrianglesAndChannels) {
  const auto path = test::data_dir() / "stanford-bunny/reconstruction/bun_zipper.ply";
  SourceInfo info;
  std::vector<glm::uvec3> triangles;
  const PointCloud cloud = read_ply(path, {}, &info, &triangles);
  ASSERT_EQ(cloud.size(), 35947u);
  ASSERT_EQ(triangles.size(), 69451u);
  for (const glm::uvec3& t : triangles) {
    ASSERT_LT(t.x, 35947u);
    ASSERT_LT(t.y, 35947u);
    ASSERT_LT(t.z, 35947u);
  }
  ASSERT_EQ(cloud.channels.size(), 2u);
  EXPECT_EQ(cloud.channels[0].name, "confidence");
  EXPECT_EQ(cloud.channels[1].name, "intensity");
  const Channel* confidence = cloud.find_channel("confidence");
  ASSERT_NE(confidence, nullptr);
  EXPECT_EQ(confidence->type, ScalarType::kFloat32);
  // First vertex line: "-0.0378297 0.12794 0.00447467 0.850855 0.5".
  EXPECT_EQ(confidence->values[0], static_cast<double>(0.850855f));
  EXPECT_EQ(cloud.find_channel("intensity")->values[0], 0.5);
  EXPECT_EQ(cloud.positions[0], glm::dvec3(-0.0378297f, 0.12794f, 0.00447467f));
  EXPECT_TRUE(cloud.grid.empty());
  EXPECT_EQ(cloud.scans.at(0).sensor.kind, Sensor::Kind::kNone);
  EXPECT_EQ(info.other_elements, std::vector<std::string>{"face 69451 (list)"});

  // Without a triangle output the faces are skipped, and the cloud is the same.
  const PointCloud points_only = read_ply(path);
  expect_same_cloud(points_only, cloud);
}

// --- Encodings and types -------------------------------------------------------------------

// Vertices with many types, a list on the vertex, a face element and a trailing element.
std::vector<Elem> mixed_elements() {
  Elem vertex{"vertex",
              {{"float", "x"},
               {"float", "y"},
               {"float", "z"},
               {"float", "nx"},
               {"float", "ny"},
               {"float", "nz"},
               {"uchar", "red"},
               {"uchar", "green"},
               {"uchar", "blue"},
               {"int", "tag", "uchar"},
               {"short", "ring"},
               {"double", "time"},
               {"float", "intensity"}},
              {}};
  for (int i = 0; i < 5; ++i) {
    std::vector<double> row = {
        0.1 * i, -2.5 + i,  1e3 * i, 0, 0.6,
        0.8,     255.0 - i, 17,      0, double(i)};  // list count i, then i items
    for (int k = 0; k < i; ++k) row.push_back(1000 * k - 7);
    row.insert(row.end(), {-300.0 * i, 1.0 / 3.0 + i, 0.25 * i});
    vertex.rows.push_back(row);
  }
  Elem face{"face", {{"int", "vertex_indices", "uchar"}}, {{3, 0, 1, 2}, {4, 1, 2, 3, 4}}};
  Elem tail{"material", {{"float", "shininess"}, {"uint", "ids", "ushort"}}, {{0.5, 2, 7, 8}}};
  return {vertex, face, tail};
}

void expect_mixed_cloud(const PointCloud& cloud, const std::vector<glm::uvec3>& triangles) {
  ASSERT_EQ(cloud.size(), 5u);
  ASSERT_TRUE(cloud.has_normals());
  EXPECT_EQ(cloud.normal_type, ScalarType::kFloat32);
  EXPECT_EQ(cloud.position_type, ScalarType::kFloat32);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(cloud.positions[i], glm::dvec3(as_float(0.1 * i), -2.5 + i, 1e3 * i));
    EXPECT_EQ(cloud.normals[i], glm::vec3(0, 0.6f, 0.8f));
  }
  ASSERT_EQ(cloud.channels.size(), 6u);
  const char* names[] = {"red", "green", "blue", "ring", "time", "intensity"};
  const ScalarType types[] = {ScalarType::kUInt8, ScalarType::kUInt8,   ScalarType::kUInt8,
                              ScalarType::kInt16, ScalarType::kFloat64, ScalarType::kFloat32};
  for (int c = 0; c < 6; ++c) {
    const Channel* channel = cloud.find_channel(names[c]);
    ASSERT_NE(channel, nullptr) << names[c];
    EXPECT_EQ(channel->type, types[c]);
  }
  EXPECT_EQ(cloud.find_channel("tag"), nullptr);  // the list is skipped
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(cloud.find_channel("red")->values[i], 255 - i);
    EXPECT_EQ(cloud.find_channel("ring")->values[i], -300 * i);
    EXPECT_EQ(cloud.find_channel("time")->values[i], 1.0 / 3.0 + i);
    EXPECT_EQ(cloud.find_channel("intensity")->values[i], 0.25 * i);
  }
  const std::vector<glm::uvec3> expected = {{0, 1, 2}, {1, 2, 3}, {1, 3, 4}};
  EXPECT_EQ(triangles, expected);
}

TEST(PlyEncodingTest, EachEncodingOfTheSameDataGivesTheSameCloud) {
  std::vector<PointCloud> clouds;
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    std::vector<glm::uvec3> triangles;
    SourceInfo info;
    clouds.push_back(read_bytes(build_ply(encoding, mixed_elements()), &triangles, &info));
    expect_mixed_cloud(clouds.back(), triangles);
    EXPECT_EQ(info.encoding, encoding_text(encoding));
    EXPECT_EQ(info.points_in_file, 5u);
    const std::vector<std::string> others = {"face 2 (list)", "material 1 (list)"};
    EXPECT_EQ(info.other_elements, others);
  }
  expect_same_cloud(clouds[0], clouds[1]);
  expect_same_cloud(clouds[0], clouds[2]);
}

TEST(PlyEncodingTest, BigEndianBytesAreDecoded) {
  // 1.5f is 0x3fc00000; big endian puts 0x3f first.
  std::string bytes =
      "ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nproperty ushort c\nend_header\n";
  bytes += std::string("\x3f\xc0\x00\x00", 4) + std::string("\xc0\x00\x00\x00", 4) +
           std::string("\x00\x00\x00\x00", 4) + std::string("\x01\x02", 2);
  const PointCloud cloud = read_bytes(bytes);
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_EQ(cloud.positions[0], glm::dvec3(1.5, -2.0, 0.0));
  EXPECT_EQ(cloud.channels.at(0).values.at(0), 0x0102);
}

struct TypeCase {
  const char* name;
  const char* alias;
  ScalarType type;
  std::vector<double> values;
};

std::vector<TypeCase> type_cases() {
  return {
      {"char", "int8", ScalarType::kInt8, {-128, -1, 0, 127}},
      {"uchar", "uint8", ScalarType::kUInt8, {0, 1, 200, 255}},
      {"short", "int16", ScalarType::kInt16, {-32768, -2, 12345, 32767}},
      {"ushort", "uint16", ScalarType::kUInt16, {0, 7, 40000, 65535}},
      {"int", "int32", ScalarType::kInt32, {-2147483648.0, -5, 99, 2147483647.0}},
      {"uint", "uint32", ScalarType::kUInt32, {0, 3, 3000000000.0, 4294967295.0}},
      {"float",
       "float32",
       ScalarType::kFloat32,
       {double(std::numeric_limits<float>::max()), double(std::numeric_limits<float>::min()),
        double(0.1f), -double(std::numeric_limits<float>::denorm_min())}},
      {"double",
       "float64",
       ScalarType::kFloat64,
       {std::numeric_limits<double>::max(), std::numeric_limits<double>::denorm_min(), 0.1,
        -1.0 / 3.0}},
  };
}

TEST(PlyTypeTest, EveryScalarTypeIsReadInEveryEncodingAndByItsAlias) {
  for (const TypeCase& tc : type_cases()) {
    for (const char* spelling : {tc.name, tc.alias}) {
      for (PlyEncoding encoding : kEncodings) {
        SCOPED_TRACE(std::string(spelling) + " " + encoding_text(encoding));
        Elem vertex{
            "vertex", {{spelling, "x"}, {spelling, "y"}, {spelling, "z"}, {spelling, "value"}}, {}};
        for (double v : tc.values) {
          // Coordinates: small values every type can hold; the channel: the extremes.
          vertex.rows.push_back({1, 2, 3, v});
        }
        const PointCloud cloud = read_bytes(build_ply(encoding, {vertex}));
        ASSERT_EQ(cloud.size(), tc.values.size());
        EXPECT_EQ(cloud.position_type, tc.type);
        EXPECT_EQ(cloud.positions[0], glm::dvec3(1, 2, 3));
        ASSERT_EQ(cloud.channels.size(), 1u);
        EXPECT_EQ(cloud.channels[0].type, tc.type);
        EXPECT_EQ(cloud.channels[0].values, tc.values);
      }
    }
  }
}

TEST(PlyTypeTest, EveryScalarTypeRoundTripsThroughTheWriter) {
  const auto dir = test::scratch_dir();
  PointCloud cloud;
  cloud.positions = {{1, 2, 3}, {-4, 5.5, 6}, {7, 8, -9.25}, {0, 0, 0}};
  for (const TypeCase& tc : type_cases())
    cloud.channels.push_back(Channel{std::string("c_") + tc.name, tc.type, tc.values});
  for (ScalarType position_type : {ScalarType::kFloat32, ScalarType::kFloat64}) {
    cloud.position_type = position_type;
    for (PlyEncoding encoding : kEncodings) {
      SCOPED_TRACE(encoding_text(encoding));
      const auto path = dir / "types.ply";
      write_ply(path, cloud, encoding);
      const PointCloud back = read_ply(path);
      expect_same_cloud(back, cloud);
    }
  }
}

TEST(PlyWriteTest, RoundTripsNormalsChannelsAndEveryEncoding) {
  const auto dir = test::scratch_dir();
  PointCloud cloud;
  for (int i = 0; i < 100; ++i) {
    cloud.positions.push_back(
        glm::dvec3(as_float(i * 0.37), as_float(-i * 1.1), as_float(i * i * 1e-3)));
    cloud.normals.push_back(glm::normalize(glm::vec3(1.0f, float(i), 2.0f)));
  }
  cloud.channels.push_back(Channel{"red", ScalarType::kUInt8, {}});
  cloud.channels.push_back(Channel{"confidence", ScalarType::kFloat32, {}});
  for (int i = 0; i < 100; ++i) {
    cloud.channels[0].values.push_back(i * 2);
    cloud.channels[1].values.push_back(as_float(1.0 / (i + 1)));
  }
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    const auto path = dir / "cloud.ply";
    write_ply(path, cloud, encoding);
    SourceInfo info;
    const PointCloud back = read_ply(path, {}, &info);
    expect_same_cloud(back, cloud);
    EXPECT_EQ(info.encoding, encoding_text(encoding));
    EXPECT_EQ(read_file(path).rfind(std::string("ply\nformat ") + encoding_text(encoding), 0), 0u);
  }
}

TEST(PlyWriteTest, WritesTheStoredTypesAndLittleEndianByDefault) {
  const auto path = test::scratch_dir() / "one.ply";
  PointCloud cloud;
  cloud.positions = {{1.5, 0, 0}};
  cloud.position_type = ScalarType::kFloat64;
  cloud.normals = {{0, 0, 1}};
  cloud.channels.push_back(Channel{"label", ScalarType::kUInt16, {513}});
  write_ply(path, cloud);
  const std::string bytes = read_file(path);
  const std::string header_end = "end_header\n";
  const std::size_t body = bytes.find(header_end) + header_end.size();
  const std::string header = bytes.substr(0, body);
  EXPECT_NE(header.find("format binary_little_endian 1.0\n"), std::string::npos);
  EXPECT_NE(header.find("element vertex 1\n"), std::string::npos);
  EXPECT_NE(header.find("property double x\nproperty double y\nproperty double z\n"),
            std::string::npos);
  EXPECT_NE(header.find("property float nx\nproperty float ny\nproperty float nz\n"),
            std::string::npos);
  EXPECT_NE(header.find("property ushort label\n"), std::string::npos);
  ASSERT_EQ(bytes.size(), body + 3 * 8 + 3 * 4 + 2);
  double x;
  std::memcpy(&x, bytes.data() + body, 8);
  EXPECT_EQ(x, 1.5);
  EXPECT_EQ(bytes.substr(bytes.size() - 2), std::string("\x01\x02", 2));
}

TEST(PlyWriteTest, AsciiPrintsShortestRoundTripNumbers) {
  const auto path = test::scratch_dir() / "ascii.ply";
  PointCloud cloud;
  cloud.position_type = ScalarType::kFloat64;
  cloud.positions = {{0.1, 1e6 + 1e-7, -1.0 / 3.0}};
  cloud.channels.push_back(Channel{"f", ScalarType::kFloat32, {as_float(0.1)}});
  write_ply(path, cloud, PlyEncoding::kAscii);
  const std::string text = read_file(path);
  EXPECT_NE(text.find("\n0.1 1000000.0000001 -0.3333333333333333 0.1\n"), std::string::npos)
      << text;
  const PointCloud back = read_ply(path);
  expect_same_cloud(back, cloud);
}

TEST(PlyWriteTest, MissingDirectoryIsAFileErrorAndLeavesNoFiles) {
  const auto dir = test::scratch_dir();
  PointCloud cloud;
  cloud.positions = {{1, 2, 3}};
  try {
    write_ply(dir / "no-such-dir" / "x.ply", cloud);
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_NE(e.message().find("does not exist"), std::string::npos) << e.what();
    EXPECT_NE(e.file().find("x.ply"), std::string::npos);
  }
  // A good write leaves exactly the target, no temporary file.
  write_ply(dir / "good.ply", cloud);
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    names.push_back(entry.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"good.ply"});
}

TEST(PlyWriteTest, RejectsChannelNamesThatCannotBeProperties) {
  const auto dir = test::scratch_dir();
  PointCloud cloud;
  cloud.positions = {{1, 2, 3}};
  cloud.channels.push_back(Channel{"two words", ScalarType::kFloat32, {1}});
  EXPECT_THROW(write_ply(dir / "a.ply", cloud), FileError);
  cloud.channels[0].name = "x";
  EXPECT_THROW(write_ply(dir / "a.ply", cloud), FileError);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
}

TEST(PlyWriteTest, OverwritesAnExistingFile) {
  const auto path = test::scratch_dir() / "over.ply";
  write_file(path, "old contents");
  PointCloud cloud;
  cloud.positions = {{1, 2, 3}, {4, 5, 6}};
  write_ply(path, cloud, PlyEncoding::kBinaryBigEndian);
  expect_same_cloud(read_ply(path), cloud);
}

// --- Precision -----------------------------------------------------------------------------

TEST(PlyPrecisionTest, BinaryDoubleCoordinatesStayExact) {
  std::vector<glm::dvec3> expected;
  Elem vertex{"vertex", {{"double", "x"}, {"double", "y"}, {"double", "z"}}, {}};
  for (int i = 0; i < 50; ++i) {
    const glm::dvec3 p(1e6 + i * 1e-7, 2e6 + 0.001 * i + 1e-9, -1e6 - i * 3.3e-8);
    expected.push_back(p);
    vertex.rows.push_back({p.x, p.y, p.z});
  }
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    const PointCloud cloud = read_bytes(build_ply(encoding, {vertex}));
    EXPECT_EQ(cloud.position_type, ScalarType::kFloat64);
    ASSERT_EQ(cloud.positions.size(), expected.size());
    for (std::size_t i = 0; i < expected.size(); ++i)
      ASSERT_EQ(cloud.positions[i], expected[i]) << i;
  }
}

TEST(PlyPrecisionTest, DoubleCoordinatesNotInOneTripleStayExact) {
  // x y z not adjacent (the per-property path, not the three-doubles fast path).
  Elem vertex{"vertex",
              {{"double", "z"}, {"float", "w"}, {"double", "x"}, {"double", "y"}},
              {{1e6 + 1e-9, 0.5, 3e6 + 2e-9, -7e6 - 4e-9}}};
  for (PlyEncoding encoding : kEncodings) {
    const PointCloud cloud = read_bytes(build_ply(encoding, {vertex}));
    ASSERT_EQ(cloud.size(), 1u);
    EXPECT_EQ(cloud.positions[0], glm::dvec3(3e6 + 2e-9, -7e6 - 4e-9, 1e6 + 1e-9));
    EXPECT_EQ(cloud.find_channel("w")->values[0], 0.5);
  }
}

// --- Elements and lists --------------------------------------------------------------------

TEST(PlyElementTest, ElementsBeforeTheVertexElementAreHandled) {
  Elem camera{"camera", {{"float", "view_px"}, {"float", "view_py"}, {"int", "id"}}, {{1, 2, 3}}};
  Elem face{"face",
            {{"uchar", "flags"}, {"uint", "vertex_index", "uint"}},
            {{1, 3, 2, 1, 0}, {0, 3, 0, 1, 3}}};
  Elem edge{"edge", {{"int", "vertex1"}, {"int", "vertex2"}}, {{0, 1}, {1, 2}, {2, 3}}};
  Elem vertex{"vertex",
              {{"float", "x"}, {"float", "y"}, {"float", "z"}},
              {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    std::vector<glm::uvec3> triangles;
    SourceInfo info;
    const PointCloud cloud =
        read_bytes(build_ply(encoding, {camera, face, edge, vertex}), &triangles, &info);
    ASSERT_EQ(cloud.size(), 4u);
    EXPECT_EQ(cloud.positions[3], glm::dvec3(0, 0, 1));
    const std::vector<glm::uvec3> expected = {{2, 1, 0}, {0, 1, 3}};
    EXPECT_EQ(triangles, expected);
    const std::vector<std::string> others = {"camera 1", "face 2 (list)", "edge 3"};
    EXPECT_EQ(info.other_elements, others);
  }
}

TEST(PlyElementTest, ListPropertiesOnTheVertexAreSkipped) {
  Elem vertex{
      "vertex",
      {{"float", "first", "uchar"},
       {"float", "x"},
       {"double", "mid", "int"},
       {"float", "y"},
       {"float", "z"},
       {"short", "last", "ushort"}},
      {{0, 1, 0, 5, 6, 0}, {2, 9, 9, 4, 1, 2, 10, 5, 3, 6, 7, 8}, {1, -1, 7, 0, 8, 9, 2, -5, 5}}};
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    const PointCloud cloud = read_bytes(build_ply(encoding, {vertex}));
    ASSERT_EQ(cloud.size(), 3u);
    EXPECT_EQ(cloud.positions[0], glm::dvec3(1, 5, 6));
    EXPECT_EQ(cloud.positions[1], glm::dvec3(4, 10, 5));
    EXPECT_EQ(cloud.positions[2], glm::dvec3(7, 8, 9));
    EXPECT_TRUE(cloud.channels.empty());
  }
}

TEST(PlyElementTest, FacesAreFanTriangulated) {
  Elem vertex{"vertex", {{"float", "x"}, {"float", "y"}, {"float", "z"}}, {}};
  for (int i = 0; i < 6; ++i) vertex.rows.push_back({double(i), 0, 0});
  Elem face{"face",
            {{"int", "vertex_indices", "uchar"}},
            {{5, 0, 1, 2, 3, 4}, {2, 4, 5}, {3, 5, 4, 3}, {0}}};  // pentagon, edge, triangle, empty
  for (PlyEncoding encoding : kEncodings) {
    std::vector<glm::uvec3> triangles = {{9, 9, 9}};  // replaced, not appended to
    read_bytes(build_ply(encoding, {vertex, face}), &triangles);
    const std::vector<glm::uvec3> expected = {{0, 1, 2}, {0, 2, 3}, {0, 3, 4}, {5, 4, 3}};
    EXPECT_EQ(triangles, expected) << encoding_text(encoding);
  }
}

TEST(PlyElementTest, NormalsNeedAllThreeComponents) {
  Elem vertex{"vertex",
              {{"float", "x"}, {"float", "y"}, {"float", "z"}, {"float", "nx"}, {"float", "ny"}},
              {{1, 2, 3, 0.5, 0.25}}};
  const PointCloud cloud = read_bytes(build_ply(PlyEncoding::kAscii, {vertex}));
  EXPECT_FALSE(cloud.has_normals());
  ASSERT_EQ(cloud.channels.size(), 2u);
  EXPECT_EQ(cloud.channels[0].name, "nx");
  EXPECT_EQ(cloud.channels[1].values, std::vector<double>{0.25});
}

TEST(PlyElementTest, DoubleNormalsAreKeptAsNormalsWithTheirType) {
  Elem vertex{"vertex",
              {{"float", "nx"},
               {"float", "x"},
               {"float", "y"},
               {"float", "z"},
               {"double", "ny"},
               {"double", "nz"}},
              {{0.5, 1, 2, 3, 0.25, -1}}};
  for (PlyEncoding encoding : kEncodings) {
    const PointCloud cloud = read_bytes(build_ply(encoding, {vertex}));
    ASSERT_TRUE(cloud.has_normals());
    EXPECT_EQ(cloud.normal_type, ScalarType::kFloat32);  // the type of nx
    EXPECT_EQ(cloud.normals[0], glm::vec3(0.5f, 0.25f, -1.0f));
    EXPECT_TRUE(cloud.channels.empty());
  }
}

TEST(PlyElementTest, EmptyVertexElementGivesAnEmptyCloud) {
  Elem vertex{"vertex", {{"float", "x"}, {"float", "y"}, {"float", "z"}}, {}};
  for (PlyEncoding encoding : kEncodings) {
    SourceInfo info;
    const PointCloud cloud = read_bytes(build_ply(encoding, {vertex}), nullptr, &info);
    EXPECT_TRUE(cloud.empty());
    EXPECT_EQ(info.points_in_file, 0u);
    ASSERT_EQ(cloud.scans.size(), 1u);
    EXPECT_EQ(cloud.scans[0].point_count, 0u);
  }
}

// --- Header details ------------------------------------------------------------------------

TEST(PlyHeaderTest, CrlfLineEndsAreTolerated) {
  Elem vertex{"vertex",
              {{"float", "x"}, {"float", "y"}, {"float", "z"}, {"uchar", "red"}},
              {{1, 2, 3, 4}, {5, 6, 7, 8}}};
  Elem face{"face", {{"int", "vertex_indices", "uchar"}}, {{3, 0, 1, 1}}};
  const std::string extra = "comment made on windows\r\nobj_info scanner 7\r\n";
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    const std::string bytes = build_ply(encoding, {vertex, face}, extra, "\r\n");
    std::vector<glm::uvec3> triangles;
    const PointCloud cloud = read_bytes(bytes, &triangles);
    ASSERT_EQ(cloud.size(), 2u);
    EXPECT_EQ(cloud.positions[1], glm::dvec3(5, 6, 7));
    EXPECT_EQ(cloud.channels.at(0).values, (std::vector<double>{4, 8}));
    EXPECT_EQ(triangles, std::vector<glm::uvec3>{glm::uvec3(0, 1, 1)});
  }
}

TEST(PlyHeaderTest, CommentsObjInfoAndBlankAsciiLinesAreIgnored) {
  const std::string text =
      "ply\nformat ascii 1.0\ncomment a b c\nobj_info something 12\nelement vertex 2\n"
      "comment between\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
      "\n1 2 3\n   \n\t+4 5e0 6.0   \n\n";
  const PointCloud cloud = read_bytes(text);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.positions[1], glm::dvec3(4, 5, 6));
}

TEST(PlyHeaderTest, AsciiIntegersMayBeWrittenWithAFraction) {
  const std::string text =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nproperty uchar red\nend_header\n1 2 3 255.0\n";
  EXPECT_EQ(read_bytes(text).channels.at(0).values, std::vector<double>{255});
}

TEST(PlyHeaderTest, CyberwareScanWithoutGridStillHasItsSensor) {
  Elem vertex{"vertex", {{"float", "x"}, {"float", "y"}, {"float", "z"}}, {{1, 2, 3}}};
  const PointCloud cloud =
      read_bytes(build_ply(PlyEncoding::kAscii, {vertex}, "obj_info is_cyberware_data 1\n"));
  EXPECT_TRUE(cloud.grid.empty());
  EXPECT_EQ(cloud.scans.at(0).sensor.kind, Sensor::Kind::kDirection);
  EXPECT_EQ(cloud.scans.at(0).source, "test.ply");
}

// --- Non-finite coordinates ----------------------------------------------------------------

TEST(PlyNonfiniteTest, DroppedPointsAreCountedAndFacesReindexed) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Elem vertex{"vertex",
              {{"float", "x"},
               {"float", "y"},
               {"float", "z"},
               {"float", "nx"},
               {"float", "ny"},
               {"float", "nz"},
               {"int", "id"}},
              {{0, 0, 0, 1, 0, 0, 10},
               {nan, 0, 0, 0, 1, 0, 11},
               {2, 0, 0, 0, 0, 1, 12},
               {3, -inf, 0, 1, 1, 0, 13},
               {4, 0, 0, 0, 1, 1, 14}}};
  Elem face{"face",
            {{"int", "vertex_indices", "uchar"}},
            {{3, 0, 2, 4}, {3, 0, 1, 2}, {3, 4, 3, 2}, {4, 4, 2, 0, 2}}};
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    std::vector<glm::uvec3> triangles;
    SourceInfo info;
    const PointCloud cloud = read_bytes(build_ply(encoding, {vertex, face}), &triangles, &info);
    ASSERT_EQ(cloud.size(), 3u);
    EXPECT_EQ(cloud.nonfinite_dropped, 2u);
    EXPECT_EQ(info.points_in_file, 5u);
    EXPECT_EQ(cloud.positions[1], glm::dvec3(2, 0, 0));
    EXPECT_EQ(cloud.positions[2], glm::dvec3(4, 0, 0));
    EXPECT_EQ(cloud.normals[2], glm::vec3(0, 1, 1));
    EXPECT_EQ(cloud.channels.at(0).values, (std::vector<double>{10, 12, 14}));
    const std::vector<glm::uvec3> expected = {{0, 1, 2}, {2, 1, 0}, {2, 0, 1}};
    EXPECT_EQ(triangles, expected);
    EXPECT_NO_THROW(cloud.check_consistent());
  }
}

TEST(PlyNonfiniteTest, GridCellsFollowDroppedPoints) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // A 3 x 2 range grid; the grid comes first, as elements may precede the vertices.
  Elem grid{"range_grid",
            {{"int", "vertex_indices", "uchar"}},
            {{1, 0}, {0}, {1, 1}, {1, 2}, {0}, {1, 3}}};
  Elem vertex{"vertex",
              {{"float", "x"}, {"float", "y"}, {"float", "z"}},
              {{0, 0, 0}, {nan, 1, 1}, {2, 2, 2}, {3, 3, 3}}};
  const std::string extra =
      "obj_info is_cyberware_data 1\nobj_info num_cols 3\n"
      "obj_info num_rows 2\n";
  for (PlyEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_text(encoding));
    const PointCloud cloud = read_bytes(build_ply(encoding, {grid, vertex}, extra));
    ASSERT_EQ(cloud.size(), 3u);
    EXPECT_EQ(cloud.nonfinite_dropped, 1u);
    EXPECT_EQ(cloud.grid.width, 3u);
    EXPECT_EQ(cloud.grid.height, 2u);
    EXPECT_EQ(cloud.grid.cell_point, (std::vector<std::int32_t>{0, -1, -1, 1, -1, 2}));
    EXPECT_EQ(cloud.scans.at(0).sensor.kind, Sensor::Kind::kDirection);
    EXPECT_EQ(cloud.scans.at(0).point_count, 3u);
    EXPECT_NO_THROW(cloud.check_consistent());
  }
}

TEST(PlyNonfiniteTest, RejectNonfiniteNamesTheLineOrByte) {
  ReadOptions options;
  options.reject_nonfinite = true;
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n1 2 3\n4 nan 6\n7 8 9\n";
  try {
    read_bytes(ascii, nullptr, nullptr, options);
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.where(), "line 9");
    EXPECT_NE(e.message().find("non-finite"), std::string::npos);
    EXPECT_EQ(e.file(), "test.ply");
  }
  EXPECT_EQ(read_bytes(ascii).nonfinite_dropped, 1u);  // the default drops it

  Elem vertex{"vertex",
              {{"double", "x"}, {"double", "y"}, {"double", "z"}},
              {{1, 2, 3}, {4, 5, std::numeric_limits<double>::infinity()}}};
  for (PlyEncoding encoding : {PlyEncoding::kBinaryLittleEndian, PlyEncoding::kBinaryBigEndian}) {
    const std::string bytes = build_ply(encoding, {vertex});
    const std::size_t body = bytes.find("end_header\n") + 11;
    try {
      read_bytes(bytes, nullptr, nullptr, options);
      FAIL() << "expected a FileError";
    } catch (const FileError& e) {
      EXPECT_EQ(e.where(), at_byte(body + 24));  // the start of the second row
    }
  }
}

// --- Files on disk -------------------------------------------------------------------------

TEST(PlyReadTest, MissingFileIsAFileError) {
  const auto path = test::scratch_dir() / "absent.ply";
  try {
    read_ply(path);
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.message(), "no such file");
  }
  EXPECT_THROW(read_ply(test::scratch_dir()), FileError);  // a directory
}

TEST(PlyReadTest, FileAndBufferGiveTheSameCloud) {
  const auto path = test::scratch_dir() / "mixed.ply";
  const std::string bytes = build_ply(PlyEncoding::kBinaryBigEndian, mixed_elements());
  write_file(path, bytes);
  std::vector<glm::uvec3> triangles;
  const PointCloud from_file = read_ply(path, {}, nullptr, &triangles);
  expect_mixed_cloud(from_file, triangles);
  EXPECT_EQ(from_file.scans.at(0).source, path.string());
  expect_same_cloud(from_file, read_bytes(bytes));
}

}  // namespace
}  // namespace speclink
