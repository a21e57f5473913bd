#include "speclink/cloud/point_cloud.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "speclink/core/error.h"

namespace speclink {

std::size_t byte_size(ScalarType type) {
  static constexpr std::array<std::size_t, 8> kSizes = {1, 1, 2, 2, 4, 4, 4, 8};
  return kSizes[static_cast<std::size_t>(type)];
}

std::optional<ScalarType> parse_ply_type(std::string_view name) {
  if (const std::optional<ScalarType> t = parse_enum<ScalarType>(name)) return t;
  // The sized aliases.
  static constexpr std::array<EnumName<ScalarType>, 8> kSized = {{
      {ScalarType::kInt8, "int8"},
      {ScalarType::kUInt8, "uint8"},
      {ScalarType::kInt16, "int16"},
      {ScalarType::kUInt16, "uint16"},
      {ScalarType::kInt32, "int32"},
      {ScalarType::kUInt32, "uint32"},
      {ScalarType::kFloat32, "float32"},
      {ScalarType::kFloat64, "float64"},
  }};
  for (const EnumName<ScalarType>& e : kSized)
    if (e.name == name) return e.value;
  return std::nullopt;
}

double Bounds::diagonal() const { return valid ? glm::length(max - min) : 0.0; }

const Channel* PointCloud::find_channel(std::string_view name) const {
  for (const Channel& c : channels)
    if (c.name == name) return &c;
  return nullptr;
}

Channel* PointCloud::find_channel(std::string_view name) {
  for (Channel& c : channels)
    if (c.name == name) return &c;
  return nullptr;
}

void PointCloud::check_consistent() const {
  const std::size_t n = positions.size();
  auto fail = [&](const std::string& what) {
    throw Error("point cloud: " + what + " has a size other than the " + std::to_string(n) +
                " points");
  };
  if (!normals.empty() && normals.size() != n) fail("normals");
  for (const Channel& c : channels)
    if (c.values.size() != n) fail("channel '" + c.name + "'");
  if (!scan_of_point.empty() && scan_of_point.size() != n) fail("scan_of_point");
  if (!grid.empty() && grid.cell_point.size() != std::size_t{grid.width} * grid.height)
    throw Error("point cloud: grid cell table does not match its width x height");
}

Bounds compute_bounds(const PointCloud& cloud) {
  Bounds b;
  for (const glm::dvec3& p : cloud.positions) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
    if (!b.valid) {
      b.min = b.max = p;
      b.valid = true;
    } else {
      b.min = glm::min(b.min, p);
      b.max = glm::max(b.max, p);
    }
  }
  return b;
}

std::size_t crop(PointCloud& cloud, const glm::dvec3& lo, const glm::dvec3& hi) {
  cloud.check_consistent();
  const std::size_t n = cloud.size();
  std::vector<std::int32_t> new_index(n, -1);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3& p = cloud.positions[i];
    const bool inside =
        p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
    if (!inside) continue;
    new_index[i] = std::int32_t(kept);
    cloud.positions[kept] = p;
    if (!cloud.normals.empty()) cloud.normals[kept] = cloud.normals[i];
    for (Channel& c : cloud.channels) c.values[kept] = c.values[i];
    if (!cloud.scan_of_point.empty()) cloud.scan_of_point[kept] = cloud.scan_of_point[i];
    ++kept;
  }
  cloud.positions.resize(kept);
  if (!cloud.normals.empty()) cloud.normals.resize(kept);
  for (Channel& c : cloud.channels) c.values.resize(kept);
  if (!cloud.scan_of_point.empty()) cloud.scan_of_point.resize(kept);
  for (std::int32_t& cell : cloud.grid.cell_point)
    if (cell >= 0) cell = std::size_t(cell) < n ? new_index[std::size_t(cell)] : -1;
  return n - kept;
}

}  // namespace speclink
