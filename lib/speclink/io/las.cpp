// LAS reader: the public header block, the variable length records (for their names and to
// find LAZ), then the point records, every count checked against the bytes left first.
// Layout from the ASPRS LAS 1.4 specification (R15), tables 3-4 and 7-17.
#include "speclink/io/las.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"

namespace speclink {
namespace {

// Bytes of the public header block by minor version (1.0-1.2, 1.3, 1.4).
constexpr std::size_t kHeader12 = 227, kHeader13 = 235, kHeader14 = 375;
constexpr std::size_t kVlrHeader = 54;

// Record sizes of point formats 0-10 (table 7 on), without extra bytes.
constexpr std::size_t kRecordBytes[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

// Where a format keeps red green blue (0: it has none).
std::size_t rgb_offset(unsigned format) {
  switch (format) {
    case 2:
      return 20;
    case 3:
    case 5:
      return 28;
    case 7:
    case 8:
    case 10:
      return 30;
    default:
      return 0;
  }
}

bool has_waveform(unsigned format) {
  return format == 4 || format == 5 || format == 9 || format == 10;
}

// Little-endian reads at an offset the caller has checked.
template <class T>
T get(std::string_view bytes, std::size_t at) {
  T v;
  std::memcpy(&v, bytes.data() + at, sizeof v);
  if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof v);
    std::reverse(b, b + sizeof(T));
    std::memcpy(&v, b, sizeof v);
  }
  return v;
}

// A fixed-size text field without its NUL padding, unprintable bytes as '?'.
std::string text_field(std::string_view bytes, std::size_t at, std::size_t size) {
  std::string s;
  for (std::size_t i = 0; i < size && bytes[at + i] != '\0'; ++i) {
    const unsigned char c = static_cast<unsigned char>(bytes[at + i]);
    s += c >= 0x20 && c < 0x7f ? static_cast<char>(c) : '?';
  }
  return s;
}

std::string format_double(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct LasHeader {
  unsigned major = 0, minor = 0;
  std::size_t header_size = 0;
  std::uint64_t point_offset = 0;
  std::uint32_t vlr_count = 0;
  unsigned format = 0;
  std::size_t record_bytes = 0;
  std::uint64_t points = 0;
  glm::dvec3 scale{1.0}, offset{0.0}, min{0.0}, max{0.0};
  std::uint32_t evlr_count = 0;
};

LasHeader parse_header(std::string_view bytes, const std::string& file,
                       const ReadOptions& options) {
  auto fail = [&](std::uint64_t at, const std::string& what) {
    throw FileError(file, at_byte(at), what);
  };
  if (bytes.size() < kHeader12)
    fail(bytes.size(), "the file ends inside the LAS header (" + std::to_string(kHeader12) +
                           " bytes at least, the file has " + std::to_string(bytes.size()) + ")");
  if (!bytes.starts_with("LASF")) fail(0, "not a LAS file (expected 'LASF')");
  LasHeader h;
  h.major = get<std::uint8_t>(bytes, 24);
  h.minor = get<std::uint8_t>(bytes, 25);
  if (h.major != 1 || h.minor > 4)
    fail(24, "LAS version " + std::to_string(h.major) + "." + std::to_string(h.minor) +
                 ", expected 1.0 to 1.4");
  const std::size_t needed = h.minor >= 4 ? kHeader14 : h.minor == 3 ? kHeader13 : kHeader12;
  h.header_size = get<std::uint16_t>(bytes, 94);
  if (h.header_size < needed)
    fail(94, "header size " + std::to_string(h.header_size) + ", expected at least " +
                 std::to_string(needed) + " for LAS 1." + std::to_string(h.minor));
  if (h.header_size > bytes.size() || needed > bytes.size())
    fail(bytes.size(), "the file ends inside the LAS header (" + std::to_string(h.header_size) +
                           " bytes, the file has " + std::to_string(bytes.size()) + ")");
  h.point_offset = get<std::uint32_t>(bytes, 96);
  if (h.point_offset < h.header_size)
    fail(96, "offset to point data " + std::to_string(h.point_offset) +
                 " lies inside the header (" + std::to_string(h.header_size) + " bytes)");
  if (h.point_offset > bytes.size())
    fail(96, "offset to point data " + std::to_string(h.point_offset) + " is past the end (" +
                 std::to_string(bytes.size()) + " bytes)");
  h.vlr_count = get<std::uint32_t>(bytes, 100);
  const unsigned format_byte = get<std::uint8_t>(bytes, 104);
  // LASzip marks a compressed body by setting bit 7 (older versions bit 6) of the format.
  if (format_byte & 0xC0)
    fail(104,
         "LAZ (compressed LAS) is not read; convert it to LAS first, e.g. "
         "`pdal translate in.laz out.las` or `laszip -i in.laz -o out.las`");
  h.format = format_byte;
  if (h.format > 10)
    fail(104, "point data format " + std::to_string(h.format) + ", expected 0 to 10");
  h.record_bytes = get<std::uint16_t>(bytes, 105);
  if (h.record_bytes < kRecordBytes[h.format])
    fail(105, "point record length " + std::to_string(h.record_bytes) + ", but point format " +
                  std::to_string(h.format) + " takes " + std::to_string(kRecordBytes[h.format]) +
                  " bytes");
  const std::uint64_t legacy = get<std::uint32_t>(bytes, 107);
  h.points = legacy;
  if (h.minor >= 4) {
    const std::uint64_t count = get<std::uint64_t>(bytes, 247);
    if (legacy != 0 && count != 0 && legacy != count)
      fail(107, "legacy point count " + std::to_string(legacy) + " disagrees with the 64-bit " +
                    "count " + std::to_string(count) + " (byte 247)");
    h.points = count != 0 ? count : legacy;
    h.evlr_count = get<std::uint32_t>(bytes, 243);
  }
  for (int a = 0; a < 3; ++a) {
    h.scale[a] = get<double>(bytes, 131 + 8 * a);
    h.offset[a] = get<double>(bytes, 155 + 8 * a);
    h.max[a] = get<double>(bytes, 179 + 16 * a);
    h.min[a] = get<double>(bytes, 187 + 16 * a);
    if (!std::isfinite(h.scale[a]) || h.scale[a] == 0.0)
      fail(131 + 8 * a, std::string(1, "xyz"[a]) + " scale factor " + format_double(h.scale[a]) +
                            ", expected a finite non-zero number");
    if (!std::isfinite(h.offset[a]))
      fail(155 + 8 * a, std::string(1, "xyz"[a]) + " offset " + format_double(h.offset[a]) +
                            ", expected a finite number");
  }
  if (h.points > options.max_points)
    fail(h.minor >= 4 ? 247 : 107, "the header announces " + grouped(h.points) +
                                       " points, more than the " + grouped(options.max_points) +
                                       " points speclink reads");
  const std::uint64_t left = bytes.size() - h.point_offset;
  if (h.points > left / h.record_bytes)
    fail(h.point_offset, "point data ends early: " + grouped(h.points) + " points of " +
                             std::to_string(h.record_bytes) + " bytes need " +
                             grouped(h.points * h.record_bytes) + " bytes, only " + grouped(left) +
                             " follow");
  return h;
}

// The VLRs between the header and the point data: names for info, and LASzip's, which marks a
// compressed file whatever its format byte says.
std::vector<std::string> read_vlrs(std::string_view bytes, const LasHeader& h,
                                   const std::string& file) {
  std::vector<std::string> names;
  const std::uint64_t room = h.point_offset - h.header_size;
  if (h.vlr_count > room / kVlrHeader)
    throw FileError(file, at_byte(100),
                    std::to_string(h.vlr_count) + " VLRs announced, but only " +
                        std::to_string(room) + " bytes lie between the header and the points");
  std::uint64_t pos = h.header_size;
  for (std::uint32_t i = 0; i < h.vlr_count; ++i) {
    if (pos + kVlrHeader > h.point_offset)
      throw FileError(file, at_byte(pos),
                      "VLR " + std::to_string(i + 1) + " of " + std::to_string(h.vlr_count) +
                          " runs into the point data (offset " + std::to_string(h.point_offset) +
                          ")");
    const std::string user = text_field(bytes, pos + 2, 16);
    const unsigned record = get<std::uint16_t>(bytes, pos + 18);
    const std::uint64_t length = get<std::uint16_t>(bytes, pos + 20);
    if (pos + kVlrHeader + length > h.point_offset)
      throw FileError(file, at_byte(pos + 20),
                      "VLR " + std::to_string(i + 1) + " ('" + user + "' " +
                          std::to_string(record) + ") has " + std::to_string(length) +
                          " bytes, past the point data (offset " + std::to_string(h.point_offset) +
                          ")");
    if (user == "laszip encoded")
      throw FileError(file, at_byte(pos),
                      "LAZ (compressed LAS: a LASzip VLR) is not read; convert it to LAS "
                      "first, e.g. `pdal translate in.laz out.las` or "
                      "`laszip -i in.laz -o out.las`");
    const std::string description = text_field(bytes, pos + 22, 32);
    names.push_back("VLR " + user + " " + std::to_string(record) +
                    (description.empty() ? "" : " (" + description + ")"));
    pos += kVlrHeader + length;
  }
  return names;
}

PointCloud read_las_bytes(std::string_view bytes, const std::string& file,
                          const ReadOptions& options, SourceInfo* info) {
  const LasHeader h = parse_header(bytes, file, options);
  std::vector<std::string> vlrs = read_vlrs(bytes, h, file);

  PointCloud cloud;
  cloud.position_type = ScalarType::kFloat64;
  const std::size_t rgb = rgb_offset(h.format);
  const bool extended = h.format >= 6;
  cloud.channels.push_back({"intensity", ScalarType::kUInt16, {}});
  cloud.channels.push_back({"classification", ScalarType::kUInt8, {}});
  if (rgb)
    for (const char* c : {"red", "green", "blue"})
      cloud.channels.push_back({c, ScalarType::kUInt16, {}});
  const std::size_t n = static_cast<std::size_t>(h.points);  // fits the file: checked
  cloud.positions.reserve(n);
  for (Channel& c : cloud.channels) c.values.reserve(n);

  const std::size_t begin = static_cast<std::size_t>(h.point_offset);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t at = begin + i * h.record_bytes;
    const glm::dvec3 p(double(get<std::int32_t>(bytes, at)) * h.scale.x + h.offset.x,
                       double(get<std::int32_t>(bytes, at + 4)) * h.scale.y + h.offset.y,
                       double(get<std::int32_t>(bytes, at + 8)) * h.scale.z + h.offset.z);
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      if (options.reject_nonfinite)
        throw FileError(file, at_byte(at),
                        "point " + std::to_string(i) +
                            " scales to a non-finite coordinate; non-finite coordinates are "
                            "rejected (strict reading)");
      ++cloud.nonfinite_dropped;
      continue;
    }
    cloud.positions.push_back(p);
    cloud.channels[0].values.push_back(get<std::uint16_t>(bytes, at + 12));
    cloud.channels[1].values.push_back(extended ? get<std::uint8_t>(bytes, at + 16)
                                                : get<std::uint8_t>(bytes, at + 15) & 31u);
    if (rgb)
      for (int c = 0; c < 3; ++c)
        cloud.channels[2 + c].values.push_back(get<std::uint16_t>(bytes, at + rgb + 2 * c));
  }
  cloud.scans.push_back({file, Sensor{}, cloud.positions.size()});
  cloud.check_consistent();

  if (info) {
    info->format = "las";
    info->encoding = "LAS " + std::to_string(h.major) + "." + std::to_string(h.minor) +
                     ", point format " + std::to_string(h.format);
    info->points_in_file = h.points;
    info->other_elements = std::move(vlrs);
    if (h.record_bytes > kRecordBytes[h.format])
      info->other_elements.push_back(std::to_string(h.record_bytes - kRecordBytes[h.format]) +
                                     " extra bytes per point " + "(not read)");
    if (has_waveform(h.format)) info->other_elements.push_back("waveform packets (not read)");
    if (h.evlr_count)
      info->other_elements.push_back(std::to_string(h.evlr_count) + " extended VLRs (not read)");
    // The header's bounds should hold every point (to the rounding of the scale).
    const Bounds b = compute_bounds(cloud);
    if (b.valid) {
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const double slack = std::abs(h.scale[a]) + 1e-9 * std::max(std::abs(h.min[a]), 1.0);
        inside &= b.min[a] >= h.min[a] - slack && b.max[a] <= h.max[a] + slack;
      }
      if (!inside) {
        char buf[320];
        std::snprintf(buf, sizeof buf,
                      "the header's bounds (%.9g %.9g %.9g .. %.9g %.9g %.9g) do not hold the "
                      "points (%.9g %.9g %.9g .. %.9g %.9g %.9g)",
                      h.min.x, h.min.y, h.min.z, h.max.x, h.max.y, h.max.z, b.min.x, b.min.y,
                      b.min.z, b.max.x, b.max.y, b.max.z);
        info->warn(file, at_byte(179), buf);
      }
    }
  }
  return cloud;
}

}  // namespace

PointCloud read_las_buffer(std::string_view bytes, std::string_view name,
                           const ReadOptions& options, SourceInfo* info) {
  return read_las_bytes(bytes, std::string(name), options, info);
}

PointCloud read_las(const std::filesystem::path& path, const ReadOptions& options,
                    SourceInfo* info) {
  const std::string file = path.string();
  const FileBytes bytes(file);
  return read_las_bytes(bytes.view(), file, options, info);
}

}  // namespace speclink
