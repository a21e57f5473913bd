// The LAS reader on files built here byte by byte after the ASPRS LAS 1.4 specification (R15):
// every point format 0-10 in the versions that define it, VLRs, extra bytes, UTM-scale offsets;
// then LAZ and E57, every truncation and random mutations of a valid file.
#include "speclink/io/las.h"

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "speclink/core/error.h"
#include "test_paths.h"

namespace speclink {
namespace {

struct LasPoint {
  std::int32_t x = 0, y = 0, z = 0;
  std::uint16_t intensity = 0;
  std::uint8_t classification = 0;  // formats 0-5: with the flag bits 5-7
  std::uint16_t red = 0, green = 0, blue = 0;
};

struct LasFile {
  int minor = 2;
  int format = 3;
  int extra_bytes = 0;  // after each record
  glm::dvec3 scale{0.01, 0.01, 0.01}, offset{0.0};
  std::vector<LasPoint> points;
  // (user id, record id, payload)
  std::vector<std::tuple<std::string, std::uint16_t, std::string>> vlrs;
  bool legacy_count = true;  // 1.4: also fill the 32-bit count (formats 0-5)
  bool bounds = true;        // header min/max from the points (else left 0)
};

constexpr std::size_t kRecord[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

template <class T>
void put(std::string& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);
}

std::string las_bytes(const LasFile& f) {
  const std::size_t header = f.minor >= 4 ? 375 : f.minor == 3 ? 235 : 227;
  std::string b(header, '\0');
  std::memcpy(b.data(), "LASF", 4);
  put<std::uint8_t>(b, 24, 1);
  put<std::uint8_t>(b, 25, std::uint8_t(f.minor));
  std::memcpy(b.data() + 26, "speclink test", 13);
  put<std::uint16_t>(b, 94, std::uint16_t(header));
  put<std::uint32_t>(b, 100, std::uint32_t(f.vlrs.size()));
  put<std::uint8_t>(b, 104, std::uint8_t(f.format));
  const std::size_t record = kRecord[f.format] + f.extra_bytes;
  put<std::uint16_t>(b, 105, std::uint16_t(record));
  const bool legacy = f.legacy_count && f.format < 6;
  put<std::uint32_t>(b, 107, legacy || f.minor < 4 ? std::uint32_t(f.points.size()) : 0u);
  for (int a = 0; a < 3; ++a) {
    put<double>(b, 131 + 8 * a, f.scale[a]);
    put<double>(b, 155 + 8 * a, f.offset[a]);
  }
  if (f.bounds && !f.points.empty()) {
    glm::dvec3 lo(1e300), hi(-1e300);
    for (const LasPoint& p : f.points) {
      const glm::dvec3 v = glm::dvec3(p.x, p.y, p.z) * f.scale + f.offset;
      lo = glm::min(lo, v);
      hi = glm::max(hi, v);
    }
    for (int a = 0; a < 3; ++a) {
      put<double>(b, 179 + 16 * a, hi[a]);
      put<double>(b, 187 + 16 * a, lo[a]);
    }
  }
  if (f.minor >= 4) put<std::uint64_t>(b, 247, f.points.size());
  for (const auto& [user, id, payload] : f.vlrs) {
    std::string v(54, '\0');
    std::memcpy(v.data() + 2, user.data(), std::min<std::size_t>(user.size(), 16));
    put<std::uint16_t>(v, 18, id);
    put<std::uint16_t>(v, 20, std::uint16_t(payload.size()));
    std::memcpy(v.data() + 22, "a test record", 13);
    b += v + payload;
  }
  put<std::uint32_t>(b, 96, std::uint32_t(b.size()));
  const bool extended = f.format >= 6;
  const std::size_t rgb = f.format == 2                                      ? 20
                          : f.format == 3 || f.format == 5                   ? 28
                          : f.format == 7 || f.format == 8 || f.format == 10 ? 30
                                                                             : 0;
  for (const LasPoint& p : f.points) {
    std::string r(record, '\x5a');  // filler in the fields the reader skips
    put(r, 0, p.x);
    put(r, 4, p.y);
    put(r, 8, p.z);
    put(r, 12, p.intensity);
    put<std::uint8_t>(r, extended ? 16 : 15, p.classification);
    if (rgb) {
      put(r, rgb, p.red);
      put(r, rgb + 2, p.green);
      put(r, rgb + 4, p.blue);
    }
    b += r;
  }
  return b;
}

std::vector<LasPoint> sample_points() {
  return {{123456, -20000, 4000, 17, 2, 65535, 0, 256},
          {-2147483647, 2147483647, 0, 65535, 0x80 | 6, 1, 2, 3},  // withheld flag (bit 7)
          {0, 0, -1, 0, 9, 0, 0, 0}};
}

PointCloud read(const LasFile& f, SourceInfo* info = nullptr) {
  return read_las_buffer(las_bytes(f), "test.las", {}, info);
}

std::string error_of(const std::string& bytes, std::string* where = nullptr) {
  try {
    read_las_buffer(bytes, "test.las");
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "test.las");
    if (where) *where = e.where();
    return e.message();
  }
  return "";
}

// Every format in the versions that define it: positions scaled and offset in double,
// intensity, classification (without the flag bits in formats 0-5) and rgb where it exists.
TEST(Las, EveryPointFormatInEveryVersion) {
  for (int format = 0; format <= 10; ++format) {
    for (int minor = format >= 6 ? 4 : format >= 4 ? 3 : 0; minor <= 4; ++minor) {
      SCOPED_TRACE("LAS 1." + std::to_string(minor) + " format " + std::to_string(format));
      LasFile f;
      f.minor = minor;
      f.format = format;
      f.points = sample_points();
      if (format >= 6) f.points[1].classification = 200;  // a full byte from format 6 on
      SourceInfo info;
      const PointCloud c = read(f, &info);
      ASSERT_EQ(c.size(), 3u);
      EXPECT_EQ(c.position_type, ScalarType::kFloat64);
      EXPECT_EQ(c.positions[0], glm::dvec3(123456 * 0.01, -20000 * 0.01, 4000 * 0.01));
      EXPECT_EQ(c.positions[1].x, -2147483647 * 0.01);
      const Channel* intensity = c.find_channel("intensity");
      const Channel* classification = c.find_channel("classification");
      ASSERT_TRUE(intensity && classification);
      EXPECT_EQ(intensity->type, ScalarType::kUInt16);
      EXPECT_EQ(intensity->values, (std::vector<double>{17, 65535, 0}));
      EXPECT_EQ(classification->values, (std::vector<double>{2, format >= 6 ? 200.0 : 6.0, 9}));
      const bool rgb =
          format == 2 || format == 3 || format == 5 || format == 7 || format == 8 || format == 10;
      ASSERT_EQ(c.find_channel("red") != nullptr, rgb);
      if (rgb) {
        EXPECT_EQ(c.find_channel("red")->values, (std::vector<double>{65535, 1, 0}));
        EXPECT_EQ(c.find_channel("green")->values, (std::vector<double>{0, 2, 0}));
        EXPECT_EQ(c.find_channel("blue")->values, (std::vector<double>{256, 3, 0}));
        EXPECT_EQ(c.find_channel("blue")->type, ScalarType::kUInt16);
      }
      EXPECT_EQ(info.format, "las");
      EXPECT_EQ(info.encoding,
                "LAS 1." + std::to_string(minor) + ", point format " + std::to_string(format));
      EXPECT_EQ(info.points_in_file, 3u);
      EXPECT_TRUE(info.warnings.empty());
      ASSERT_EQ(c.scans.size(), 1u);
      EXPECT_EQ(c.scans[0].sensor.kind, Sensor::Kind::kNone);
    }
  }
}

// Airborne scans in UTM coordinates: a 0.001 scale and offsets of 1e5-1e6 keep millimetres.
TEST(Las, UtmOffsetsKeepMillimetres) {
  LasFile f;
  f.scale = {0.001, 0.001, 0.001};
  f.offset = {500000.0, 4100000.0, 0.0};
  f.points = {{123456, 789012, 345}, {123457, 789013, 346}};
  const PointCloud c = read(f);
  EXPECT_EQ(c.positions[0],
            glm::dvec3(123456 * 0.001 + 500000.0, 789012 * 0.001 + 4100000.0, 345 * 0.001));
  EXPECT_NEAR(c.positions[1].x - c.positions[0].x, 0.001, 1e-9);
}

TEST(Las, VlrsExtraBytesAndTheLegacyCount) {
  LasFile f;
  f.minor = 4;
  f.format = 1;
  f.extra_bytes = 5;
  f.legacy_count = false;  // a 1.4 writer may leave it 0: the 64-bit count holds
  f.vlrs = {{"LASF_Projection", 34735, std::string(16, '\1')}, {"LASF_Spec", 4, ""}};
  f.points = sample_points();
  SourceInfo info;
  const PointCloud c = read(f, &info);
  EXPECT_EQ(c.size(), 3u);
  ASSERT_EQ(info.other_elements.size(), 3u);
  EXPECT_EQ(info.other_elements[0], "VLR LASF_Projection 34735 (a test record)");
  EXPECT_EQ(info.other_elements[2], "5 extra bytes per point (not read)");

  // The two counts disagree: which is right cannot be known.
  std::string bytes = las_bytes(f);
  put<std::uint32_t>(bytes, 107, 2);
  std::string where;
  EXPECT_NE(error_of(bytes, &where).find("legacy point count 2 disagrees with the 64-bit count 3"),
            std::string::npos);
  EXPECT_EQ(where, "byte 107");
}

TEST(Las, HeaderBoundsThatMissThePointsAreAWarning) {
  LasFile f;
  f.points = sample_points();
  f.bounds = false;
  SourceInfo info;
  const PointCloud c = read(f, &info);
  EXPECT_EQ(c.size(), 3u);
  ASSERT_EQ(info.warnings.size(), 1u);
  EXPECT_NE(info.warnings[0].find("test.las: byte 179: the header's bounds"), std::string::npos)
      << info.warnings[0];
}

// Each broken field is named with its byte offset.
TEST(Las, BrokenHeadersNameTheByte) {
  LasFile f;
  f.points = sample_points();
  const std::string good = las_bytes(f);
  struct Case {
    std::size_t at;
    std::string value;  // bytes written at `at`
    const char* where;
    const char* message;
  };
  auto u16 = [](std::uint16_t v) { return std::string(reinterpret_cast<char*>(&v), 2); };
  auto u32 = [](std::uint32_t v) { return std::string(reinterpret_cast<char*>(&v), 4); };
  auto f64 = [](double v) { return std::string(reinterpret_cast<char*>(&v), 8); };
  const Case cases[] = {
      {24, "\x02", "byte 24", "LAS version 2.2, expected 1.0 to 1.4"},
      {25, "\x05", "byte 24", "LAS version 1.5, expected 1.0 to 1.4"},
      {94, u16(200), "byte 94", "header size 200, expected at least 227"},
      {96, u32(100), "byte 96", "offset to point data 100 lies inside the header"},
      {96, u32(1 << 30), "byte 96", "is past the end"},
      {100, u32(5), "byte 100", "5 VLRs announced, but only 0 bytes lie between"},
      {104, "\x0b", "byte 104", "point data format 11, expected 0 to 10"},
      {104, "\x83", "byte 104", "LAZ (compressed LAS) is not read"},
      {105, u16(20), "byte 105", "point record length 20, but point format 3 takes 34 bytes"},
      {107, u32(4), "byte 227", "point data ends early: 4 points of 34 bytes need 136 bytes"},
      {107, u32(0xffffffffu), "byte 107", "more than the 2,147,483,648 points speclink reads"},
      {139, f64(0.0), "byte 139", "y scale factor 0, expected a finite non-zero number"},
      {147, f64(std::nan("")), "byte 147", "z scale factor nan"},
      {163, f64(INFINITY), "byte 163", "y offset inf, expected a finite number"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.message);
    std::string bytes = good;
    bytes.replace(c.at, c.value.size(), c.value);
    std::string where;
    EXPECT_NE(error_of(bytes, &where).find(c.message), std::string::npos) << error_of(bytes);
    EXPECT_EQ(where, c.where);
  }
  std::string where;
  EXPECT_NE(error_of("LASF" + std::string(100, '\0'), &where).find("ends inside the LAS header"),
            std::string::npos);
  EXPECT_EQ(where, "byte 104");
  EXPECT_NE(error_of(std::string(300, 'x')).find("not a LAS file"), std::string::npos);
}

TEST(Las, VlrsPastThePointDataFail) {
  LasFile f;
  f.points = sample_points();
  f.vlrs = {{"LASF_Projection", 34735, std::string(10, '\0')}};
  std::string bytes = las_bytes(f);
  put<std::uint16_t>(bytes, 227 + 20, 11);  // one byte more than the room before the points
  std::string where;
  EXPECT_NE(error_of(bytes, &where)
                .find("VLR 1 ('LASF_Projection' 34735) has 11 bytes, past "
                      "the point data"),
            std::string::npos)
      << error_of(bytes);
  EXPECT_EQ(where, "byte 247");
}

// LASzip files: by the format byte's compression bit, by their VLR, by the .laz extension
// (read_cloud); E57 by its signature. Each error says how to convert the file.
TEST(Las, LazAndE57AreRefusedWithTheConversion) {
  LasFile f;
  f.points = sample_points();
  f.vlrs = {{"laszip encoded", 22204, std::string(34, '\0')}};
  std::string where;
  const std::string laz = error_of(las_bytes(f), &where);
  EXPECT_NE(laz.find("LAZ (compressed LAS: a LASzip VLR) is not read"), std::string::npos);
  EXPECT_NE(laz.find("pdal translate in.laz out.las"), std::string::npos);
  EXPECT_EQ(where, "byte 227");

  const auto dir = test::scratch_dir();
  f.vlrs.clear();
  std::ofstream(dir / "scan.laz", std::ios::binary) << las_bytes(f);
  std::ofstream(dir / "scan.e57", std::ios::binary) << "ASTM-E57" << std::string(40, '\0');
  for (const char* file : {"scan.laz", "scan.e57"}) {
    try {
      read_cloud(dir / file);
      ADD_FAILURE() << file << " was read";
    } catch (const FileError& e) {
      EXPECT_NE(e.message().find("pdal translate in."), std::string::npos) << e.what();
      EXPECT_NE(e.message().find(std::string(file) == "scan.laz" ? "LAZ" : "E57"),
                std::string::npos);
    }
  }
  std::filesystem::remove_all(dir);
}

TEST(Las, ReadCloudAndNonFiniteScaling) {
  const auto dir = test::scratch_dir();
  LasFile f;
  f.minor = 4;
  f.format = 7;
  f.points = sample_points();
  std::ofstream(dir / "tile.las", std::ios::binary) << las_bytes(f);
  SourceInfo info;
  const PointCloud c = read_cloud(dir / "tile.las", {}, &info);
  EXPECT_EQ(c.size(), 3u);
  EXPECT_EQ(info.format, "las");
  // A scale that overflows a coordinate: dropped and counted, or the error of strict reading.
  f.scale.x = 1e305;
  const std::string huge = las_bytes(f);
  const PointCloud dropped = read_las_buffer(huge, "huge.las");
  EXPECT_EQ(dropped.size(), 1u);  // the point with x = 0 only
  EXPECT_EQ(dropped.nonfinite_dropped, 2u);
  ReadOptions strict;
  strict.reject_nonfinite = true;
  EXPECT_THROW(read_las_buffer(huge, "huge.las", strict), FileError);
  std::filesystem::remove_all(dir);
}

// Every prefix of a valid file fails cleanly or reads (the cut may fall after the points), and
// random byte changes never crash.
TEST(Las, TruncationsAndMutations) {
  LasFile f;
  f.minor = 4;
  f.format = 8;
  f.vlrs = {{"LASF_Projection", 34735, std::string(8, '\0')}};
  f.points = sample_points();
  const std::string good = las_bytes(f);
  for (std::size_t n = 0; n < good.size(); ++n) {
    const std::string message = error_of(good.substr(0, n));
    EXPECT_FALSE(message.empty()) << "prefix of " << n << " bytes was read";
  }
  std::mt19937 rng(7);
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = good;
    for (int k = 0; k < 4; ++k) bytes[rng() % bytes.size()] = static_cast<char>(rng() & 0xff);
    try {
      const PointCloud c = read_las_buffer(bytes, "m.las");
      c.check_consistent();
    } catch (const FileError&) {
    }
  }
}

}  // namespace
}  // namespace speclink
