// Text clouds in two passes over what was read: rows are parsed into positions and one array
// per other column, then those columns are given their meaning (names, or the values' shape).
#include "speclink/io/xyz.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"

namespace speclink {
namespace {

std::string_view strip_comment(std::string_view line) {
  const std::size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// A column name as the reader understands it: "x" "y" "z", "nx" "ny" "nz", "red" "green"
// "blue", "_" (skipped), or the name itself (a channel).
std::string canonical_name(std::string_view raw) {
  if (raw.size() >= 2 && (raw.front() == '"' || raw.front() == '\'') && raw.back() == raw.front())
    raw = raw.substr(1, raw.size() - 2);
  const std::string l = lower(raw);
  if (l == "x" || l == "y" || l == "z") return l;
  if (l == "nx" || l == "normal_x") return "nx";
  if (l == "ny" || l == "normal_y") return "ny";
  if (l == "nz" || l == "normal_z") return "nz";
  if (l == "r" || l == "red") return "red";
  if (l == "g" || l == "green") return "green";
  if (l == "b" || l == "blue") return "blue";
  return std::string(raw);
}

// Why a list of (canonical) names cannot name a cloud's columns, or "" if it can.
std::string check_names(const std::vector<std::string>& names, bool partial_normals_ok) {
  for (const char* axis : {"x", "y", "z"})
    if (std::count(names.begin(), names.end(), axis) != 1)
      return std::string("expected the column ") + axis + " once, found it " +
             std::to_string(std::count(names.begin(), names.end(), axis)) + " times";
  const auto has = [&](const char* n) { return std::count(names.begin(), names.end(), n) > 0; };
  if (!partial_normals_ok && (has("nx") != has("ny") || has("ny") != has("nz")))
    return "nx, ny and nz go together (all three or none)";
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) return "empty column name";
    if (names[i] == "_") continue;
    for (std::size_t j = i + 1; j < names.size(); ++j)
      if (names[i] == names[j]) return "column '" + names[i] + "' named twice";
  }
  return "";
}

// A whole, non-negative number: a PTS point count.
bool parse_count(std::string_view token, std::uint64_t& value) {
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && ptr == token.data() + token.size();
}

bool is_byte(double v) { return v >= 0.0 && v <= 255.0 && v == std::floor(v); }

bool all_bytes(const std::vector<double>& column) {
  return std::all_of(column.begin(), column.end(), is_byte);
}

// Every row of the three columns a unit vector (or 0 0 0, how some writers mark "none"), and
// at least one of them unit.
bool unit_vectors(const std::vector<double>& a, const std::vector<double>& b,
                  const std::vector<double>& c) {
  bool any = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] == 0.0 && b[i] == 0.0 && c[i] == 0.0) continue;
    const double len = std::sqrt(a[i] * a[i] + b[i] * b[i] + c[i] * c[i]);
    if (!(std::abs(len - 1.0) <= 0.01)) return false;
    any = true;
  }
  return any;
}

// The narrowest type that stores every value exactly.
ScalarType narrowest_type(const std::vector<double>& values) {
  double lo = 0.0, hi = 0.0;
  for (double v : values) {
    if (!(v == std::floor(v)) || !std::isfinite(v)) return ScalarType::kFloat64;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (values.empty()) return ScalarType::kFloat64;
  if (lo >= 0 && hi <= 255) return ScalarType::kUInt8;
  if (lo >= -32768 && hi <= 32767) return ScalarType::kInt16;
  if (lo >= 0 && hi <= 65535) return ScalarType::kUInt16;
  if (lo >= -2147483648.0 && hi <= 2147483647.0) return ScalarType::kInt32;
  if (lo >= 0 && hi <= 4294967295.0) return ScalarType::kUInt32;
  return ScalarType::kFloat64;
}

// "4" or "4-6" (1-based columns).
std::string span(std::size_t first, std::size_t count) {
  return count == 1 ? std::to_string(first + 1)
                    : std::to_string(first + 1) + "-" + std::to_string(first + count);
}

class TextReader {
 public:
  TextReader(std::string_view text, std::string name, const ReadOptions& options)
      : text_(text), name_(std::move(name)), options_(options) {}

  PointCloud read(SourceInfo* info) {
    if (text_.empty()) throw FileError(name_, "", "file is empty, expected lines of x y z");
    if (text_.find('\0') != std::string_view::npos)
      throw FileError(name_, at_byte(text_.find('\0')),
                      "binary data, expected text lines of x y z");
    if (!options_.columns.empty()) {
      std::vector<std::string> names;
      for (const std::string& c : options_.columns) names.push_back(canonical_name(c));
      const std::string why = check_names(names, false);
      if (!why.empty()) throw FileError(name_, "", "column names: " + why);
      set_names(names, "as given");
    }
    parse_rows();
    if (columns_ == 0)
      throw FileError(name_, at_line(line_no_), "no points, expected lines of x y z");
    if (names_.empty()) infer_names();
    PointCloud cloud = build();
    if (info) {
      info->format = pts_ ? "pts" : name_.ends_with(".csv") ? "csv" : "xyz";
      info->encoding = "text";
      info->points_in_file = points_in_file_;
      info->columns = std::move(described_);
    }
    return cloud;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw FileError(name_, at_line(line_no_), what);
  }

  void set_names(std::vector<std::string> names, const std::string& why) {
    names_ = std::move(names);
    named_why_ = why;
  }

  // The first line with values fixes the column count (and, if it has names, the names).
  void first_line() {
    double v;
    if (!parse_double(tok_[0], v) && options_.columns.empty()) {  // a header line of names
      std::vector<std::string> names;
      for (std::string_view t : tok_) names.push_back(canonical_name(t));
      const std::string why = check_names(names, true);
      if (!why.empty()) fail("header line: " + why);
      set_names(std::move(names), "header line " + std::to_string(line_no_));
      header_ = true;
      return;
    }
    if (!parse_double(tok_[0], v)) {  // names given: the file's own header line is skipped
      header_ = true;
      return;
    }
    std::uint64_t count;
    if (tok_.size() == 1 && parse_count(tok_[0], count)) {
      pts_ = true;
      return;
    }
    set_columns(tok_.size());
  }

  void set_columns(std::size_t n) {
    if (!names_.empty() && n != names_.size())
      fail(std::to_string(n) + " values, but " + std::to_string(names_.size()) +
           " columns are named (" + named_why_ + ")");
    if (n < 3) fail(std::to_string(n) + " values, expected at least 3 (x y z)");
    columns_ = n;
    row_.resize(n);
    if (names_.empty()) {
      ix_ = 0, iy_ = 1, iz_ = 2;
    } else {
      for (std::size_t c = 0; c < n; ++c) {
        if (names_[c] == "x") ix_ = c;
        if (names_[c] == "y") iy_ = c;
        if (names_[c] == "z") iz_ = c;
      }
    }
    extra_.resize(n);
  }

  void parse_rows() {
    std::size_t pos = 0;
    bool started = false;
    std::uint64_t block_left = 0, block_size = 0, block_line = 0;
    while (pos < text_.size()) {
      const std::string_view line = strip_comment(next_line(text_, pos));
      ++line_no_;
      split_tokens(line, tok_, /*commas=*/true);
      if (tok_.empty()) continue;
      if (!started) {
        started = true;
        first_line();
        if (header_) continue;
      }
      if (pts_ && block_left == 0) {  // a count line starts the next block
        std::uint64_t count;
        if (tok_.size() != 1 || !parse_count(tok_[0], count))
          fail("expected a PTS point count (a line holding one whole number) after the " +
               grouped(block_size) + " points of the block at line " + std::to_string(block_line) +
               ", found " + std::to_string(tok_.size()) + " values");
        if (count > options_.max_points)
          fail("PTS block of " + grouped(count) + " points, more than the " +
               grouped(options_.max_points) + " points speclink reads");
        block_left = block_size = count;
        block_line = line_no_;
        continue;
      }
      if (columns_ == 0) set_columns(tok_.size());
      if (tok_.size() != columns_) {
        std::string what = std::to_string(tok_.size()) + " values, expected " +
                           std::to_string(columns_) + " like the first line";
        if (pts_)
          what += " (point " + grouped(block_size - block_left + 1) + " of the " +
                  grouped(block_size) + " the PTS block at line " + std::to_string(block_line) +
                  " announces)";
        fail(what);
      }
      for (std::size_t c = 0; c < columns_; ++c)
        if (!parse_double(tok_[c], row_[c])) fail("'" + std::string(tok_[c]) + "' is not a number");
      if (pts_) --block_left;
      ++points_in_file_;
      if (points_in_file_ > options_.max_points)
        fail("more than " + grouped(options_.max_points) + " points");
      const glm::dvec3 p(row_[ix_], row_[iy_], row_[iz_]);
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        if (options_.reject_nonfinite) fail("non-finite coordinate, expected finite x y z");
        ++nonfinite_;
        continue;
      }
      positions_.push_back(p);
      for (std::size_t c = 0; c < columns_; ++c)
        if (c != ix_ && c != iy_ && c != iz_) extra_[c].push_back(row_[c]);
    }
    if (pts_ && block_left > 0)
      fail("the file ends " + grouped(block_size - block_left) + " points into the " +
           grouped(block_size) + " the PTS block at line " + std::to_string(block_line) +
           " announces");
  }

  // Names for the columns after x y z, from their values.
  void infer_names() {
    std::vector<std::string> names{"x", "y", "z"};
    names.resize(columns_);
    described_.push_back("1-3 x y z");
    std::size_t c = 3;
    const std::size_t n = columns_;
    auto take = [&](std::size_t count, std::initializer_list<const char*> as,
                    const std::string& why) {
      std::size_t i = c;
      std::string list;
      for (const char* a : as) {
        names[i++].assign(a);
        if (!list.empty()) list += ' ';
        list += a;
      }
      described_.push_back(span(c, count) + " " + list + " (" + why + ")");
      c += count;
    };
    if (n >= 6 && unit_vectors(extra_[3], extra_[4], extra_[5])) {
      take(3, {"nx", "ny", "nz"}, "normals: every row a unit vector");
    } else if (n == 7 && all_bytes(extra_[4]) && all_bytes(extra_[5]) && all_bytes(extra_[6])) {
      take(1, {"intensity"}, "Leica's x y z intensity r g b");
      take(3, {"red", "green", "blue"}, "colour: integers 0-255, not unit vectors");
    } else if (n >= 6 && all_bytes(extra_[3]) && all_bytes(extra_[4]) && all_bytes(extra_[5])) {
      take(3, {"red", "green", "blue"}, "colour: integers 0-255, not unit vectors");
    } else if (pts_ && (n == 4 || n == 7)) {
      take(1, {"intensity"}, "PTS");
    }
    for (; c < n; ++c) {
      names[c] = "scalar_" + std::to_string(c + 1);
      described_.push_back(span(c, 1) + " " + names[c]);
    }
    names_ = std::move(names);
  }

  PointCloud build() {
    PointCloud cloud;
    cloud.position_type = ScalarType::kFloat64;
    cloud.positions = std::move(positions_);
    cloud.nonfinite_dropped = nonfinite_;
    int inx = -1, iny = -1, inz = -1;
    for (std::size_t c = 0; c < columns_; ++c) {
      if (names_[c] == "nx") inx = int(c);
      if (names_[c] == "ny") iny = int(c);
      if (names_[c] == "nz") inz = int(c);
    }
    const bool normals = inx >= 0 && iny >= 0 && inz >= 0;
    if (!named_why_.empty()) {
      std::string list;
      for (const std::string& n : names_) {
        if (!list.empty()) list += ' ';
        list += n;
      }
      described_.push_back(span(0, columns_) + " " + list + " (" + named_why_ + ")");
      if (!normals && (inx >= 0 || iny >= 0 || inz >= 0))
        described_.push_back("nx ny nz are channels: not all three are named");
    }
    if (normals) {
      cloud.normals.resize(cloud.positions.size());
      for (std::size_t i = 0; i < cloud.positions.size(); ++i)
        cloud.normals[i] = glm::vec3(extra_[inx][i], extra_[iny][i], extra_[inz][i]);
    }
    for (std::size_t c = 0; c < columns_; ++c) {
      const std::string& n = names_[c];
      if (c == ix_ || c == iy_ || c == iz_ || n == "_") continue;
      if (normals && (int(c) == inx || int(c) == iny || int(c) == inz)) continue;
      const ScalarType type = narrowest_type(extra_[c]);
      cloud.channels.push_back({n, type, std::move(extra_[c])});
    }
    cloud.scans.push_back({name_, Sensor{}, cloud.positions.size()});
    cloud.check_consistent();
    return cloud;
  }

  std::string_view text_;
  std::string name_;
  const ReadOptions& options_;
  std::vector<std::string_view> tok_;
  std::vector<std::string> names_;  // one per column (canonical), once known
  std::string named_why_;           // where the names came from, if named
  std::vector<std::string> described_;
  bool header_ = false, pts_ = false;
  std::size_t columns_ = 0, ix_ = 0, iy_ = 1, iz_ = 2;
  std::vector<double> row_;
  std::vector<glm::dvec3> positions_;
  std::vector<std::vector<double>> extra_;  // per column (empty for x y z)
  std::uint64_t line_no_ = 0, points_in_file_ = 0;
  std::size_t nonfinite_ = 0;
};

}  // namespace

std::vector<std::string> parse_column_names(std::string_view list) {
  std::vector<std::string_view> tok;
  split_tokens(list, tok, /*commas=*/true);
  std::vector<std::string> names;
  for (std::string_view t : tok) names.push_back(canonical_name(t));
  if (names.empty()) throw std::invalid_argument("no column names");
  const std::string why = check_names(names, false);
  if (!why.empty()) throw std::invalid_argument(why);
  return names;
}

PointCloud read_xyz_buffer(std::string_view text, std::string_view name, const ReadOptions& options,
                           SourceInfo* info) {
  return TextReader(text, std::string(name), options).read(info);
}

PointCloud read_xyz(const std::filesystem::path& path, const ReadOptions& options,
                    SourceInfo* info) {
  const FileBytes bytes(path);
  return read_xyz_buffer(bytes.view(), path.string(), options, info);
}

}  // namespace speclink
