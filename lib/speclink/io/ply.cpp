// The PLY reader: the header from ply_header.cpp, then one body reader templated over a byte
// source (AsciiSource or BinarySource<byte order>). The writer is ply_write.cpp.
#include "speclink/io/ply.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"
#include "speclink/io/ply_header.h"

namespace speclink {

namespace {

using ply_detail::byteswapped;
using ply_detail::is_blank;
using ply_detail::is_integer;
using ply_detail::parse_header;
using ply_detail::PlyElement;
using ply_detail::PlyHeader;
using ply_detail::PlyProperty;
using ply_detail::quote_token;
using ply_detail::values_text;

// ---------------------------------------------------------------------------------------
// Byte sources. Both offer the same operations, so that BodyReader is written once:
//   begin_element(e)      binary: check that the element's rows can fit in what is left
//   rows_that_fit(e)      a bound on the rows that can be read (for allocations)
//   begin_row(e, row)     start a row (ascii: the next non-blank line)
//   end_row()             ascii: no values may be left on the line
//   read(p, type)         the next value, as a double holding exactly the stored value
//   read_f32x3, read_f64x3  three consecutive float (double) values: the fast path
//   read_count(p)         a list count, checked against what is left
//   skip_items(p, n)      skip n list items
//   skip_rows(e)          skip the whole element at once if possible
//   finish()              nothing but whitespace may follow the last element
//   pos(), where(pos), row_where()  positions for messages

template <std::endian kOrder>
class BinarySource {
 public:
  BinarySource(std::string_view body, std::uint64_t body_offset, const std::string& file)
      : begin_(body.data()),
        cur_(body.data()),
        end_(body.data() + body.size()),
        body_offset_(body_offset),
        file_(file) {}

  void begin_element(const PlyElement& e) {
    element_ = &e;
    const std::size_t left = remaining();
    if (e.min_row_bytes != 0 && e.count > left / e.min_row_bytes) {
      fail(pos(), "unexpected end of file: element " + quote_token(e.name) + " (header line " +
                      std::to_string(e.line) + ") announces " + std::to_string(e.count) +
                      " rows of " + (e.has_list ? "at least " : "") +
                      std::to_string(e.min_row_bytes) + " bytes, only " + std::to_string(left) +
                      " bytes follow");
    }
  }
  std::uint64_t rows_that_fit(const PlyElement& e) const { return e.count; }  // checked above

  void begin_row(const PlyElement&, std::uint64_t row) {
    row_ = row;
    row_start_ = cur_;
  }
  void end_row() {}

  double read(const PlyProperty&, ScalarType type) {
    switch (type) {
      case ScalarType::kInt8:
        return take<std::int8_t>();
      case ScalarType::kUInt8:
        return take<std::uint8_t>();
      case ScalarType::kInt16:
        return take<std::int16_t>();
      case ScalarType::kUInt16:
        return take<std::uint16_t>();
      case ScalarType::kInt32:
        return take<std::int32_t>();
      case ScalarType::kUInt32:
        return take<std::uint32_t>();
      case ScalarType::kFloat32:
        return take<float>();
      case ScalarType::kFloat64:
        return take<double>();
    }
    return 0.0;
  }
  void read_f32x3(const PlyProperty&, float* out) { take3(out); }
  void read_f64x3(const PlyProperty&, double* out) { take3(out); }

  std::uint64_t read_count(const PlyProperty& p) {
    const std::uint64_t at = pos();
    const double n = read(p, p.count_type);
    if (n < 0) {
      fail(at, "negative list count " + std::to_string(static_cast<std::int64_t>(n)) +
                   " for property " + quote_token(p.name));
    }
    const std::uint64_t count = static_cast<std::uint64_t>(n);
    const std::size_t item = byte_size(p.type);
    if (count > remaining() / item) {
      fail(at, "unexpected end of file: list " + quote_token(p.name) + " announces " +
                   std::to_string(count) + " items of " + std::to_string(item) + " bytes, only " +
                   std::to_string(remaining()) + " bytes follow");
    }
    return count;
  }
  void skip_items(const PlyProperty& p, std::uint64_t n) { cur_ += n * byte_size(p.type); }

  bool skip_rows(const PlyElement& e) {
    if (e.has_list) return false;
    cur_ += e.count * e.min_row_bytes;  // begin_element checked that it fits
    return true;
  }

  void finish() {
    for (const char* p = cur_; p < end_; ++p) {
      if (!is_blank(*p) && *p != '\n') {
        fail(pos(),
             "trailing data: " + std::to_string(remaining()) + " bytes after the last element");
      }
    }
  }

  std::uint64_t pos() const { return body_offset_ + static_cast<std::uint64_t>(cur_ - begin_); }
  std::string where(std::uint64_t at) const { return at_byte(at); }
  std::string row_where() const {
    return at_byte(body_offset_ + static_cast<std::uint64_t>(row_start_ - begin_));
  }

 private:
  static constexpr bool kSwap = kOrder != std::endian::native;

  std::size_t remaining() const { return static_cast<std::size_t>(end_ - cur_); }

  void need(std::size_t bytes) {
    if (remaining() < bytes) {
      fail(pos(), "unexpected end of file in element " + quote_token(element_->name) + " row " +
                      std::to_string(row_) + " (of " + std::to_string(element_->count) + ")");
    }
  }
  template <class T>
  T take() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, cur_, sizeof v);
    cur_ += sizeof v;
    if constexpr (kSwap) v = byteswapped(v);
    return v;
  }
  template <class T>
  void take3(T* out) {
    need(3 * sizeof(T));
    std::memcpy(out, cur_, 3 * sizeof(T));
    cur_ += 3 * sizeof(T);
    if constexpr (kSwap)
      for (int i = 0; i < 3; ++i) out[i] = byteswapped(out[i]);
  }
  [[noreturn]] void fail(std::uint64_t at, const std::string& message) const {
    throw FileError(file_, at_byte(at), message);
  }

  const char* begin_;
  const char* cur_;
  const char* end_;
  const char* row_start_ = nullptr;
  std::uint64_t body_offset_;
  std::uint64_t row_ = 0;
  const PlyElement* element_ = nullptr;
  const std::string& file_;
};

// Rows are lines; values are parsed straight from the body with std::from_chars, and a '\n'
// ends the row (no separate pass to find line ends).
class AsciiSource {
 public:
  AsciiSource(std::string_view body, std::uint64_t line_before_body, const std::string& file)
      : cur_(body.data()),
        end_(body.data() + body.size()),
        line_(line_before_body + 1),
        file_(file) {}

  // Rows are checked line by line (for the best message), so nothing to check up front.
  void begin_element(const PlyElement&) {}
  // A row of k values takes at least 2k bytes ("0 0 0\n"; the last may lack its '\n'), so
  // no more rows than this can be read: allocations stay proportional to the file size.
  std::uint64_t rows_that_fit(const PlyElement& e) const {
    const std::uint64_t values = std::max<std::uint64_t>(e.properties.size(), 1);
    const std::uint64_t left = static_cast<std::uint64_t>(end_ - cur_);
    return std::min(e.count, (left + 1) / (2 * values));
  }

  void begin_row(const PlyElement& e, std::uint64_t row) {
    element_ = &e;
    values_ = 0;
    for (;;) {  // blank lines are skipped
      skip_spaces();
      if (cur_ == end_) {
        throw FileError(file_, at_line(line_),
                        "unexpected end of file: element " + quote_token(e.name) + " has " +
                            std::to_string(e.count) + " rows in the header, found " +
                            std::to_string(row));
      }
      if (*cur_ != '\n') break;
      ++cur_;
      ++line_;
    }
    row_line_ = line_;
  }

  void end_row() {
    skip_spaces();
    if (at_line_end()) {
      if (cur_ != end_) ++cur_, ++line_;
      return;
    }
    const std::uint64_t found = values_ + count_values();
    fail(element_->has_list
             ? values_text(found) + " on the line, the row uses " + std::to_string(values_)
             : "expected " + values_text(values_) + ", found " + std::to_string(found));
  }

  double read(const PlyProperty& p, ScalarType type) {
    skip_spaces();
    if (at_line_end()) {
      fail(element_->has_list ? "line ends before property " + quote_token(p.name) + " (after " +
                                    values_text(values_) + ")"
                              : "expected " + values_text(element_->properties.size()) +
                                    ", found " + std::to_string(values_));
    }
    ++values_;
    token_ = cur_;
    const char* begin = cur_;
    if (*begin == '+' && begin + 1 < end_ && begin[1] != '-') ++begin;
    switch (type) {
      case ScalarType::kFloat32: {
        float f;
        const auto [ptr, ec] = std::from_chars(begin, end_, f);
        if (ec == std::errc() && at_token_end(ptr)) {
          cur_ = ptr;
          return f;
        }
        if (ec == std::errc::result_out_of_range) {
          return static_cast<float>(parse_double(p, begin, type));  // to inf, or 0
        }
        fail_token(p, type);
      }
      case ScalarType::kFloat64:
        return parse_double(p, begin);
      default: {
        std::int64_t i;
        const auto [ptr, ec] = std::from_chars(begin, end_, i);
        double v;
        if (ec == std::errc() && at_token_end(ptr)) {
          cur_ = ptr;
          v = static_cast<double>(i);
        } else {
          v = parse_double(p, begin, type);  // e.g. "255.0"
          if (v != std::floor(v)) fail_token(p, type);
        }
        if (!in_range(v, type)) fail_token(p, type);
        return v;
      }
    }
  }
  // `first` is the first of three consecutive properties.
  void read_f32x3(const PlyProperty& first, float* out) {
    for (int i = 0; i < 3; ++i)
      out[i] = static_cast<float>(read((&first)[i], ScalarType::kFloat32));
  }
  void read_f64x3(const PlyProperty& first, double* out) {
    for (int i = 0; i < 3; ++i) out[i] = read((&first)[i], ScalarType::kFloat64);
  }

  std::uint64_t read_count(const PlyProperty& p) {
    const double n = read(p, p.count_type);
    if (n < 0) {
      fail("negative list count " + std::to_string(static_cast<std::int64_t>(n)) +
           " for property " + quote_token(p.name));
    }
    const std::uint64_t count = static_cast<std::uint64_t>(n);
    const std::uint64_t left = count_values(count);  // linear: at most the items read next
    if (count > left) {
      fail("list " + quote_token(p.name) + " announces " + std::to_string(count) +
           " items, the line has " + std::to_string(left) + " more");
    }
    return count;
  }
  void skip_items(const PlyProperty& p, std::uint64_t n) {
    for (std::uint64_t i = 0; i < n; ++i) read(p, p.type);
  }
  bool skip_rows(const PlyElement&) { return false; }  // every line is checked

  void finish() {
    for (; cur_ < end_; ++cur_) {
      if (*cur_ == '\n') {
        ++line_;
      } else if (!is_blank(*cur_)) {
        fail("trailing data after the last element");
      }
    }
  }

  std::uint64_t pos() const { return line_; }
  std::string where(std::uint64_t at) const { return at_line(at); }
  std::string row_where() const { return at_line(row_line_); }

 private:
  void skip_spaces() {
    while (cur_ < end_ && is_blank(*cur_)) ++cur_;
  }
  bool at_line_end() const { return cur_ == end_ || *cur_ == '\n'; }
  bool at_token_end(const char* p) const { return p == end_ || *p == '\n' || is_blank(*p); }
  // Values left on the line after the cursor, counted up to `limit`.
  std::uint64_t count_values(
      std::uint64_t limit = std::numeric_limits<std::uint64_t>::max()) const {
    std::uint64_t n = 0;
    const char* p = cur_;
    for (;;) {
      while (p < end_ && is_blank(*p)) ++p;
      if (p == end_ || *p == '\n' || n == limit) return n;
      ++n;
      while (!at_token_end(p)) ++p;
    }
  }
  double parse_double(const PlyProperty& p, const char* begin,
                      ScalarType type = ScalarType::kFloat64) {
    double d;
    const auto [ptr, ec] = std::from_chars(begin, end_, d);
    if (ec != std::errc() || !at_token_end(ptr)) fail_token(p, type);
    cur_ = ptr;
    return d;
  }
  static bool in_range(double v, ScalarType type) {
    switch (type) {
      case ScalarType::kInt8:
        return v >= -128 && v <= 127;
      case ScalarType::kUInt8:
        return v >= 0 && v <= 255;
      case ScalarType::kInt16:
        return v >= -32768 && v <= 32767;
      case ScalarType::kUInt16:
        return v >= 0 && v <= 65535;
      case ScalarType::kInt32:
        return v >= -2147483648.0 && v <= 2147483647.0;
      case ScalarType::kUInt32:
        return v >= 0 && v <= 4294967295.0;
      default:
        return true;
    }
  }
  [[noreturn]] void fail_token(const PlyProperty& p, ScalarType type) {
    const char* token_end = token_;
    while (!at_token_end(token_end)) ++token_end;
    const std::string_view token(token_, static_cast<std::size_t>(token_end - token_));
    fail("property " + quote_token(p.name) + ": expected " +
         (is_integer(type) ? "an integer of type " : "a number of type ") +
         std::string(to_string(type)) + ", found " + quote_token(token));
  }
  [[noreturn]] void fail(const std::string& message) const {
    throw FileError(file_, at_line(line_), message);
  }

  const char* cur_;
  const char* end_;
  const char* token_ = nullptr;  // start of the value being read
  std::uint64_t line_;           // number of the line at cur_
  std::uint64_t row_line_ = 0;   // number of the current row's line
  std::uint64_t values_ = 0;     // values read from the current row
  const PlyElement* element_ = nullptr;
  const std::string& file_;
};

// ---------------------------------------------------------------------------------------
// Body

// What to do with one vertex property (or three consecutive ones) in a row.
struct VertexOp {
  enum Kind : std::uint8_t {
    kPositionF32x3,
    kPositionF64x3,
    kNormalF32x3,
    kX,
    kY,
    kZ,
    kNx,
    kNy,
    kNz,
    kChannel,
    kSkipList
  };
  Kind kind;
  const PlyProperty* property;
  std::size_t channel = 0;
};

template <class Source>
class BodyReader {
 public:
  BodyReader(Source& source, const PlyHeader& header, const ReadOptions& options,
             const std::string& file, PointCloud& cloud, std::vector<glm::uvec3>* triangles)
      : src_(source),
        header_(header),
        options_(options),
        file_(file),
        cloud_(cloud),
        triangles_(triangles) {
    for (const PlyElement& e : header.elements)
      if (e.name == "vertex") vertex_count_ = e.count;  // faces may precede the vertices
  }

  void run() {
    for (const PlyElement& e : header_.elements) {
      if (e.properties.empty()) continue;  // rows without values take no room
      src_.begin_element(e);
      if (e.name == "vertex") {
        read_vertices(e);
      } else if (e.name == "face" && triangles_ && face_list(e)) {
        read_faces(e, *face_list(e));
      } else if (e.name == "range_grid" && grid_list(e)) {
        read_grid(e, *grid_list(e));
      } else {
        skip(e);
      }
    }
    src_.finish();
    if (!dropped_.empty()) reindex();
  }

 private:
  static const PlyProperty* face_list(const PlyElement& e) {
    for (const char* name : {"vertex_indices", "vertex_index"}) {
      const PlyProperty* p = e.find(name);
      if (p && p->is_list) return p;
    }
    return nullptr;
  }
  const PlyProperty* grid_list(const PlyElement& e) const {
    if (!header_.num_cols || !header_.num_rows) return nullptr;
    const PlyProperty* p = e.find("vertex_indices");
    return p && p->is_list ? p : nullptr;
  }

  void skip_property(const PlyProperty& p) {
    if (p.is_list) {
      src_.skip_items(p, src_.read_count(p));
    } else {
      src_.read(p, p.type);
    }
  }

  void skip(const PlyElement& e) {
    if (src_.skip_rows(e)) return;
    for (std::uint64_t row = 0; row < e.count; ++row) {
      src_.begin_row(e, row);
      for (const PlyProperty& p : e.properties) skip_property(p);
      src_.end_row();
    }
  }

  std::vector<VertexOp> plan_vertex(const PlyElement& e) {
    auto index = [&](std::string_view name) -> int {
      for (std::size_t i = 0; i < e.properties.size(); ++i)
        if (!e.properties[i].is_list && e.properties[i].name == name) return static_cast<int>(i);
      return -1;
    };
    const int x = index("x"), nx = index("nx");
    const bool normals = nx >= 0 && index("ny") >= 0 && index("nz") >= 0;
    cloud_.position_type = e.properties[static_cast<std::size_t>(x)].type;
    // Three consecutive properties named a b c, all of `type`.
    auto triple = [&](int first, const char* b, const char* c, ScalarType type) {
      return first >= 0 && index(b) == first + 1 && index(c) == first + 2 &&
             e.properties[static_cast<std::size_t>(first)].type == type &&
             e.properties[static_cast<std::size_t>(first) + 1].type == type &&
             e.properties[static_cast<std::size_t>(first) + 2].type == type;
    };
    const bool xyz32 = triple(x, "y", "z", ScalarType::kFloat32);
    const bool xyz64 = triple(x, "y", "z", ScalarType::kFloat64);
    const bool n32 = normals && triple(nx, "ny", "nz", ScalarType::kFloat32);

    std::vector<VertexOp> ops;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const PlyProperty& p = e.properties[i];
      const int at = static_cast<int>(i);
      if (p.is_list) {
        ops.push_back({VertexOp::kSkipList, &p});
      } else if ((xyz32 || xyz64) && at == x) {
        ops.push_back({xyz32 ? VertexOp::kPositionF32x3 : VertexOp::kPositionF64x3, &p});
        i += 2;
      } else if (n32 && at == nx) {
        ops.push_back({VertexOp::kNormalF32x3, &p});
        i += 2;
      } else if (p.name == "x" || p.name == "y" || p.name == "z") {
        ops.push_back({static_cast<VertexOp::Kind>(VertexOp::kX + (p.name[0] - 'x')), &p});
      } else if (normals && (p.name == "nx" || p.name == "ny" || p.name == "nz")) {
        ops.push_back({static_cast<VertexOp::Kind>(VertexOp::kNx + (p.name[1] - 'x')), &p});
      } else {
        ops.push_back({VertexOp::kChannel, &p, cloud_.channels.size()});
        cloud_.channels.push_back(Channel{p.name, p.type, {}});
      }
    }
    if (normals) cloud_.normal_type = e.properties[static_cast<std::size_t>(nx)].type;
    has_normals_ = normals;
    const std::uint64_t rows = src_.rows_that_fit(e);
    cloud_.positions.reserve(rows);
    if (normals) cloud_.normals.reserve(rows);
    for (Channel& c : cloud_.channels) c.values.reserve(rows);
    return ops;
  }

  void read_vertices(const PlyElement& e) {
    const std::vector<VertexOp> ops = plan_vertex(e);
    const bool normals = has_normals_;
    std::vector<double> values(cloud_.channels.size());  // the row's channel values
    for (std::uint64_t row = 0; row < e.count; ++row) {
      src_.begin_row(e, row);
      double p[3] = {0, 0, 0};
      float n[3] = {0, 0, 0};
      for (const VertexOp& op : ops) {
        const PlyProperty& prop = *op.property;
        switch (op.kind) {
          case VertexOp::kPositionF32x3: {
            float f[3];
            src_.read_f32x3(prop, f);
            p[0] = f[0], p[1] = f[1], p[2] = f[2];
            break;
          }
          case VertexOp::kPositionF64x3:
            src_.read_f64x3(prop, p);
            break;
          case VertexOp::kNormalF32x3:
            src_.read_f32x3(prop, n);
            break;
          case VertexOp::kX:
          case VertexOp::kY:
          case VertexOp::kZ:
            p[op.kind - VertexOp::kX] = src_.read(prop, prop.type);
            break;
          case VertexOp::kNx:
          case VertexOp::kNy:
          case VertexOp::kNz:
            n[op.kind - VertexOp::kNx] = static_cast<float>(src_.read(prop, prop.type));
            break;
          case VertexOp::kChannel:
            values[op.channel] = src_.read(prop, prop.type);
            break;
          case VertexOp::kSkipList:
            src_.skip_items(prop, src_.read_count(prop));
            break;
        }
      }
      src_.end_row();
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
        if (options_.reject_nonfinite) {
          throw FileError(file_, src_.row_where(),
                          "non-finite coordinate in vertex " + std::to_string(row) +
                              "; non-finite coordinates are rejected (strict reading)");
        }
        dropped_.push_back(row);
        continue;
      }
      cloud_.positions.emplace_back(p[0], p[1], p[2]);
      if (normals) cloud_.normals.emplace_back(n[0], n[1], n[2]);
      for (std::size_t c = 0; c < values.size(); ++c)
        cloud_.channels[c].values.push_back(values[c]);
    }
    cloud_.nonfinite_dropped = dropped_.size();
  }

  // Reads a vertex index from a list of `p`; `what` names the list in messages.
  std::uint32_t read_index(const PlyProperty& p, const char* what) {
    const std::uint64_t at = src_.pos();
    const double v = src_.read(p, p.type);
    if (!(v >= 0 && v < static_cast<double>(vertex_count_)) || v != std::floor(v)) {
      throw FileError(file_, src_.where(at),
                      std::string(what) + " vertex index " + format_number(v) +
                          " out of range (the file has " + std::to_string(vertex_count_) +
                          " vertices)");
    }
    return static_cast<std::uint32_t>(v);
  }
  static std::string format_number(double v) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
  }

  void read_faces(const PlyElement& e, const PlyProperty& list) {
    if (vertex_count_ > std::numeric_limits<std::uint32_t>::max())
      throw FileError(file_, at_line(e.line), "too many vertices for 32-bit triangle indices");
    triangles_->clear();
    std::vector<std::uint32_t> polygon;
    for (std::uint64_t row = 0; row < e.count; ++row) {
      src_.begin_row(e, row);
      for (const PlyProperty& p : e.properties) {
        if (&p != &list) {
          skip_property(p);
          continue;
        }
        const std::uint64_t n = src_.read_count(p);
        polygon.clear();
        for (std::uint64_t i = 0; i < n; ++i) polygon.push_back(read_index(p, "face"));
        for (std::size_t i = 1; i + 1 < polygon.size(); ++i)
          triangles_->emplace_back(polygon[0], polygon[i], polygon[i + 1]);
      }
      src_.end_row();
    }
  }

  void read_grid(const PlyElement& e, const PlyProperty& list) {
    const std::uint64_t cols = *header_.num_cols, rows = *header_.num_rows;
    constexpr std::uint64_t kMax = std::numeric_limits<std::uint32_t>::max();
    if (cols > kMax || rows > kMax || cols * rows != e.count) {
      throw FileError(file_, at_line(e.line),
                      "range_grid has " + std::to_string(e.count) +
                          " cells, expected obj_info num_cols x num_rows = " +
                          std::to_string(cols) + " x " + std::to_string(rows));
    }
    if (vertex_count_ > static_cast<std::uint64_t>(std::numeric_limits<std::int32_t>::max()))
      throw FileError(file_, at_line(e.line), "too many vertices for a range_grid");
    Grid& grid = cloud_.grid;
    grid.width = static_cast<std::uint32_t>(cols);
    grid.height = static_cast<std::uint32_t>(rows);
    grid.cell_point.reserve(src_.rows_that_fit(e));
    for (std::uint64_t row = 0; row < e.count; ++row) {
      src_.begin_row(e, row);
      std::int32_t cell = -1;
      for (const PlyProperty& p : e.properties) {
        if (&p != &list) {
          skip_property(p);
          continue;
        }
        const std::uint64_t at = src_.pos();
        const std::uint64_t n = src_.read_count(p);
        if (n > 1) {
          throw FileError(
              file_, src_.where(at),
              "range_grid cell with " + std::to_string(n) + " vertex indices (expected 0 or 1)");
        }
        if (n == 1) cell = static_cast<std::int32_t>(read_index(p, "range_grid"));
      }
      src_.end_row();
      grid.cell_point.push_back(cell);
    }
  }

  // The index of file vertex `i` once the dropped ones are left out, or -1.
  std::int64_t new_index(std::uint64_t i) const {
    const auto it = std::lower_bound(dropped_.begin(), dropped_.end(), i);
    if (it != dropped_.end() && *it == i) return -1;
    return static_cast<std::int64_t>(i) - (it - dropped_.begin());
  }

  void reindex() {
    for (std::int32_t& cell : cloud_.grid.cell_point)
      if (cell >= 0) cell = static_cast<std::int32_t>(new_index(static_cast<std::uint64_t>(cell)));
    if (!triangles_) return;
    std::size_t kept = 0;
    for (const glm::uvec3& t : *triangles_) {
      const std::int64_t a = new_index(t.x), b = new_index(t.y), c = new_index(t.z);
      if (a < 0 || b < 0 || c < 0) continue;
      (*triangles_)[kept++] = glm::uvec3(a, b, c);
    }
    triangles_->resize(kept);
  }

  Source& src_;
  const PlyHeader& header_;
  const ReadOptions& options_;
  const std::string& file_;
  PointCloud& cloud_;
  std::vector<glm::uvec3>* triangles_;
  std::uint64_t vertex_count_ = 0;
  bool has_normals_ = false;
  std::vector<std::uint64_t> dropped_;  // file indices of non-finite vertices, ascending
};

// Checks what the body reader relies on, before anything is allocated.
void check_header(const PlyHeader& header, const ReadOptions& options, const std::string& file) {
  const PlyElement* vertex = nullptr;
  for (const PlyElement& e : header.elements)
    if (e.name == "vertex") vertex = &e;
  if (!vertex) throw FileError(file, at_line(header.end_header_line), "no vertex element");
  for (const char* axis : {"x", "y", "z"}) {
    const PlyProperty* p = vertex->find(axis);
    if (!p) {
      throw FileError(file, at_line(vertex->line),
                      std::string("element vertex has no property ") + axis);
    }
    if (p->is_list) {
      throw FileError(file, at_line(vertex->line),
                      std::string("vertex property ") + axis + " is a list, expected a scalar");
    }
  }
  if (vertex->count > options.max_points) {
    throw FileError(file, at_line(vertex->line),
                    "element vertex announces " + std::to_string(vertex->count) +
                        " points, more than the " + grouped(options.max_points) +
                        " points speclink reads");
  }
}

PointCloud read_ply_bytes(std::string_view bytes, const std::string& file,
                          const ReadOptions& options, SourceInfo* info,
                          std::vector<glm::uvec3>* triangles) {
  const PlyHeader header = parse_header(bytes, file);
  check_header(header, options, file);
  if (triangles) triangles->clear();

  PointCloud cloud;
  const std::string_view body = bytes.substr(header.body_offset);
  auto run = [&](auto& source) {
    BodyReader<std::remove_reference_t<decltype(source)>>(source, header, options, file, cloud,
                                                          triangles)
        .run();
  };
  switch (header.encoding) {
    case PlyEncoding::kAscii: {
      AsciiSource source(body, header.end_header_line, file);
      run(source);
      break;
    }
    case PlyEncoding::kBinaryLittleEndian: {
      BinarySource<std::endian::little> source(body, header.body_offset, file);
      run(source);
      break;
    }
    case PlyEncoding::kBinaryBigEndian: {
      BinarySource<std::endian::big> source(body, header.body_offset, file);
      run(source);
      break;
    }
  }

  Scan scan;
  scan.source = file;
  scan.point_count = cloud.size();
  if (header.cyberware) {
    scan.sensor.kind = Sensor::Kind::kDirection;
    scan.sensor.direction = glm::dvec3(0.0, 0.0, 1.0);
  }
  cloud.scans = {scan};

  if (info) {
    info->format = "ply";
    info->encoding = std::string(to_string(header.encoding));
    for (const auto& [line, keyword] : header.unknown_lines)
      info->warn(file, at_line(line),
                 "unknown header keyword " + quote_token(keyword) + ", line skipped");
    info->warnings_dropped += header.unknown_count - header.unknown_lines.size();
    info->other_elements.clear();
    for (const PlyElement& e : header.elements) {
      if (e.name == "vertex") {
        info->points_in_file = e.count;
      } else {
        info->other_elements.push_back(e.name + " " + std::to_string(e.count) +
                                       (e.has_list ? " (list)" : ""));
      }
    }
  }
  return cloud;
}

}  // namespace

PointCloud read_ply_buffer(std::string_view bytes, std::string_view name,
                           const ReadOptions& options, SourceInfo* info,
                           std::vector<glm::uvec3>* triangles) {
  return read_ply_bytes(bytes, std::string(name), options, info, triangles);
}

PointCloud read_ply(const std::filesystem::path& path, const ReadOptions& options, SourceInfo* info,
                    std::vector<glm::uvec3>* triangles) {
  const FileBytes bytes(path);
  return read_ply_bytes(bytes.view(), path.string(), options, info, triangles);
}

}  // namespace speclink
