#include "speclink/io/pcd.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"
#include "speclink/io/pcl_module.h"

namespace speclink {
namespace {

struct PcdField {
  std::string name;
  char type = 'F';
  std::size_t size = 4;
  std::size_t count = 1;
};

// VIEWPOINT tx ty tz qw qx qy qz as PCL writes it for a cloud without a pose.
constexpr std::array<double, 7> kDefaultViewpoint{0, 0, 0, 1, 0, 0, 0};

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0, height = 1, points = 0;
  std::string data;
  std::size_t data_offset = 0;  // byte offset of the body
  std::uint64_t data_line = 0;  // line number of the DATA line
  // VIEWPOINT tx ty tz qw qx qy qz; absent in PCD 0.5 files, which PCL reads as the default.
  std::array<double, 7> viewpoint = kDefaultViewpoint;
  std::size_t point_size() const {
    std::size_t s = 0;
    for (const PcdField& f : fields) s += f.size * f.count;
    return s;
  }
  std::size_t values_per_point() const {
    std::size_t s = 0;
    for (const PcdField& f : fields) s += f.count;
    return s;
  }
};

// A plain decimal integer ("+" allowed, as PCL's stream extraction takes it); nothing else,
// so that PCL and speclink read the same numbers ("4." would be 4 for one, 4 for the other
// and then a failed read).
bool parse_count(std::string_view token, std::uint64_t& value) {
  if (!token.empty() && token[0] == '+') token.remove_prefix(1);
  if (token.empty() || token.size() > 15) return false;
  value = 0;
  for (char c : token) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + std::uint64_t(c - '0');
  }
  return true;
}

PcdHeader parse_header(std::string_view bytes, const std::string& name,
                       const ReadOptions& options) {
  if (bytes.empty()) throw FileError(name, "", "file is empty, expected a PCD header");
  PcdHeader h;
  bool have_fields = false, have_size = false, have_type = false, have_width = false,
       have_points = false;
  std::set<std::string> seen;  // header keywords read so far
  std::size_t pos = 0;
  std::uint64_t line_no = 0;
  while (pos < bytes.size()) {
    const std::size_t start = pos;
    const std::string_view line = next_line(bytes, pos);
    ++line_no;
    const std::string where = at_line(line_no);
    if (line.find('\0') != std::string_view::npos)
      throw FileError(name, where, "binary data in the header, expected a PCD header line");
    const auto tok = split_tokens(line);
    // PCL skips only truly empty lines; one of spaces or a bare '\r' ends its header there.
    if (tok.empty() && bytes[start] != '\n')
      throw FileError(name, where,
                      "blank line of whitespace in the header, expected a header line or an "
                      "empty line (PCL's reader stops at it)");
    if (tok.empty() || tok[0][0] == '#') continue;
    const std::string_view key = tok[0];
    const std::size_t n = tok.size() - 1;
    // A last line without its newline, before DATA: the file was cut inside the header.
    if (key != "DATA" && bytes.find('\n', start) == std::string_view::npos)
      throw FileError(name, where, "missing DATA line (the file ends inside the header)");
    // PCL acts on every keyword line as it reads it (a POINTS line resizes the cloud's buffer
    // to POINTS x the current point size), so a repeated keyword is never harmless: a first
    // "POINTS 10000000000007" allocates before a later "POINTS 4" is seen.
    if (key != "VERSION" && !seen.insert(std::string(key == "COLUMNS" ? "FIELDS" : key)).second)
      throw FileError(
          name, where,
          "header keyword " + std::string(key) + " appears twice, expected each header line once");
    // `what`: what the values are, e.g. "one per field".
    auto need_values = [&](std::size_t expected, std::string_view what = {}) {
      if (n != expected)
        throw FileError(name, where,
                        std::string(key) + " has " + std::to_string(n) + " value" +
                            (n == 1 ? "" : "s") + ", expected " + std::to_string(expected) +
                            (what.empty() ? "" : " (" + std::string(what) + ")"));
    };
    auto need_fields = [&] {
      if (!have_fields)
        throw FileError(name, where, std::string(key) + " before FIELDS, expected FIELDS first");
    };
    if (key == "VERSION") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (n == 0) throw FileError(name, where, "FIELDS lists no fields");
      if (n > 4096) throw FileError(name, where, "FIELDS lists more than 4096 fields");
      h.fields.resize(n);
      for (std::size_t i = 0; i < n; ++i) h.fields[i].name = std::string(tok[i + 1]);
      have_fields = true;
    } else if (key == "SIZE") {
      need_fields();
      need_values(h.fields.size(), "one per field");
      for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t s = 0;
        if (!parse_count(tok[i + 1], s) || (s != 1 && s != 2 && s != 4 && s != 8))
          throw FileError(name, where,
                          "SIZE '" + std::string(tok[i + 1]) + "' is not 1, 2, 4 or 8");
        h.fields[i].size = s;
      }
      have_size = true;
    } else if (key == "TYPE") {
      need_fields();
      need_values(h.fields.size(), "one per field");
      for (std::size_t i = 0; i < n; ++i) {
        const std::string_view t = tok[i + 1];
        if (t.size() != 1 || (t[0] != 'F' && t[0] != 'I' && t[0] != 'U'))
          throw FileError(name, where, "TYPE '" + std::string(t) + "' is not F, I or U");
        h.fields[i].type = t[0];
      }
      have_type = true;
    } else if (key == "COUNT") {
      need_fields();
      need_values(h.fields.size(), "one per field");
      for (std::size_t i = 0; i < n; ++i) {
        std::uint64_t c = 0;
        if (!parse_count(tok[i + 1], c) || c == 0 || c > 65536)
          throw FileError(name, where,
                          "COUNT '" + std::string(tok[i + 1]) + "' is not in 1..65536");
        h.fields[i].count = c;
      }
    } else if (key == "WIDTH") {
      need_values(1);
      if (!parse_count(tok[1], h.width))
        throw FileError(name, where, "WIDTH '" + std::string(tok[1]) + "' is not a count");
      have_width = true;
    } else if (key == "HEIGHT") {
      need_values(1);
      if (!parse_count(tok[1], h.height) || h.height == 0)
        throw FileError(name, where, "HEIGHT '" + std::string(tok[1]) + "' is not a count >= 1");
    } else if (key == "VIEWPOINT") {
      need_values(7, "tx ty tz qw qx qy qz");
      for (std::size_t i = 1; i <= 7; ++i) {
        double v = 0;
        if (!parse_double(tok[i], v) || !std::isfinite(v))
          throw FileError(name, where,
                          "VIEWPOINT value '" + std::string(tok[i]) + "' is not a finite number");
        h.viewpoint[i - 1] = v;
      }
    } else if (key == "POINTS") {
      need_values(1);
      if (!parse_count(tok[1], h.points))
        throw FileError(name, where, "POINTS '" + std::string(tok[1]) + "' is not a count");
      have_points = true;
    } else if (key == "DATA") {
      need_values(1);
      h.data = std::string(tok[1]);
      if (h.data != "ascii" && h.data != "binary" && h.data != "binary_compressed")
        throw FileError(name, where,
                        "DATA '" + h.data + "', expected ascii, binary or binary_compressed");
      h.data_offset = pos;
      h.data_line = line_no;
      break;
    } else {
      throw FileError(name, where,
                      "unknown header keyword '" + std::string(key) +
                          "', expected VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, "
                          "VIEWPOINT, POINTS or DATA");
    }
  }
  if (h.data.empty())
    throw FileError(name, at_line(line_no), "no DATA line, expected a PCD header");
  const std::string where = at_line(h.data_line);
  if (!have_fields || !have_size || !have_type || !have_width)
    throw FileError(name, where, "header lacks FIELDS, SIZE, TYPE or WIDTH");
  for (const PcdField& f : h.fields)
    if (f.type == 'F' && f.size != 4 && f.size != 8)
      throw FileError(
          name, where,
          "field '" + f.name + "' is F with SIZE " + std::to_string(f.size) + ", expected 4 or 8");
  if (h.width > options.max_points || h.height > options.max_points ||
      h.width * h.height > options.max_points)
    throw FileError(name, where,
                    "WIDTH x HEIGHT = " + std::to_string(h.width) + " x " +
                        std::to_string(h.height) + " exceeds the limit of " +
                        std::to_string(options.max_points) + " points");
  if (!have_points) h.points = h.width * h.height;
  if (h.points != h.width * h.height)
    throw FileError(name, where,
                    "POINTS " + std::to_string(h.points) +
                        " disagrees with WIDTH x HEIGHT = " + std::to_string(h.width * h.height));
  bool has_x = false, has_y = false, has_z = false;
  for (const PcdField& f : h.fields) {
    has_x |= f.name == "x";
    has_y |= f.name == "y";
    has_z |= f.name == "z";
  }
  if (!has_x || !has_y || !has_z) throw FileError(name, where, "fields lack x, y or z");
  return h;
}

// PCL's header reader does not stop at DATA: it goes on reading lines as header lines (keywords
// matched by prefix, '#' comments and empty lines skipped), so a keyword line after DATA would
// silently redefine the cloud (or its size) for PCL. Its lines are split and trimmed otherwise
// than here (a fuzzed body of '#' lines, carriage returns and vertical tabs followed by a second
// header made PCL ask for 10^14 bytes), so every line of the body is checked, not only the first.
void check_nothing_after_data(std::string_view bytes, const PcdHeader& h, const std::string& name) {
  static constexpr std::string_view kKeywords[] = {"VERSION",   "FIELDS", "COLUMNS", "SIZE",
                                                   "TYPE",      "COUNT",  "WIDTH",   "HEIGHT",
                                                   "VIEWPOINT", "POINTS", "DATA"};
  std::size_t pos = h.data_offset;
  std::uint64_t line_no = h.data_line;
  while (pos < bytes.size()) {
    const std::size_t start = pos;
    const std::string_view line = next_line(bytes, pos);
    ++line_no;
    std::size_t i = 0;
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' ||
                               line[i] == '\v' || line[i] == '\f'))
      ++i;
    const std::string_view rest = line.substr(i);
    if (rest.empty() || rest[0] == '#') continue;
    for (std::string_view k : kKeywords)
      if (rest.starts_with(k))
        throw FileError(name, h.data == "ascii" ? at_line(line_no) : at_byte(start),
                        "header keyword " + std::string(k) +
                            " after DATA, expected the body (PCL would read it as header)");
  }
}

void check_body(std::string_view bytes, const PcdHeader& h, const std::string& name) {
  check_nothing_after_data(bytes, h, name);
  const std::size_t remaining = bytes.size() - h.data_offset;
  const std::uint64_t need = h.points * h.point_size();
  if (h.data == "binary") {
    if (need > remaining)
      throw FileError(name, at_byte(h.data_offset + remaining),
                      "binary body ends early: " + std::to_string(remaining) + " bytes for " +
                          std::to_string(h.points) + " points of " +
                          std::to_string(h.point_size()) + " bytes, expected " +
                          std::to_string(need));
  } else if (h.data == "binary_compressed") {
    if (remaining < 8)
      throw FileError(name, at_byte(bytes.size()),
                      "binary_compressed body ends before its two size words");
    std::uint32_t sizes[2];
    std::memcpy(sizes, bytes.data() + h.data_offset, 8);
    if (sizes[0] > remaining - 8)
      throw FileError(name, at_byte(h.data_offset),
                      "compressed size " + std::to_string(sizes[0]) + " exceeds the " +
                          std::to_string(remaining - 8) + " bytes left in the file");
    if (sizes[1] != need)
      throw FileError(name, at_byte(h.data_offset + 4),
                      "uncompressed size " + std::to_string(sizes[1]) + ", expected " +
                          std::to_string(need) + " for " + std::to_string(h.points) + " points");
    if (need > 0 && sizes[0] == 0)
      throw FileError(name, at_byte(h.data_offset), "compressed size is 0 for a non-empty cloud");
  } else {  // ascii: every point one line of exactly values_per_point numbers
    std::size_t pos = h.data_offset;
    std::uint64_t line_no = h.data_line;
    std::uint64_t rows = 0;
    const std::size_t expected = h.values_per_point();
    while (pos < bytes.size()) {
      const std::string_view line = next_line(bytes, pos);
      ++line_no;
      const auto tok = split_tokens(line);
      if (tok.empty()) continue;
      if (rows == h.points)
        throw FileError(name, at_line(line_no),
                        "trailing data after the " + std::to_string(h.points) + " points");
      if (tok.size() != expected)
        throw FileError(
            name, at_line(line_no),
            std::to_string(tok.size()) + " values, expected " + std::to_string(expected));
      for (std::string_view t : tok) {
        double v = 0;
        if (!parse_double(t, v))
          throw FileError(name, at_line(line_no), "'" + std::string(t) + "' is not a number");
      }
      ++rows;
    }
    if (rows < h.points)
      throw FileError(name, at_line(line_no),
                      "file ends after " + std::to_string(rows) + " of " +
                          std::to_string(h.points) + " points");
  }
}

using pcl_module::FieldType;

std::size_t field_size(FieldType t) {
  switch (t) {
    case FieldType::kInt8:
    case FieldType::kUInt8:
      return 1;
    case FieldType::kInt16:
    case FieldType::kUInt16:
      return 2;
    case FieldType::kInt32:
    case FieldType::kUInt32:
    case FieldType::kFloat32:
      return 4;
    case FieldType::kFloat64:
    case FieldType::kInt64:
    case FieldType::kUInt64:
      return 8;
  }
  return 0;
}

// Reads element `element` of field `f` of the point at `row_offset` as double.
double field_value(const pcl_module::PcdCloud& blob, const pcl_module::PcdField& f,
                   std::size_t row_offset, std::size_t element) {
  const std::uint8_t* p = blob.data.data() + row_offset + f.offset;
  auto get = [&](auto t) {
    decltype(t) v;
    std::memcpy(&v, p + element * sizeof(v), sizeof(v));
    return static_cast<double>(v);
  };
  switch (f.type) {
    case FieldType::kInt8:
      return get(std::int8_t{});
    case FieldType::kUInt8:
      return get(std::uint8_t{});
    case FieldType::kInt16:
      return get(std::int16_t{});
    case FieldType::kUInt16:
      return get(std::uint16_t{});
    case FieldType::kInt32:
      return get(std::int32_t{});
    case FieldType::kUInt32:
      return get(std::uint32_t{});
    case FieldType::kInt64:
      return get(std::int64_t{});
    case FieldType::kUInt64:
      return get(std::uint64_t{});
    case FieldType::kFloat64:
      return get(double{});
    case FieldType::kFloat32:
      break;
  }
  return get(float{});
}

ScalarType scalar_type(FieldType type) {
  switch (type) {
    case FieldType::kInt8:
      return ScalarType::kInt8;
    case FieldType::kUInt8:
      return ScalarType::kUInt8;
    case FieldType::kInt16:
      return ScalarType::kInt16;
    case FieldType::kUInt16:
      return ScalarType::kUInt16;
    case FieldType::kInt32:
      return ScalarType::kInt32;
    case FieldType::kUInt32:
      return ScalarType::kUInt32;
    case FieldType::kFloat64:
    case FieldType::kInt64:
    case FieldType::kUInt64:
      return ScalarType::kFloat64;
    case FieldType::kFloat32:
      break;
  }
  return ScalarType::kFloat32;
}

}  // namespace

void check_pcd(std::string_view bytes, std::string_view name, const ReadOptions& options) {
  const std::string n(name);
  check_body(bytes, parse_header(bytes, n, options), n);
}

PointCloud read_pcd(const std::filesystem::path& path, const ReadOptions& options,
                    SourceInfo* info) {
  const std::string name = path.string();
  const FileBytes file(path);
  const std::string_view bytes = file.view();
  const PcdHeader header = parse_header(bytes, name, options);
  check_body(bytes, header, name);

  const pcl_module::Api& pcl = pcl_module::api("reading a PCD file");
  pcl_module::PcdCloud blob;
  if (const std::string e = pcl.read_pcd(name, blob); !e.empty()) throw FileError(name, "", e);
  const std::size_t n_in = std::size_t{blob.width} * blob.height;
  // PCL's own reading of the header must agree with ours before its buffer is indexed.
  auto unexpected = [&](const std::string& what) {
    return FileError(name, "", "PCL's PCD reader returned " + what + "; the header is ambiguous");
  };
  if (n_in != header.points || blob.fields.size() != header.fields.size())
    throw unexpected("a cloud of another size or field count");
  if (blob.point_step != header.point_size() ||
      std::uint64_t{blob.row_step} * blob.height < n_in * std::uint64_t{blob.point_step} ||
      (n_in > 0 && blob.data.size() < std::size_t{blob.row_step} * (blob.height - 1) +
                                          std::size_t{blob.point_step} * blob.width))
    throw unexpected("a buffer that does not match its layout");
  for (const pcl_module::PcdField& f : blob.fields) {
    const std::size_t size = field_size(f.type);
    if (size == 0 || f.offset + size * std::max<std::size_t>(f.count, 1) > blob.point_step)
      throw unexpected("field '" + f.name + "' outside its point");
  }

  // Map fields to the cloud's parts.
  const pcl_module::PcdField *fx = nullptr, *fy = nullptr, *fz = nullptr;
  const pcl_module::PcdField *fnx = nullptr, *fny = nullptr, *fnz = nullptr, *frgb = nullptr;
  std::vector<std::pair<const pcl_module::PcdField*, std::size_t>> extra;  // field, element
  PointCloud cloud;
  for (const pcl_module::PcdField& f : blob.fields) {
    if (f.name == "x")
      fx = &f;
    else if (f.name == "y")
      fy = &f;
    else if (f.name == "z")
      fz = &f;
    else if (f.name == "normal_x")
      fnx = &f;
    else if (f.name == "normal_y")
      fny = &f;
    else if (f.name == "normal_z")
      fnz = &f;
    else if ((f.name == "rgb" || f.name == "rgba") && f.count == 1)
      frgb = &f;
    else if (f.name == "_" || f.name.empty())
      continue;  // padding
    else {
      for (std::size_t e = 0; e < f.count; ++e) {
        extra.emplace_back(&f, e);
        Channel c;
        c.name = f.count == 1 ? f.name : f.name + "_" + std::to_string(e);
        c.type = scalar_type(f.type);
        cloud.channels.push_back(std::move(c));
      }
    }
  }
  if (!fx || !fy || !fz) throw FileError(name, "", "fields lack x, y or z");
  const bool has_normals = fnx && fny && fnz;
  cloud.position_type = scalar_type(fx->type);
  if (has_normals) cloud.normal_type = ScalarType::kFloat32;
  Channel *red = nullptr, *green = nullptr, *blue = nullptr, *alpha = nullptr;
  if (frgb) {
    const std::size_t base = cloud.channels.size();
    for (const char* c : {"red", "green", "blue"})
      cloud.channels.push_back({c, ScalarType::kUInt8, {}});
    if (frgb->name == "rgba") cloud.channels.push_back({"alpha", ScalarType::kUInt8, {}});
    red = &cloud.channels[base];
    green = &cloud.channels[base + 1];
    blue = &cloud.channels[base + 2];
    if (frgb->name == "rgba") alpha = &cloud.channels[base + 3];
  }
  const bool organized = blob.height > 1;
  if (organized) {
    cloud.grid.width = blob.width;
    cloud.grid.height = blob.height;
    cloud.grid.cell_point.assign(n_in, -1);
  }
  cloud.positions.reserve(n_in);
  for (std::size_t i = 0; i < n_in; ++i) {
    const std::size_t row = (i / blob.width) * blob.row_step + (i % blob.width) * blob.point_step;
    const glm::dvec3 p(field_value(blob, *fx, row, 0), field_value(blob, *fy, row, 0),
                       field_value(blob, *fz, row, 0));
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      if (options.reject_nonfinite && !organized)
        throw FileError(name, "point " + std::to_string(i), "non-finite coordinate");
      ++cloud.nonfinite_dropped;
      continue;
    }
    if (organized) cloud.grid.cell_point[i] = static_cast<std::int32_t>(cloud.positions.size());
    cloud.positions.push_back(p);
    if (has_normals)
      cloud.normals.emplace_back(field_value(blob, *fnx, row, 0), field_value(blob, *fny, row, 0),
                                 field_value(blob, *fnz, row, 0));
    for (std::size_t c = 0; c < extra.size(); ++c)
      cloud.channels[c].values.push_back(field_value(blob, *extra[c].first, row, extra[c].second));
    if (frgb) {
      std::uint32_t packed;
      std::memcpy(&packed, blob.data.data() + row + frgb->offset, 4);
      red->values.push_back((packed >> 16) & 0xff);
      green->values.push_back((packed >> 8) & 0xff);
      blue->values.push_back(packed & 0xff);
      if (alpha) alpha->values.push_back((packed >> 24) & 0xff);
    }
  }
  Scan scan;
  scan.source = name;
  // PCL writes VIEWPOINT 0 0 0 1 0 0 0 into every file whose cloud has no pose, so in an
  // unorganized cloud (a merged or resampled model, such as PCL's bun0.pcd, seen from all
  // sides) it says nothing: orienting towards the origin turned 391 of bun0.pcd's 397 normals
  // inward. An organized cloud is a camera's frame, whose points are in the camera's
  // coordinates, so there the default is the camera.
  if (organized || header.viewpoint != kDefaultViewpoint) {
    scan.sensor.kind = Sensor::Kind::kPoint;
    scan.sensor.origin = glm::dvec3(blob.origin[0], blob.origin[1], blob.origin[2]);
    scan.sensor.orientation = glm::dquat(blob.orientation[0], blob.orientation[1],
                                         blob.orientation[2], blob.orientation[3]);
  }
  scan.point_count = cloud.positions.size();
  cloud.scans.push_back(std::move(scan));
  cloud.check_consistent();
  if (info) {
    info->format = "pcd";
    info->encoding = header.data;
    info->points_in_file = n_in;
  }
  return cloud;
}

}  // namespace speclink
