// The PLY writer (write_ply, cloud_io.h).
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <system_error>

#include "speclink/core/error.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/file_bytes.h"
#include "speclink/io/ply_header.h"

namespace speclink {

namespace {

using ply_detail::byteswapped;
using ply_detail::quote_token;

// `v` rounded to the nearest Int and clamped to its range (NaN gives 0).
template <class Int>
Int to_integer(double v) {
  if (std::isnan(v)) return 0;
  const double lo = static_cast<double>(std::numeric_limits<Int>::min());
  const double hi = static_cast<double>(std::numeric_limits<Int>::max());
  return static_cast<Int>(std::clamp(std::nearbyint(v), lo, hi));
}

class RowWriter {
 public:
  explicit RowWriter(PlyEncoding encoding) : encoding_(encoding) {}
  std::string& buffer() { return out_; }

  void put(ScalarType type, double v) {
    switch (type) {
      case ScalarType::kInt8:
        return put_value(to_integer<std::int8_t>(v));
      case ScalarType::kUInt8:
        return put_value(to_integer<std::uint8_t>(v));
      case ScalarType::kInt16:
        return put_value(to_integer<std::int16_t>(v));
      case ScalarType::kUInt16:
        return put_value(to_integer<std::uint16_t>(v));
      case ScalarType::kInt32:
        return put_value(to_integer<std::int32_t>(v));
      case ScalarType::kUInt32:
        return put_value(to_integer<std::uint32_t>(v));
      case ScalarType::kFloat32:
        return put_value(static_cast<float>(v));
      case ScalarType::kFloat64:
        return put_value(v);
    }
  }
  void end_row() {
    if (encoding_ == PlyEncoding::kAscii) out_.back() = '\n';
  }

 private:
  template <class T>
  void put_value(T v) {
    if (encoding_ == PlyEncoding::kAscii) {
      char buf[40];
      std::to_chars_result r;
      if constexpr (sizeof(T) == 1)
        r = std::to_chars(buf, buf + sizeof buf, static_cast<int>(v));
      else
        r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip for floats
      out_.append(buf, r.ptr);
      out_ += ' ';
      return;
    }
    if ((encoding_ == PlyEncoding::kBinaryBigEndian) != (std::endian::native == std::endian::big))
      v = byteswapped(v);
    char bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof v);
    out_.append(bytes, sizeof v);
  }

  PlyEncoding encoding_;
  std::string out_;
};

bool valid_property_name(std::string_view name) {
  if (name.empty()) return false;
  for (char c : name)
    if (static_cast<unsigned char>(c) <= 0x20 || c == 0x7f) return false;
  return true;
}

// Writes all of `data` to `fd`; false on error (errno set).
bool write_all(int fd, std::string_view data) {
  while (!data.empty()) {
    const ssize_t n = ::write(fd, data.data(), data.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data.remove_prefix(static_cast<std::size_t>(n));
  }
  return true;
}

std::string errno_text(int error) { return std::generic_category().message(error); }

}  // namespace

void write_ply(const std::filesystem::path& path, const PointCloud& cloud, PlyEncoding encoding) {
  const std::string file = path.string();
  cloud.check_consistent();
  const ScalarType position_type =
      cloud.position_type == ScalarType::kFloat64 ? ScalarType::kFloat64 : ScalarType::kFloat32;
  const ScalarType normal_type =
      cloud.normal_type == ScalarType::kFloat64 ? ScalarType::kFloat64 : ScalarType::kFloat32;
  std::vector<std::string_view> names = {"x", "y", "z"};
  if (cloud.has_normals()) names.insert(names.end(), {"nx", "ny", "nz"});
  for (const Channel& c : cloud.channels) {
    if (!valid_property_name(c.name) ||
        std::find(names.begin(), names.end(), c.name) != names.end()) {
      throw FileError(file, "",
                      "cannot write channel " + quote_token(c.name) +
                          " (empty, has spaces, or repeats a property name)");
    }
    names.push_back(c.name);
  }

  AtomicFile atomic(path);
  const int fd = atomic.fd();
  auto fail = [&](int error) { throw FileError(file, "", "write failed: " + errno_text(error)); };

  RowWriter rows(encoding);
  std::string& out = rows.buffer();
  out = "ply\nformat " + std::string(to_string(encoding)) +
        " 1.0\ncomment written by speclink\nelement vertex " + std::to_string(cloud.size()) + "\n";
  for (const char* axis : {"x", "y", "z"})
    out += "property " + std::string(to_string(position_type)) + " " + axis + "\n";
  if (cloud.has_normals()) {
    for (const char* axis : {"nx", "ny", "nz"})
      out += "property " + std::string(to_string(normal_type)) + " " + axis + "\n";
  }
  for (const Channel& c : cloud.channels)
    out += "property " + std::string(to_string(c.type)) + " " + c.name + "\n";
  out += "end_header\n";

  constexpr std::size_t kFlushBytes = std::size_t{1} << 20;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const glm::dvec3& p = cloud.positions[i];
    rows.put(position_type, p.x);
    rows.put(position_type, p.y);
    rows.put(position_type, p.z);
    if (cloud.has_normals()) {
      const glm::vec3& n = cloud.normals[i];
      rows.put(normal_type, n.x);
      rows.put(normal_type, n.y);
      rows.put(normal_type, n.z);
    }
    for (const Channel& c : cloud.channels) rows.put(c.type, c.values[i]);
    rows.end_row();
    if (out.size() >= kFlushBytes) {
      if (!write_all(fd, out)) fail(errno);
      out.clear();
    }
  }
  if (!write_all(fd, out)) fail(errno);
  atomic.commit();
}

}  // namespace speclink
