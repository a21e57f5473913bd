// Broken PLY files: the corpus in tests/data/bad/ply_*.ply by name (each must fail with a
// FileError naming the file, the position and what was expected), then generated cases:
// huge counts, every truncation, random bytes and mutations (never a crash or another error).
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "speclink/core/error.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

struct PlyBadFile {
  const char* file;
  const char* where;       // expected FileError::where()
  const char* message;     // expected fragment of FileError::message()
  bool triangles = false;  // read the faces too
  bool strict = false;     // ReadOptions::reject_nonfinite
};

void PrintTo(const PlyBadFile& b, std::ostream* os) { *os << b.file; }

const PlyBadFile kBadFiles[] = {
    {"ply_empty.ply", "line 1", "empty file"},
    {"ply_not_ply_magic.ply", "line 1", "not a PLY file (expected 'ply' on the first line)"},
    {"ply_binary_garbage.ply", "line 1", "not a PLY file"},
    {"ply_header_binary_garbage.ply", "line 2", "unknown header keyword '\\x93\\x07\\xff\\x00"},
    {"ply_unknown_format.ply", "line 2", "unknown format 'binary_middle_endian' (expected ascii"},
    {"ply_format_without_version.ply", "line 2", "expected 'format <encoding> 1.0'"},
    {"ply_missing_format.ply", "line 6", "no 'format' line before end_header"},
    {"ply_unknown_property_type.ply", "line 6", "unknown property type 'real'"},
    {"ply_unknown_list_item_type.ply", "line 8", "unknown property type 'integer'"},
    {"ply_float_list_count_type.ply", "line 8", "list count type must be an integer type"},
    {"ply_missing_end_header.ply", "line 6", "missing end_header"},
    {"ply_missing_end_header_before_data.ply", "line 7",
     "unknown header keyword '1' (is end_header missing?)"},
    {"ply_no_vertex_element.ply", "line 5", "no vertex element"},
    {"ply_missing_z.ply", "line 4", "element vertex has no property z"},
    {"ply_x_is_a_list.ply", "line 3", "vertex property x is a list, expected a scalar"},
    {"ply_huge_vertex_count.ply", "line 3",
     "element vertex announces 1000000000000 points, more than the 2,147,483,648 points speclink "
     "reads"},
    {"ply_huge_vertex_count_binary.ply", "byte 124",
     "unexpected end of file: element 'vertex' (header line 3) announces 1000000000 rows of 12 "
     "bytes, only 12 bytes follow"},
    {"ply_truncated_binary_body.ply", "byte 115",
     "unexpected end of file: element 'vertex' (header line 3) announces 3 rows of 12 bytes, "
     "only 34 bytes follow"},
    {"ply_truncated_ascii_body.ply", "line 11",
     "unexpected end of file: element 'vertex' has 4 rows in the header, found 3"},
    {"ply_crlf_truncated_ascii_body.ply", "line 10",
     "unexpected end of file: element 'vertex' has 3 rows in the header, found 2"},
    {"ply_too_few_values_on_line.ply", "line 9", "expected 3 values, found 2"},
    {"ply_too_many_values_on_line.ply", "line 9", "expected 3 values, found 4"},
    {"ply_trailing_data_ascii.ply", "line 11", "trailing data after the last element"},
    {"ply_trailing_data_binary.ply", "byte 127", "trailing data: 5 bytes after the last element"},
    {"ply_list_past_line_end_ascii.ply", "line 13",
     "list 'vertex_indices' announces 4 items, the line has 3 more"},
    {"ply_list_past_end_binary.ply", "byte 205",
     "unexpected end of file: list 'vertex_indices' announces 3 items of 4 bytes, only 8 bytes "
     "follow"},
    {"ply_huge_list_count_binary.ply", "byte 177",
     "list 'vertex_indices' announces 4294967295 items of 4 bytes, only 12 bytes follow"},
    {"ply_negative_list_count_ascii.ply", "line 13",
     "negative list count -3 for property 'vertex_indices'"},
    {"ply_negative_list_count_binary.ply", "byte 149",
     "negative list count -2 for property 'weights'"},
    {"ply_not_a_number.ply", "line 9",
     "property 'y': expected a number of type float, found 'abc'"},
    {"ply_number_with_junk.ply", "line 9", "expected a number of type float, found '1.5x'"},
    {"ply_uchar_out_of_range.ply", "line 10",
     "property 'red': expected an integer of type uchar, found '300'"},
    {"ply_face_index_out_of_range.ply", "line 14",
     "face vertex index 7 out of range (the file has 3 vertices)", true},
    {"ply_face_index_out_of_range_binary.ply", "byte 175",
     "face vertex index 3 out of range (the file has 3 vertices)", true},
    {"ply_range_grid_wrong_size.ply", "line 10",
     "range_grid has 5 cells, expected obj_info num_cols x num_rows = 2 x 2"},
    {"ply_range_grid_cell_two_entries.ply", "line 17",
     "range_grid cell with 2 vertex indices (expected 0 or 1)"},
    {"ply_range_grid_index_out_of_range.ply", "line 16",
     "range_grid vertex index 9 out of range (the file has 2 vertices)"},
    {"ply_property_before_element.ply", "line 3", "'property' before any 'element'"},
    {"ply_negative_element_count.ply", "line 3",
     "expected a non-negative element count, found '-5'"},
    {"ply_unknown_header_keyword.ply", "line 3",
     "unknown header keyword 'elemnt' (a misspelt 'element'?)"},
    {"ply_misspelt_property.ply", "line 6",
     "unknown header keyword 'propety' (a misspelt 'property'?)"},
    {"ply_unknown_keyword_then_bad_element.ply", "line 4", "expected 'element <name> <count>'"},
    {"ply_duplicate_property.ply", "line 7", "second property 'x' in element 'vertex'"},
    {"ply_duplicate_vertex_element.ply", "line 7", "second element named 'vertex'"},
    {"ply_bad_obj_info_num_cols.ply", "line 3",
     "expected a count after 'obj_info num_cols', found 'many'"},
    {"ply_nonfinite_strict.ply", "line 9",
     "non-finite coordinate in vertex 1; non-finite coordinates are rejected (strict reading)",
     false, true},
};

class PlyBadInputTest : public ::testing::TestWithParam<PlyBadFile> {};

TEST_P(PlyBadInputTest, FailsWithPositionAndExpectation) {
  const PlyBadFile& b = GetParam();
  const auto path = test::test_data_dir() / "bad" / b.file;
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  ReadOptions options;
  options.reject_nonfinite = b.strict;
  std::vector<glm::uvec3> triangles;
  try {
    read_ply(path, options, nullptr, b.triangles ? &triangles : nullptr);
    FAIL() << b.file << " was read without error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path.string());
    EXPECT_EQ(e.where(), b.where) << e.what();
    EXPECT_NE(e.message().find(b.message), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(PlyCorpus, PlyBadInputTest, ::testing::ValuesIn(kBadFiles),
                         [](const auto& param_info) {
                           std::string n = param_info.param.file;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

TEST(PlyBadInputCorpusTest, EveryPlyFileInTheCorpusIsListed) {
  std::set<std::string> listed;
  for (const PlyBadFile& b : kBadFiles) EXPECT_TRUE(listed.insert(b.file).second) << b.file;
  std::set<std::string> present;
  for (const auto& entry : std::filesystem::directory_iterator(test::test_data_dir() / "bad")) {
    if (entry.path().extension() == ".ply") present.insert(entry.path().filename().string());
  }
  EXPECT_EQ(present, listed);
}

TEST(PlyBadInputCorpusTest, StrictFileIsReadByDefault) {
  const PointCloud cloud = read_ply(test::test_data_dir() / "bad" / "ply_nonfinite_strict.ply");
  EXPECT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.nonfinite_dropped, 1u);
}

// --- Generated cases -----------------------------------------------------------------------

constexpr const char* kFormats[] = {"ascii", "binary_little_endian", "binary_big_endian"};

// Reads `bytes`; a FileError must name the buffer and a line or byte. Returns the error's
// message, or "" if the buffer was read (the cloud must then be consistent).
std::string read_result(const std::string& bytes, const ReadOptions& options = {}) {
  std::vector<glm::uvec3> triangles;
  try {
    const PointCloud cloud = read_ply_buffer(bytes, "gen.ply", options, nullptr, &triangles);
    cloud.check_consistent();
    for (const glm::uvec3& t : triangles) {
      EXPECT_LT(t.x, cloud.size());
      EXPECT_LT(t.y, cloud.size());
      EXPECT_LT(t.z, cloud.size());
    }
    for (std::int32_t cell : cloud.grid.cell_point) EXPECT_LT(cell, std::int32_t(cloud.size()));
    return "";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "gen.ply");
    EXPECT_TRUE(e.where().rfind("line ", 0) == 0 || e.where().rfind("byte ", 0) == 0) << e.what();
    EXPECT_FALSE(e.message().empty());
    return e.message();
  }
}

template <class T>
void put(std::string& out, T v, bool big_endian) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &v, sizeof(T));
  if (big_endian) std::reverse(bytes, bytes + sizeof(T));
  out.append(bytes, sizeof(T));
}

// A small valid file: vertices with a list and a colour, faces, a trailing element.
std::string small_file(const std::string& format) {
  std::string s = "ply\nformat " + format +
                  " 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
                  "property float z\nproperty list uchar short tags\nproperty uchar red\n"
                  "element face 2\nproperty list uchar int vertex_indices\n"
                  "element extra 1\nproperty double weight\nend_header\n";
  const float xyz[4][3] = {{0, 0, 0}, {1.5f, 0, 0}, {0, 2.25f, 0}, {0, 0, -3}};
  if (format == "ascii") {
    s += "0 0 0 0 10\n1.5 0 0 2 7 8 20\n0 2.25 0 1 -4 30\n0 0 -3 0 40\n3 0 1 2\n4 0 1 2 3\n0.5\n";
    return s;
  }
  const bool big = format == "binary_big_endian";
  for (int i = 0; i < 4; ++i) {
    for (float v : xyz[i]) put(s, v, big);
    const int tags = i == 1 ? 2 : i == 2 ? 1 : 0;
    put<std::uint8_t>(s, std::uint8_t(tags), big);
    for (int t = 0; t < tags; ++t) put<std::int16_t>(s, std::int16_t(t), big);
    put<std::uint8_t>(s, std::uint8_t(10 * (i + 1)), big);
  }
  put<std::uint8_t>(s, 3, big);
  for (int v : {0, 1, 2}) put<std::int32_t>(s, v, big);
  put<std::uint8_t>(s, 4, big);
  for (int v : {0, 1, 2, 3}) put<std::int32_t>(s, v, big);
  put<double>(s, 0.5, big);
  return s;
}

TEST(PlyBadInputGeneratedTest, SmallFileIsValidInEveryEncoding) {
  for (const char* format : kFormats) {
    const std::string bytes = small_file(format);
    std::vector<glm::uvec3> triangles;
    const PointCloud cloud = read_ply_buffer(bytes, "gen.ply", {}, nullptr, &triangles);
    ASSERT_EQ(cloud.size(), 4u) << format;
    EXPECT_EQ(cloud.positions[2], glm::dvec3(0, 2.25, 0));
    EXPECT_EQ(cloud.channels.at(0).values, (std::vector<double>{10, 20, 30, 40}));
    EXPECT_EQ(triangles.size(), 3u);
  }
}

TEST(PlyBadInputGeneratedTest, HugeCountsAreRejectedBeforeAllocating) {
  ReadOptions unlimited;
  unlimited.max_points = std::numeric_limits<std::uint64_t>::max();
  for (const char* format : kFormats) {
    SCOPED_TRACE(format);
    std::string rows;  // 48 bytes: 8 ascii rows, or 2 binary ones
    for (int i = 0; i < 8; ++i) rows += "1 2 3\n";
    for (const char* count : {"1000000000000", "18446744073709551615", "2147483648"}) {
      const std::string bytes = "ply\nformat " + std::string(format) + " 1.0\nelement vertex " +
                                count +
                                "\nproperty double x\nproperty double y\n"
                                "property double z\nend_header\n" +
                                rows;
      if (std::string(count) != "2147483648") {
        EXPECT_NE(read_result(bytes).find("points speclink reads"), std::string::npos);
      }
      EXPECT_NE(read_result(bytes, unlimited).find("unexpected end of file"), std::string::npos);
    }
    // Other elements are checked against the bytes left too, lists by their count's size.
    for (const char* element : {"element face 1000000000000\nproperty list uchar int v\n",
                                "element grid 1000000000000\nproperty uchar a\n"}) {
      const std::string bytes = "ply\nformat " + std::string(format) + " 1.0\n" + element +
                                "element vertex 1\nproperty uchar x\nproperty uchar y\n"
                                "property uchar z\nend_header\n1 2 3\n";
      const std::string message = read_result(bytes);
      if (std::string(format) == "ascii") {
        EXPECT_NE(message, "");  // row 1 does not fit the element's layout
      } else {
        EXPECT_NE(message.find("unexpected end of file"), std::string::npos) << message;
      }
    }
    // A range grid as large as obj_info says, but not in the file.
    const std::string grid = "ply\nformat " + std::string(format) +
                             " 1.0\nobj_info num_cols 4294967295\nobj_info num_rows 4294967295\n"
                             "element range_grid 18446744065119617025\n"
                             "property list uchar int vertex_indices\nelement vertex 0\n"
                             "property float x\nproperty float y\nproperty float z\nend_header\n";
    EXPECT_NE(read_result(grid).find("unexpected end of file"), std::string::npos);
  }
  // An element count that does not fit in 64 bits.
  EXPECT_NE(read_result("ply\nformat ascii 1.0\nelement vertex 18446744073709551616\n"
                        "end_header\n")
                .find("non-negative element count"),
            std::string::npos);
}

TEST(PlyBadInputGeneratedTest, EveryTruncationOfABinaryFileFails) {
  for (const char* format : {"binary_little_endian", "binary_big_endian"}) {
    const std::string bytes = small_file(format);
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      EXPECT_NE(read_result(bytes.substr(0, n)), "") << format << " cut at " << n;
    }
  }
}

TEST(PlyBadInputGeneratedTest, EveryTruncationOfAnAsciiFileBeforeItsLastLineFails) {
  const std::string bytes = small_file("ascii");
  const std::size_t last_line = bytes.rfind('\n', bytes.size() - 2) + 1;
  for (std::size_t n = 0; n < last_line; ++n)
    EXPECT_NE(read_result(bytes.substr(0, n)), "") << "cut at " << n;
}

TEST(PlyBadInputGeneratedTest, ExtraRowsAreTrailingData) {
  EXPECT_NE(read_result(small_file("ascii") + "0.25\n").find("trailing data"), std::string::npos);
  EXPECT_NE(read_result(small_file("binary_little_endian") + "\x01").find("trailing data"),
            std::string::npos);
  EXPECT_EQ(read_result(small_file("binary_big_endian") + "\r\n"), "");  // whitespace is fine
  EXPECT_EQ(read_result(small_file("ascii") + "\n  \r\n"), "");
}

TEST(PlyBadInputGeneratedTest, RandomBodiesNeverCrash) {
  std::mt19937 rng(12345);
  for (int iteration = 0; iteration < 3000; ++iteration) {
    const std::string valid = small_file(kFormats[iteration % 3]);
    const std::size_t body = valid.find("end_header\n") + 11;
    std::string bytes = valid.substr(0, body);
    const std::size_t length = rng() % 160;
    for (std::size_t i = 0; i < length; ++i) {
      // Mostly digits and spaces for the ascii files, so that parsing gets deep.
      static constexpr char kText[] = "0123456789 .-e\n\nnan";
      bytes += iteration % 3 == 0 && rng() % 8 ? kText[rng() % (sizeof kText - 1)]
                                               : static_cast<char>(rng());
    }
    read_result(bytes);
  }
}

TEST(PlyBadInputGeneratedTest, MutationsOfAValidFileNeverCrash) {
  std::mt19937 rng(777);
  for (const char* format : kFormats) {
    const std::string valid = small_file(format);
    for (int iteration = 0; iteration < 2000; ++iteration) {
      std::string bytes = valid;
      const int edits = 1 + static_cast<int>(rng() % 3);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = rng() % bytes.size();
        switch (rng() % 4) {
          case 0:
            bytes[at] = static_cast<char>(bytes[at] ^ (1 << (rng() % 8)));
            break;
          case 1:
            bytes[at] = static_cast<char>(rng());
            break;
          case 2:
            bytes.erase(at, 1 + rng() % 4);
            break;
          default:
            bytes = bytes.substr(0, at) + std::string(1 + rng() % 3, static_cast<char>(rng())) +
                    bytes.substr(at);
            break;
        }
        if (bytes.empty()) bytes.push_back('p');
      }
      read_result(bytes);
    }
  }
}

// Inputs that would take minutes with quadratic work (or gigabytes with per-word storage).
TEST(PlyBadInputGeneratedTest, PathologicalSizesStayLinear) {
  constexpr int kMany = 100'000;
  // A vertex element with 100k properties (duplicate checks must not be quadratic).
  std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 1\n";
  for (int i = 0; i < kMany; ++i) header += "property uchar p" + std::to_string(i) + "\n";
  header += "property uchar x\nproperty uchar y\nproperty uchar z\nend_header\n";
  const PointCloud wide =
      read_ply_buffer(header + std::string(kMany + 3, '\x01'), "gen.ply", {}, nullptr, nullptr);
  EXPECT_EQ(wide.channels.size(), std::size_t{kMany});
  EXPECT_EQ(wide.positions.at(0), glm::dvec3(1, 1, 1));

  // One ascii row with 100k empty lists (list checks must not rescan the line).
  std::string lists =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\n";
  std::string row = "1 2 3";
  for (int i = 0; i < kMany; ++i) {
    lists += "property list uchar int l" + std::to_string(i) + "\n";
    row += " 0";
  }
  const PointCloud listed =
      read_ply_buffer(lists + "end_header\n" + row + "\n", "gen.ply", {}, nullptr, nullptr);
  EXPECT_EQ(listed.positions.at(0), glm::dvec3(1, 2, 3));

  // A 10 MB "header line" of short words: one error, without storing every word.
  std::string words = "ply\nformat ascii 1.0\nelement vertex 1 ";
  for (int i = 0; i < 2'500'000; ++i) words += "a b ";
  words += "\nend_header\n";
  EXPECT_NE(read_result(words).find("expected 'element <name> <count>'"), std::string::npos);
}

TEST(PlyBadInputGeneratedTest, OddAsciiTokensAreErrorsOrValues) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
      "property float z\nproperty int i\nend_header\n";
  struct Case {
    const char* row;
    const char* error;  // "" = read fine
  };
  const Case cases[] = {
      {"1 2 3 4", ""},
      {"1e39 2 3 4", ""},  // beyond float: infinite, dropped as non-finite
      {"1 2 3 2147483647", ""},
      {"1 2 3 2147483648", "expected an integer of type int, found '2147483648'"},
      {"1 2 3 1.5", "expected an integer of type int, found '1.5'"},
      {"1 2 3 nan", "expected an integer of type int, found 'nan'"},
      {"1 2 3 0x10", "found '0x10'"},
      {"1 2 3 +-4", "found '+-4'"},
      {"1 2 3 -", "found '-'"},
      {"1e999999 2 3 4", "expected a number of type float, found '1e999999'"},
      {"1,5 2 3 4", "found '1,5'"},
      {"1 2 3 4\x01", "found '4\\x01'"},
  };
  for (const Case& c : cases) {
    const std::string message = read_result(head + c.row + "\n");
    if (*c.error == '\0') {
      EXPECT_EQ(message, "") << c.row;
    } else {
      EXPECT_NE(message.find(c.error), std::string::npos) << c.row << ": " << message;
    }
  }
}

}  // namespace
}  // namespace speclink
