// The point cloud every reader produces and every estimator consumes.
// Positions are double so that scans in UTM-like coordinates (~1e6) keep their precision.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "speclink/core/enum_names.h"

namespace speclink {

// Scalar types of file properties (PLY names: char uchar short ushort int uint float double).
enum class ScalarType : std::uint8_t {
  kInt8,
  kUInt8,
  kInt16,
  kUInt16,
  kInt32,
  kUInt32,
  kFloat32,
  kFloat64
};

// Named as in PLY headers.
template <>
struct EnumNames<ScalarType> {
  static constexpr std::array<EnumName<ScalarType>, 8> kValues{{
      {ScalarType::kInt8, "char"},
      {ScalarType::kUInt8, "uchar"},
      {ScalarType::kInt16, "short"},
      {ScalarType::kUInt16, "ushort"},
      {ScalarType::kInt32, "int"},
      {ScalarType::kUInt32, "uint"},
      {ScalarType::kFloat32, "float"},
      {ScalarType::kFloat64, "double"},
  }};
};
std::size_t byte_size(ScalarType type);
// Parses a PLY type name, including the sized aliases int8..float64.
std::optional<ScalarType> parse_ply_type(std::string_view name);

// One extra per-point scalar property kept from the file (colour, intensity, confidence,
// curvature, ...). `type` is the type it was stored as; writers use it again.
struct Channel {
  std::string name;
  ScalarType type = ScalarType::kFloat32;
  std::vector<double> values;
};

// Where the sensor that captured a scan was, in the cloud's frame.
struct Sensor {
  enum class Kind : std::uint8_t {
    kNone,       // unknown
    kPoint,      // a pinhole-like sensor at `origin` (PCD VIEWPOINT)
    kDirection,  // an orthographic-like sensor: it looks along -`direction` (Cyberware scans)
  };
  Kind kind = Kind::kNone;
  glm::dvec3 origin{0.0};
  glm::dquat orientation{1.0, 0.0, 0.0, 0.0};  // sensor frame -> cloud frame (w, x, y, z)
  glm::dvec3 direction{0.0, 0.0, 1.0};         // unit, from the surface towards the sensor
};
template <>
struct EnumNames<Sensor::Kind> {
  static constexpr std::array<EnumName<Sensor::Kind>, 3> kValues{{
      {Sensor::Kind::kNone, "none"},
      {Sensor::Kind::kPoint, "point"},
      {Sensor::Kind::kDirection, "direction"},
  }};
};

// One input scan of a (possibly merged) cloud.
struct Scan {
  std::string source;  // file the scan was read from
  Sensor sensor;
  std::size_t point_count = 0;
};

// Row-major grid of an organized cloud (PCD width x height, Stanford range_grid).
// cell_point[row * width + col] is a point index, or -1 where the sensor saw nothing.
struct Grid {
  std::uint32_t width = 0, height = 0;
  std::vector<std::int32_t> cell_point;
  bool empty() const { return width == 0 || height == 0; }
};

struct Bounds {
  glm::dvec3 min{0.0}, max{0.0};
  bool valid = false;  // false for a cloud without finite points
  double diagonal() const;
};

struct PointCloud {
  std::vector<glm::dvec3> positions;  // finite points only
  ScalarType position_type = ScalarType::kFloat32;
  std::vector<glm::vec3> normals;  // empty, or one per point
  ScalarType normal_type = ScalarType::kFloat32;
  std::vector<Channel> channels;  // extra properties, one value per point each
  Grid grid;                      // organized clouds only
  std::vector<Scan> scans;        // the scans merged into this cloud (one for a plain file)
  std::vector<std::uint16_t> scan_of_point;  // empty when there is at most one scan
  std::size_t nonfinite_dropped = 0;         // input points left out for NaN/Inf coordinates

  std::size_t size() const { return positions.size(); }
  bool empty() const { return positions.empty(); }
  bool has_normals() const { return !normals.empty(); }
  const Channel* find_channel(std::string_view name) const;
  Channel* find_channel(std::string_view name);
  std::size_t scan_index(std::size_t point) const {
    return scan_of_point.empty() ? 0 : scan_of_point[point];
  }
  // Throws speclink::Error if the per-point arrays disagree in size.
  void check_consistent() const;
};

Bounds compute_bounds(const PointCloud& cloud);

// Keeps the points with lo <= p <= hi (per coordinate) and their normals, channel values, scan
// indices and grid cells (cells of removed points become empty); the scans stay. Returns the
// number of points removed.
std::size_t crop(PointCloud& cloud, const glm::dvec3& lo, const glm::dvec3& hi);

}  // namespace speclink
