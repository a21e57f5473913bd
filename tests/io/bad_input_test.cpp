// The broken-file corpus in tests/data/bad/ (PCD, XYZ, .conf, unknown formats), by name:
// each must fail with a FileError naming the file, the position and what was expected.
#include <gtest/gtest.h>

#include <string>

#include "speclink/core/error.h"
#include "speclink/io/cloud_io.h"
#include "test_paths.h"

namespace speclink {
namespace {

struct BadFile {
  const char* file;
  const char* where;    // expected FileError::where() ("" = none, "*" = any)
  const char* message;  // expected fragment of FileError::message()
  bool strict = false;  // read with reject_nonfinite
};

void PrintTo(const BadFile& b, std::ostream* os) { *os << b.file; }

class BadInput : public ::testing::TestWithParam<BadFile> {};

TEST_P(BadInput, FailsWithPositionAndExpectation) {
  const BadFile& b = GetParam();
  const auto path = test::test_data_dir() / "bad" / b.file;
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  ReadOptions options;
  options.reject_nonfinite = b.strict;
  try {
    read_cloud(path, options);
    FAIL() << b.file << " was read without error";
  } catch (const FileError& e) {
    EXPECT_NE(e.file().find(b.file), std::string::npos) << e.what();
    if (std::string(b.where) != "*") {
      EXPECT_EQ(e.where(), b.where) << e.what();
    }
    EXPECT_NE(e.message().find(b.message), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find(b.file) != std::string::npos, true);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Corpus, BadInput,
    ::testing::Values(
        BadFile{"pcd_empty.pcd", "", "empty"},
        BadFile{"pcd_no_data_line.pcd", "line 10", "no DATA line"},
        BadFile{"pcd_points_mismatch.pcd", "line 11", "POINTS 5 disagrees"},
        BadFile{"pcd_unknown_keyword.pcd", "line 8", "unknown header keyword 'HEIGTH'"},
        BadFile{"pcd_bad_size.pcd", "line 4", "SIZE '3'"},
        BadFile{"pcd_bad_type.pcd", "line 5", "TYPE 'Q'"},
        BadFile{"pcd_no_xyz.pcd", "line 11", "lack x, y or z"},
        BadFile{"pcd_huge_width.pcd", "line 11", "exceeds the limit"},
        BadFile{"pcd_ascii_short_line.pcd", "line 13", "2 values, expected 3"},
        BadFile{"pcd_ascii_not_number.pcd", "line 13", "'five' is not a number"},
        BadFile{"pcd_ascii_truncated.pcd", "*", "ends after 2 of 3 points"},
        BadFile{"pcd_ascii_trailing.pcd", "line 14", "trailing data"},
        BadFile{"pcd_binary_truncated.pcd", "*", "binary body ends early"},
        BadFile{"pcd_compressed_bad_sizes.pcd", "*", "compressed size 1000 exceeds"},
        BadFile{"pcd_compressed_wrong_raw_size.pcd", "*", "uncompressed size 47, expected 48"},
        BadFile{"pcd_compressed_garbage.pcd", "*", "PCL"},
        BadFile{"pcd_binary_garbage_header.pcd", "line 3", "binary data in the header"},
        BadFile{"pcd_points_after_data.pcd", "line 14", "header keyword POINTS after DATA"},
        // Found by pcd_fuzz: '#' lines, carriage returns and vertical tabs in a binary body,
        // then a second header; PCL asked for 10^14 bytes.
        BadFile{"pcd_second_header_in_binary_body.pcd", "byte 428",
                "header keyword VERSION after DATA"},
        BadFile{"pcd_spaces_line_in_header.pcd", "line 3", "blank line of whitespace"},
        BadFile{"pcd_size_not_integer.pcd", "line 4", "SIZE '4.'"},
        BadFile{"pcd_points_twice.pcd", "line 10", "header keyword POINTS appears twice"},
        BadFile{"pcd_fuzz_repeated_keywords.pcd", "line 4", "header keyword FIELDS appears twice"},
        BadFile{"pcd_fuzz_size_with_dot.pcd", "line 5", "FIELDS appears twice"},
        // Found by pcd_fuzz (with pcd_fuzz_size_with_dot above): PCL's reader crashed (SEGV) on
        // the first, asked for 12 TB on the second.
        BadFile{"pcd_fuzz_blank_header_line.pcd", "line 2", "blank line of whitespace"},
        BadFile{"pcd_fuzz_header_after_data.pcd", "*", "header keyword VERSION after DATA"},
        BadFile{"xyz_ragged.xyz", "line 3", "2 values, expected 3"},
        BadFile{"xyz_not_number.xyz", "line 2", "'six' is not a number"},
        BadFile{"xyz_two_columns.xyz", "line 1", "expected at least 3"},
        BadFile{"xyz_binary.xyz", "byte 6", "binary data"}, BadFile{"xyz_empty.xyz", "", "empty"},
        BadFile{"xyz_nan.xyz", "line 2", "non-finite", true},
        BadFile{"xyz_inf.xyz", "line 2", "non-finite", true},
        BadFile{"conf_missing_scan.conf", "line 2", "not found"},
        BadFile{"conf_bad_quaternion.conf", "line 1", "length 2"},
        BadFile{"conf_short_line.conf", "line 1", "expected FILE tx ty tz qx qy qz qw"},
        BadFile{"conf_unknown_entry.conf", "line 1", "unknown entry 'scan'"},
        BadFile{"conf_only_mesh.conf", "line 2", "no bmesh entries"},
        BadFile{"conf_self.conf", "line 1", "a .conf file cannot list another .conf"},
        BadFile{"unknown_format.bin", "byte 0", "unknown format"}),
    [](const auto& param_info) {
      std::string n = param_info.param.file;
      for (char& c : n)
        if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
      return n;
    });

TEST(BadInput, MissingFileAndDirectory) {
  EXPECT_THROW(read_cloud(test::test_data_dir() / "bad" / "does_not_exist.ply"), FileError);
  EXPECT_THROW(read_cloud(test::test_data_dir() / "bad"), FileError);
}

TEST(BadInput, NonFiniteDroppedAndCountedByDefault) {
  SourceInfo info;
  const PointCloud c = read_cloud(test::test_data_dir() / "bad" / "xyz_nan.xyz", {}, &info);
  EXPECT_EQ(c.size(), 2u);
  EXPECT_EQ(c.nonfinite_dropped, 1u);
  EXPECT_EQ(info.points_in_file, 3u);
  EXPECT_EQ(c.positions[1], glm::dvec3(7, 8, 9));
}

}  // namespace
}  // namespace speclink
