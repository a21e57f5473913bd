// Reading and writing point clouds in every format speclink knows, chosen by file content
// (magic bytes) and then extension: PLY, PCD, LAS, XYZ/CSV/PTS text, Stanford .conf. LAZ and
// E57 files are recognized and refused with the command that converts them.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "speclink/cloud/point_cloud.h"
#include "speclink/core/enum_names.h"

namespace speclink {

struct ReadOptions {
  // Non-finite coordinates: by default the point is dropped and counted in
  // PointCloud::nonfinite_dropped; with reject_nonfinite the read fails with a FileError
  // naming the line or byte offset of the first such point. Organized PCD clouds are exempt:
  // there a non-finite point is how the camera marks a pixel that saw nothing (an empty cell
  // of PointCloud::grid), not a damaged value.
  bool reject_nonfinite = false;
  // Upper bound on the points a header may announce before any allocation (guards against
  // "element vertex 1000000000000"). The byte size of the file is checked too.
  std::uint64_t max_points = std::uint64_t{1} << 31;
  // Text clouds (XYZ, CSV, PTS): what each column is, as a header line would name it (see
  // io/xyz.h); empty: from the file's header line or from the values. Reading any other
  // format with columns set is an error.
  std::vector<std::string> columns;
};

// What a reader learned about the file beyond the cloud itself (for `speclink info`).
struct SourceInfo {
  std::string format;    // "ply", "pcd", "las", "xyz", "csv", "pts", "conf"
  std::string encoding;  // "ascii", "binary_little_endian", "binary_big_endian", "binary",
                         // "binary_compressed", "text", "LAS 1.4 point format 6"
  std::uint64_t points_in_file = 0;         // including non-finite ones
  std::vector<std::string> other_elements;  // e.g. "range_grid 204800 (list)", "face 69451"
  std::vector<std::string> scans_merged;    // .conf: the files merged, in order
  // Text clouds: what each column was taken as and why, e.g. "4-6 nx ny nz (unit vectors)".
  std::vector<std::string> columns;
  // What the user should know about a file that was read nonetheless, each "FILE: WHERE:
  // WHAT" like a FileError (an unknown PLY header line, a .conf mesh entry not merged, float
  // coordinates quantized far from the origin). At most kMaxWarnings are kept.
  std::vector<std::string> warnings;
  std::size_t warnings_dropped = 0;  // beyond kMaxWarnings
  static constexpr std::size_t kMaxWarnings = 32;

  void warn(const std::string& file, const std::string& where, const std::string& what);
};

enum class PlyEncoding : std::uint8_t { kAscii, kBinaryLittleEndian, kBinaryBigEndian };
// Named as in PLY headers.
template <>
struct EnumNames<PlyEncoding> {
  static constexpr std::array<EnumName<PlyEncoding>, 3> kValues{{
      {PlyEncoding::kAscii, "ascii"},
      {PlyEncoding::kBinaryLittleEndian, "binary_little_endian"},
      {PlyEncoding::kBinaryBigEndian, "binary_big_endian"},
  }};
};

// Reads any supported cloud file. Throws FileError (file, position, what was expected).
// Warnings go to info->warnings (pass `info` to show them).
PointCloud read_cloud(const std::filesystem::path& path, const ReadOptions& options = {},
                      SourceInfo* info = nullptr);

// Writes a cloud as PLY with every property it has (normals, channels). Writes to a
// temporary file beside `path` and renames it, so a failed write leaves no partial file.
void write_ply(const std::filesystem::path& path, const PointCloud& cloud,
               PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace speclink
