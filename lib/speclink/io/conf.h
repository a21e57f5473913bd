// Stanford .conf registration files, as scanalyze writes them: one entry a line,
//   camera tx ty tz qx qy qz qw      the viewing camera of scanalyze's window (not a scanner)
//   bmesh FILE tx ty tz qx qy qz qw  a range scan and its rigid transform into the common frame
//   mesh NAME tx ty tz qx qy qz qw   another mesh of the set (e.g. the Cyberware cylindrical scan
//                                    dragonStandRight_cybcyl, which is not distributed)
// A transform is applied as p' = R(q)^T p + t: the quaternion is that of the inverse rotation.
// read_cloud (io/cloud_io.h) merges the bmesh scans; mesh entries are not scans to merge and
// become a warning.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "speclink/cloud/point_cloud.h"

namespace speclink {

struct ConfPose {
  glm::dvec3 translation{0.0};
  glm::dquat rotation{1.0, 0.0, 0.0, 0.0};  // the rotation applied (conjugate of the file's)
};

struct ConfEntry {
  std::string name;            // as written in the file
  std::filesystem::path file;  // resolved against the .conf's folder
  ConfPose pose;
  std::uint64_t line = 0;
};

struct ConfFile {
  std::optional<ConfPose> camera;  // scanalyze's viewing camera, if the file has one
  std::vector<ConfEntry> scans;    // bmesh entries, in file order
  std::vector<ConfEntry> meshes;   // mesh entries: noted, not merged
};

// Parses the entries of a .conf file's text (`name` for messages, `folder` to resolve file
// names). Throws FileError (line, what) for malformed lines, unknown entries, no bmesh entry
// or more than 65535 scans. Whether the scan files exist is checked when they are read.
ConfFile parse_conf_text(std::string_view text, const std::string& name,
                         const std::filesystem::path& folder);
// The same from a file.
ConfFile parse_conf(const std::filesystem::path& path);

// Transforms every scan into the common frame (normals and sensors too) and merges them, in
// the order of conf.scans (`parts[i]` was read from conf.scans[i].file): PointCloud::scans
// lists them, scan_of_point says where each point came from. Channels present in every scan
// are kept; organized grids are not (they are per scan).
PointCloud merge_conf_scans(const ConfFile& conf, std::vector<PointCloud> parts);

}  // namespace speclink
