#include "speclink/io/conf.h"

#include <cmath>
#include <limits>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"

namespace speclink {
namespace {

// "tx ty tz qx qy qz qw" from tok[first..first+6].
ConfPose parse_pose(const std::vector<std::string_view>& tok, std::size_t first,
                    const std::string& name, const std::string& where) {
  double v[7];
  for (int i = 0; i < 7; ++i)
    if (!parse_double(tok[first + i], v[i]) || !std::isfinite(v[i]))
      throw FileError(name, where, "'" + std::string(tok[first + i]) + "' is not a finite number");
  ConfPose pose;
  pose.translation = {v[0], v[1], v[2]};
  const glm::dquat q(v[6], v[3], v[4], v[5]);  // glm takes (w, x, y, z)
  const double norm = glm::length(q);
  if (!(std::abs(norm - 1.0) < 1e-3))
    throw FileError(name, where, "quaternion has length " + std::to_string(norm) + ", expected 1");
  // scanalyze stores the conjugate of the rotation it applies: p' = R(q)^T p + t. Checked
  // against the zipper reconstruction (tests/io/conf_test.cpp): median 0.06 mm this way,
  // over 5 mm with R(q).
  pose.rotation = glm::conjugate(q / norm);
  return pose;
}

}  // namespace

ConfFile parse_conf_text(std::string_view text, const std::string& name,
                         const std::filesystem::path& folder) {
  if (text.empty()) throw FileError(name, "", "file is empty, expected bmesh lines");
  ConfFile conf;
  std::vector<std::string_view> tok;
  std::size_t pos = 0;
  std::uint64_t line_no = 0;
  while (pos < text.size()) {
    const std::string_view line = next_line(text, pos);
    ++line_no;
    split_tokens(line, tok);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string where = at_line(line_no);
    const std::string_view kind = tok[0];
    if (kind == "camera") {
      if (tok.size() != 8)
        throw FileError(name, where,
                        "camera has " + std::to_string(tok.size() - 1) +
                            " values, expected tx ty tz qx qy qz qw");
      if (conf.camera) throw FileError(name, where, "second camera line");
      conf.camera = parse_pose(tok, 1, name, where);
      continue;
    }
    if (kind != "bmesh" && kind != "mesh") {
      const std::size_t shown = std::min<std::size_t>(kind.size(), 32);
      throw FileError(name, where,
                      "unknown entry '" + std::string(kind.substr(0, shown)) +
                          "', expected 'bmesh FILE tx ty tz qx qy qz qw', mesh or camera");
    }
    if (tok.size() != 9)
      throw FileError(name, where,
                      std::string(kind) + " has " + std::to_string(tok.size() - 1) +
                          " values, expected " + (kind == "mesh" ? "NAME" : "FILE") +
                          " tx ty tz qx qy qz qw");
    ConfEntry e;
    e.name = std::string(tok[1]);
    e.file = folder / e.name;
    e.pose = parse_pose(tok, 2, name, where);
    e.line = line_no;
    (kind == "bmesh" ? conf.scans : conf.meshes).push_back(std::move(e));
  }
  if (conf.scans.empty()) throw FileError(name, at_line(line_no), "no bmesh entries");
  if (conf.scans.size() > std::numeric_limits<std::uint16_t>::max())
    throw FileError(name, "", "more than 65535 scans");
  return conf;
}

ConfFile parse_conf(const std::filesystem::path& path) {
  const FileBytes bytes(path);
  return parse_conf_text(bytes.view(), path.string(), path.parent_path());
}

PointCloud merge_conf_scans(const ConfFile& conf, std::vector<PointCloud> parts) {
  if (parts.size() != conf.scans.size() || parts.empty())
    throw Error("merge_conf_scans: " + std::to_string(parts.size()) + " clouds for " +
                std::to_string(conf.scans.size()) + " scans");
  PointCloud merged;
  merged.position_type = ScalarType::kFloat64;
  bool all_normals = true;
  for (const PointCloud& p : parts) all_normals &= p.has_normals();
  // Channels every scan has.
  for (const Channel& c : parts.front().channels) {
    bool everywhere = true;
    for (const PointCloud& p : parts) everywhere &= p.find_channel(c.name) != nullptr;
    if (everywhere) merged.channels.push_back({c.name, c.type, {}});
  }
  std::size_t total = 0;
  for (const PointCloud& p : parts) total += p.size();
  merged.positions.reserve(total);
  merged.scan_of_point.reserve(total);
  if (all_normals) merged.normals.reserve(total);
  for (Channel& c : merged.channels) c.values.reserve(total);
  for (std::size_t s = 0; s < parts.size(); ++s) {
    PointCloud& part = parts[s];
    const ConfEntry& e = conf.scans[s];
    const glm::dmat3 r = glm::mat3_cast(e.pose.rotation);
    for (std::size_t i = 0; i < part.size(); ++i) {
      merged.positions.push_back(r * part.positions[i] + e.pose.translation);
      merged.scan_of_point.push_back(static_cast<std::uint16_t>(s));
      if (all_normals) merged.normals.push_back(glm::vec3(r * glm::dvec3(part.normals[i])));
    }
    for (Channel& c : merged.channels) {
      const Channel* src = part.find_channel(c.name);
      c.values.insert(c.values.end(), src->values.begin(), src->values.end());
    }
    Scan scan = part.scans.empty() ? Scan{e.file.string(), Sensor{}, 0} : part.scans.front();
    scan.source = e.file.string();
    scan.point_count = part.size();
    scan.sensor.origin = r * scan.sensor.origin + e.pose.translation;
    scan.sensor.direction = r * scan.sensor.direction;
    scan.sensor.orientation = e.pose.rotation * scan.sensor.orientation;
    merged.scans.push_back(std::move(scan));
    merged.nonfinite_dropped += part.nonfinite_dropped;
    part = PointCloud{};  // its memory, as soon as it is merged
  }
  merged.check_consistent();
  return merged;
}

}  // namespace speclink
