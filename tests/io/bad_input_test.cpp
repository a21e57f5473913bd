// The broken-file corpus in tests/data/bad/ (PCD, LAS, XYZ/PTS, .conf, LAZ, E57, unknown
// formats), by name:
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
        BadFile{"pts_block_short.pts", "line 3",
                "the file ends 2 points into the 3 the PTS block at line 1 announces"},
        BadFile{"pts_count_too_early.pts", "line 3",
                "1 values, expected 7 like the first line (point 2 of the 3 the PTS block at "
                "line 1 announces)"},
        BadFile{"pts_block_long.pts", "line 3",
                "expected a PTS point count (a line holding one whole number) after the 1 "
                "points of the block at line 1, found 7 values"},
        BadFile{"las_truncated_header.las", "byte 104", "the file ends inside the LAS header"},
        BadFile{"las_version_2.las", "byte 24", "LAS version 2.2, expected 1.0 to 1.4"},
        BadFile{"las_points_past_end.las", "byte 227",
                "point data ends early: 1,000 points of 20 bytes need 20,000 bytes, only 40 "
                "follow"},
        BadFile{"las_record_too_short.las", "byte 105",
                "point record length 20, but point format 1 takes 28 bytes"},
        BadFile{"las_zero_scale.las", "byte 131", "x scale factor 0, expected a finite non-zero"},
        BadFile{"las_vlr_past_points.las", "byte 247",
                "VLR 1 ('LASF_Projection' 34735) has 40 bytes, past the point data"},
        BadFile{"las_too_many_vlrs.las", "byte 100", "1000000000 VLRs announced"},
        BadFile{"las_format_11.las", "byte 104", "point data format 11, expected 0 to 10"},
        BadFile{"las_laz_format_bit.las", "byte 104", "LAZ (compressed LAS) is not read"},
        BadFile{"las_laszip_vlr.las", "byte 227", "LAZ (compressed LAS: a LASzip VLR)"},
        BadFile{"las_count_mismatch.las", "byte 107",
                "legacy point count 5 disagrees with the 64-bit count 2"},
        BadFile{"las_offset_inside_header.las", "byte 96",
                "offset to point data 100 lies inside the header"},
        BadFile{"las_laz_extension.laz", "", "pdal translate in.laz out.las"},
        BadFile{"e57_signature.e57", "", "E57 is not read; convert it"},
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
