// speclink info FILE... [--json] [--strict] [--columns NAMES]: what is in a point cloud file.
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "option_table.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/xyz.h"

namespace speclink::cli {
namespace {

// Every option, once: name, help, parser and the field it sets.
OptionTable option_table(bool& json, ReadOptions& read) {
  OptionTable t;
  t.flag("--json", &json,
         "print JSON instead (an object for one file, an array for several); a file that cannot "
         "be read is an object {\"file\", \"error\"} there, exit code 1");
  t.flag("--strict", &read.reject_nonfinite,
         "fail on non-finite coordinates instead of dropping and counting them; organized PCD "
         "frames are exempt: there a non-finite point is an empty pixel");
  add_columns_option(t, read,
                     "name the columns of text files, e.g. x,y,z,red,green,blue or "
                     "x,y,z,nx,ny,nz,_ (x y z; nx ny nz are normals; _ skips a column; any other "
                     "name is a channel); default: a header line, else the values decide");
  return t;
}

std::string usage() {
  bool json = false;
  ReadOptions read;
  return option_table(json, read)
      .usage(
          "info", "FILE...",
          "Summarizes each file (PLY, PCD, LAS, XYZ/CSV/PTS text, or a Stanford .conf, whose scans "
          "are merged): format, points, properties and their types, what each text column was "
          "taken as, bounds, organized grid, sensor(s), and warnings about what was read anyway.");
}

std::string vec(const glm::dvec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g, %.6g)", v.x, v.y, v.z);
  return buf;
}

nlohmann::json json_vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

std::string sensor_text(const Sensor& s) {
  switch (s.kind) {
    case Sensor::Kind::kPoint:
      return "point at " + vec(s.origin);
    case Sensor::Kind::kDirection:
      return "at infinity along " + vec(s.direction);
    case Sensor::Kind::kNone:
      break;
  }
  return "unknown";
}

nlohmann::json sensor_json(const Sensor& s) {
  nlohmann::json j;
  switch (s.kind) {
    case Sensor::Kind::kPoint:
      j["kind"] = "point";
      j["origin"] = json_vec(s.origin);
      j["orientation_wxyz"] = {s.orientation.w, s.orientation.x, s.orientation.y, s.orientation.z};
      break;
    case Sensor::Kind::kDirection:
      j["kind"] = "direction";
      j["towards_sensor"] = json_vec(s.direction);
      break;
    case Sensor::Kind::kNone:
      j["kind"] = "unknown";
      break;
  }
  return j;
}

struct Property {
  std::string name;
  std::string type;
};

std::vector<Property> properties(const PointCloud& c) {
  std::vector<Property> out;
  const std::string pt(to_string(c.position_type));
  for (const char* n : {"x", "y", "z"}) out.push_back({n, pt});
  if (c.has_normals()) {
    const std::string nt(to_string(c.normal_type));
    for (const char* n : {"nx", "ny", "nz"}) out.push_back({n, nt});
  }
  for (const Channel& ch : c.channels) out.push_back({ch.name, std::string(to_string(ch.type))});
  return out;
}

std::size_t filled_cells(const Grid& g) {
  std::size_t n = 0;
  for (std::int32_t i : g.cell_point) n += i >= 0;
  return n;
}

nlohmann::json to_json(const std::string& file, const PointCloud& c, const SourceInfo& info) {
  nlohmann::json j;
  j["file"] = file;
  j["format"] = info.format;
  j["encoding"] = info.encoding;
  j["points_in_file"] = info.points_in_file;
  j["points"] = c.size();
  j["nonfinite_dropped"] = c.nonfinite_dropped;
  nlohmann::json props = nlohmann::json::array();
  for (const Property& p : properties(c)) props.push_back({{"name", p.name}, {"type", p.type}});
  j["properties"] = props;
  const Bounds b = compute_bounds(c);
  if (b.valid)
    j["bounds"] = {{"min", json_vec(b.min)}, {"max", json_vec(b.max)}, {"diagonal", b.diagonal()}};
  else
    j["bounds"] = nullptr;
  if (!c.grid.empty())
    j["grid"] = {
        {"width", c.grid.width}, {"height", c.grid.height}, {"filled_cells", filled_cells(c.grid)}};
  else
    j["grid"] = nullptr;
  nlohmann::json scans = nlohmann::json::array();
  for (const Scan& s : c.scans)
    scans.push_back(
        {{"source", s.source}, {"points", s.point_count}, {"sensor", sensor_json(s.sensor)}});
  j["scans"] = scans;
  j["other_elements"] = info.other_elements;
  j["columns"] = info.columns;
  j["warnings"] = info.warnings;
  if (info.warnings_dropped) j["warnings_not_shown"] = info.warnings_dropped;
  return j;
}

void print_text(const std::string& file, const PointCloud& c, const SourceInfo& info) {
  std::printf("%s\n", file.c_str());
  std::printf("  format      %s %s\n", info.format.c_str(), info.encoding.c_str());
  std::printf("  points      %s", grouped(c.size()).c_str());
  if (c.nonfinite_dropped > 0)
    std::printf(" finite (%s non-finite dropped of %s in the file)",
                grouped(c.nonfinite_dropped).c_str(), grouped(info.points_in_file).c_str());
  else
    std::printf(" (all finite)");
  std::printf("\n  properties ");
  for (const Property& p : properties(c)) std::printf(" %s:%s", p.name.c_str(), p.type.c_str());
  std::printf("\n");
  const Bounds b = compute_bounds(c);
  if (b.valid)
    std::printf("  bounds      %s .. %s, diagonal %.6g\n", vec(b.min).c_str(), vec(b.max).c_str(),
                b.diagonal());
  if (!c.grid.empty())
    std::printf("  grid        %u x %u, %s cells filled\n", c.grid.width, c.grid.height,
                grouped(filled_cells(c.grid)).c_str());
  if (c.scans.size() == 1) {
    std::printf("  sensor      %s\n", sensor_text(c.scans[0].sensor).c_str());
  } else {
    std::printf("  scans       %zu merged\n", c.scans.size());
    for (const Scan& s : c.scans)
      std::printf("    %-40s %9s points, sensor %s\n", s.source.c_str(),
                  grouped(s.point_count).c_str(), sensor_text(s.sensor).c_str());
  }
  for (const std::string& e : info.other_elements) std::printf("  element     %s\n", e.c_str());
  for (const std::string& col : info.columns) std::printf("  columns     %s\n", col.c_str());
}

// Warnings after the summary (stdout), so that they stay with the file they are about.
void print_warnings(const SourceInfo& info) {
  for (const std::string& w : info.warnings) std::printf("  warning     %s\n", w.c_str());
  if (info.warnings_dropped) std::printf("  warning     ... and %zu more\n", info.warnings_dropped);
}

}  // namespace

int run_info(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  bool json = false;
  ReadOptions options;
  option_table(json, options).parse(args);
  const std::vector<std::string> files = args.positionals("info");
  if (files.empty()) throw UsageError("no files given\n" + usage());
  nlohmann::json all = nlohmann::json::array();
  int failures = 0;
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      SourceInfo info;
      const PointCloud cloud = read_cloud(files[i], options, &info);
      if (json) {
        all.push_back(to_json(files[i], cloud, info));
      } else {
        if (i > 0) std::printf("\n");
        print_text(files[i], cloud, info);
        if (options.reject_nonfinite && !cloud.grid.empty() && cloud.nonfinite_dropped > 0)
          std::printf(
              "  strict      the %s non-finite points are empty cells of the grid, not "
              "rejected\n",
              grouped(cloud.nonfinite_dropped).c_str());
        print_warnings(info);
      }
    } catch (const Error& e) {
      ++failures;
      if (json) {  // the error is part of the JSON, which stays the whole output
        nlohmann::json j{{"file", files[i]}, {"error", e.what()}};
        if (const auto* fe = dynamic_cast<const FileError*>(&e)) {
          j["where"] = fe->where();
          j["message"] = fe->message();
        }
        all.push_back(std::move(j));
        continue;
      }
      std::fflush(stdout);  // after the files before it, when both streams share a file
      std::fprintf(stderr, "speclink info: %s\n", e.what());
    }
  }
  if (json) std::printf("%s\n", (files.size() == 1 ? all[0] : all).dump(2).c_str());
  return failures > 0 ? 1 : 0;
}

}  // namespace speclink::cli
