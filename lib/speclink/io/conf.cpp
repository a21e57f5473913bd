#include "speclink/io/conf.h"

#include <cmath>
#include <limits>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"

namespace speclink {
namespace {

// Thrown by a read_conf nested in another one; that one names itself and the line.
class NestedConf : public Error {
 public:
  NestedConf() : Error("nested .conf") {}
};

}  // namespace

std::vector<ConfScan> parse_conf(const std::filesystem::path& path) {
  const std::string name = path.string();
  const std::string text = read_file_bytes(path);
  if (text.empty()) throw FileError(name, "", "file is empty, expected bmesh lines");
  const std::filesystem::path folder = path.parent_path();
  std::vector<ConfScan> scans;
  std::size_t pos = 0;
  std::uint64_t line_no = 0;
  while (pos < text.size()) {
    const std::string_view line = next_line(text, pos);
    ++line_no;
    const auto tok = split_tokens(line);
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string where = at_line(line_no);
    if (tok[0] == "camera") continue;
    if (tok[0] != "bmesh")
      throw FileError(name, where,
                      "unknown entry '" + std::string(tok[0]) +
                          "', expected 'bmesh FILE tx ty tz qx qy qz qw' or camera");
    if (tok.size() != 9)
      throw FileError(name, where,
                      "bmesh has " + std::to_string(tok.size() - 1) +
                          " values, expected FILE tx ty tz qx qy qz qw");
    double v[7];
    for (int i = 0; i < 7; ++i)
      if (!parse_double(tok[2 + i], v[i]) || !std::isfinite(v[i]))
        throw FileError(name, where, "'" + std::string(tok[2 + i]) + "' is not a finite number");
    ConfScan s;
    s.file = folder / std::string(tok[1]);
    s.translation = {v[0], v[1], v[2]};
    const glm::dquat q(v[6], v[3], v[4], v[5]);  // glm takes (w, x, y, z)
    const double norm = glm::length(q);
    if (!(std::abs(norm - 1.0) < 1e-3))
      throw FileError(name, where,
                      "quaternion has length " + std::to_string(norm) + ", expected 1");
    // scanalyze stores the conjugate of the rotation it applies: p' = R(q)^T p + t. Checked
    // against the zipper reconstruction (tests/io/conf_test.cpp): median 0.06 mm this way,
    // over 5 mm with R(q).
    s.rotation = glm::conjugate(q / norm);
    s.line = line_no;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(s.file, ec))
      throw FileError(name, where, "scan file '" + s.file.string() + "' not found");
    scans.push_back(std::move(s));
  }
  if (scans.empty()) throw FileError(name, at_line(line_no), "no bmesh entries");
  if (scans.size() > std::numeric_limits<std::uint16_t>::max())
    throw FileError(name, "", "more than 65535 scans");
  return scans;
}

PointCloud read_conf(const std::filesystem::path& path, const ReadOptions& options,
                     SourceInfo* info) {
  // A .conf naming a .conf (or itself) would recurse without end.
  thread_local int depth = 0;
  if (depth > 0) throw NestedConf();
  struct DepthGuard {
    DepthGuard() { ++depth; }
    ~DepthGuard() { --depth; }
  } guard;
  const std::vector<ConfScan> entries = parse_conf(path);
  PointCloud merged;
  merged.position_type = ScalarType::kFloat64;
  bool all_normals = true;
  std::vector<PointCloud> parts;
  parts.reserve(entries.size());
  std::uint64_t in_file = 0;
  for (const ConfScan& e : entries) {
    SourceInfo part_info;
    try {
      parts.push_back(read_cloud(e.file, options, &part_info));
    } catch (const NestedConf&) {
      throw FileError(
          path.string(), at_line(e.line),
          "scan file '" + e.file.string() + "' is a .conf; a .conf file cannot list another .conf");
    }
    in_file += part_info.points_in_file;
    all_normals &= parts.back().has_normals();
    if (info) info->scans_merged.push_back(e.file.string());
  }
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
  for (std::size_t s = 0; s < parts.size(); ++s) {
    const PointCloud& part = parts[s];
    const ConfScan& e = entries[s];
    const glm::dmat3 r = glm::mat3_cast(e.rotation);
    for (std::size_t i = 0; i < part.size(); ++i) {
      merged.positions.push_back(r * part.positions[i] + e.translation);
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
    scan.sensor.origin = r * scan.sensor.origin + e.translation;
    scan.sensor.direction = r * scan.sensor.direction;
    scan.sensor.orientation = e.rotation * scan.sensor.orientation;
    merged.scans.push_back(std::move(scan));
    merged.nonfinite_dropped += part.nonfinite_dropped;
  }
  merged.check_consistent();
  if (info) {
    info->format = "conf";
    info->encoding = "text";
    info->points_in_file = in_file;
  }
  return merged;
}

}  // namespace speclink
