// Stanford .conf registration files: "bmesh FILE tx ty tz qx qy qz qw" per scan (a rigid
// transform into the common frame, applied as p' = R(q)^T p + t: the quaternion is that of the
// inverse rotation), "camera ..." lines ignored.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "speclink/io/cloud_io.h"

namespace speclink {

struct ConfScan {
  std::filesystem::path file;  // resolved against the .conf's folder
  glm::dvec3 translation{0.0};
  glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // the rotation applied (conjugate of the file's)
  std::uint64_t line = 0;                   // line of the bmesh entry
};

// Parses the entries; throws FileError (line, what) for malformed lines or missing files.
std::vector<ConfScan> parse_conf(const std::filesystem::path& path);

// Loads every scan, transforms it into the common frame (normals and sensors too) and merges
// them: PointCloud::scans lists them in order, scan_of_point says where each point came from.
// Channels present in every scan are kept; organized grids are not (they are per scan).
PointCloud read_conf(const std::filesystem::path& path, const ReadOptions& options = {},
                     SourceInfo* info = nullptr);

}  // namespace speclink
