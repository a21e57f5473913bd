#include "speclink/io/xyz.h"

#include <cmath>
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

}  // namespace

PointCloud read_xyz_buffer(std::string_view text, std::string_view name_view,
                           const ReadOptions& options, SourceInfo* info) {
  const std::string name(name_view);
  if (text.empty()) throw FileError(name, "", "file is empty, expected lines of x y z");
  if (text.find('\0') != std::string_view::npos)
    throw FileError(name, at_byte(text.find('\0')), "binary data, expected text lines of x y z");

  PointCloud cloud;
  cloud.position_type = ScalarType::kFloat64;
  std::vector<std::string_view> tok;
  std::vector<std::string> names;  // column names, from a header line or by position
  int ix = 0, iy = 1, iz = 2, inx = -1, iny = -1, inz = -1;
  std::vector<int> channel_column;
  std::size_t columns = 0;
  std::vector<double> row;
  std::uint64_t line_no = 0, points_in_file = 0;
  std::size_t pos = 0;
  auto setup_columns = [&](std::size_t n, const std::vector<std::string>* header) {
    columns = n;
    if (header) {
      ix = iy = iz = -1;
      for (std::size_t c = 0; c < n; ++c) {
        const std::string& h = (*header)[c];
        if (h == "x" || h == "X")
          ix = int(c);
        else if (h == "y" || h == "Y")
          iy = int(c);
        else if (h == "z" || h == "Z")
          iz = int(c);
        else if (h == "nx" || h == "normal_x")
          inx = int(c);
        else if (h == "ny" || h == "normal_y")
          iny = int(c);
        else if (h == "nz" || h == "normal_z")
          inz = int(c);
        else {
          channel_column.push_back(int(c));
          cloud.channels.push_back({h, ScalarType::kFloat64, {}});
        }
      }
      if (ix < 0 || iy < 0 || iz < 0)
        throw FileError(name, at_line(line_no), "header line names no x, y and z columns");
      if ((inx >= 0) != (iny >= 0) || (iny >= 0) != (inz >= 0)) inx = iny = inz = -1;
    } else {
      if (n < 3)
        throw FileError(name, at_line(line_no),
                        std::to_string(n) + " values, expected at least 3 (x y z)");
      if (n >= 6) inx = 3, iny = 4, inz = 5;
      for (std::size_t c = (n >= 6 ? 6 : 3); c < n; ++c) {
        channel_column.push_back(int(c));
        cloud.channels.push_back({"scalar_" + std::to_string(c + 1), ScalarType::kFloat64, {}});
      }
    }
    row.resize(n);
  };
  while (pos < text.size()) {
    const std::string_view line = strip_comment(next_line(text, pos));
    ++line_no;
    split_tokens(line, tok, /*commas=*/true);
    if (tok.empty()) continue;
    if (columns == 0) {
      double v;
      if (!parse_double(tok[0], v)) {  // a header line of column names
        std::vector<std::string> header(tok.begin(), tok.end());
        setup_columns(tok.size(), &header);
        continue;
      }
      setup_columns(tok.size(), nullptr);
    }
    if (tok.size() != columns)
      throw FileError(name, at_line(line_no),
                      std::to_string(tok.size()) + " values, expected " + std::to_string(columns) +
                          " like the first line");
    for (std::size_t c = 0; c < columns; ++c)
      if (!parse_double(tok[c], row[c]))
        throw FileError(name, at_line(line_no), "'" + std::string(tok[c]) + "' is not a number");
    ++points_in_file;
    if (points_in_file > options.max_points)
      throw FileError(name, at_line(line_no),
                      "more than " + std::to_string(options.max_points) + " points");
    const glm::dvec3 p(row[ix], row[iy], row[iz]);
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      if (options.reject_nonfinite)
        throw FileError(name, at_line(line_no), "non-finite coordinate, expected finite x y z");
      ++cloud.nonfinite_dropped;
      continue;
    }
    cloud.positions.push_back(p);
    if (inx >= 0) cloud.normals.emplace_back(row[inx], row[iny], row[inz]);
    for (std::size_t c = 0; c < channel_column.size(); ++c)
      cloud.channels[c].values.push_back(row[channel_column[c]]);
  }
  if (columns == 0) throw FileError(name, at_line(line_no), "no points, expected lines of x y z");
  cloud.scans.push_back({name, Sensor{}, cloud.positions.size()});
  if (info) {
    info->format = name.ends_with(".csv") ? "csv" : "xyz";
    info->encoding = "text";
    info->points_in_file = points_in_file;
  }
  return cloud;
}

PointCloud read_xyz(const std::filesystem::path& path, const ReadOptions& options,
                    SourceInfo* info) {
  return read_xyz_buffer(read_file_bytes(path), path.string(), options, info);
}

}  // namespace speclink
