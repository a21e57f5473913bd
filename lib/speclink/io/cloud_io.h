// Reading and writing point clouds in every format speclink knows, chosen by file content
// (magic bytes) and then extension: PLY, PCD, XYZ/CSV text, Stanford .conf.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "speclink/cloud/point_cloud.h"

namespace speclink {

struct ReadOptions {
  // Non-finite coordinates: by default the point is dropped and counted in
  // PointCloud::nonfinite_dropped; with reject_nonfinite the read fails with a FileError
  // naming the line or byte offset of the first such point.
  bool reject_nonfinite = false;
  // Upper bound on the points a header may announce before any allocation (guards against
  // "element vertex 1000000000000"). The byte size of the file is checked too.
  std::uint64_t max_points = std::uint64_t{1} << 31;
};

// What a reader learned about the file beyond the cloud itself (for `speclink info`).
struct SourceInfo {
  std::string format;    // "ply", "pcd", "xyz", "csv", "conf"
  std::string encoding;  // "ascii", "binary_little_endian", "binary_big_endian", "binary",
                         // "binary_compressed", "text"
  std::uint64_t points_in_file = 0;         // including non-finite ones
  std::vector<std::string> other_elements;  // e.g. "range_grid 204800 (list)", "face 69451"
  std::vector<std::string> scans_merged;    // .conf: the files merged, in order
};

enum class PlyEncoding : std::uint8_t { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// Reads any supported cloud file. Throws FileError (file, position, what was expected).
PointCloud read_cloud(const std::filesystem::path& path, const ReadOptions& options = {},
                      SourceInfo* info = nullptr);

// Writes a cloud as PLY with every property it has (normals, channels). Writes to a
// temporary file beside `path` and renames it, so a failed write leaves no partial file.
void write_ply(const std::filesystem::path& path, const PointCloud& cloud,
               PlyEncoding encoding = PlyEncoding::kBinaryLittleEndian);

}  // namespace speclink
