#include "speclink/io/cloud_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>

#include "speclink/core/error.h"
#include "speclink/core/parallel.h"
#include "speclink/io/conf.h"
#include "speclink/io/las.h"
#include "speclink/io/pcd.h"
#include "speclink/io/ply.h"
#include "speclink/io/xyz.h"

namespace speclink {

void SourceInfo::warn(const std::string& file, const std::string& where, const std::string& what) {
  if (warnings.size() < kMaxWarnings)
    warnings.push_back(file_message(file, where, what));
  else
    ++warnings_dropped;
}

namespace {

enum class Format { kPly, kPcd, kLas, kXyz, kConf };

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

[[noreturn]] void refuse_laz(const std::string& name) {
  throw FileError(name, "",
                  "LAZ (compressed LAS) is not read; convert it to LAS first, e.g. "
                  "`pdal translate in.laz out.las` or `laszip -i in.laz -o out.las`");
}

// Content first (the first bytes), then the extension.
Format detect_format(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw FileError(name, "", "no such file");
  if (std::filesystem::is_directory(path, ec))
    throw FileError(name, "", "is a directory, expected a point cloud file");
  char head[16] = {};
  std::size_t got = 0;
  {
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(name.c_str(), "rb"), &std::fclose);
    if (!f) throw FileError(name, "", "cannot open");
    got = std::fread(head, 1, sizeof head, f.get());
  }
  if (got == 0) throw FileError(name, "", "file is empty, expected a point cloud");
  const std::string_view h(head, got);
  const std::string ext = lower_extension(path);
  if (h.starts_with("ply\n") || h.starts_with("ply\r")) return Format::kPly;
  if (h.starts_with("# .PCD") || h.starts_with("VERSION")) return Format::kPcd;
  if (h.starts_with("LASF")) {
    if (ext == ".laz") refuse_laz(name);
    return Format::kLas;  // read_las refuses a compressed body too
  }
  if (h.starts_with("ASTM-E57") || ext == ".e57")
    throw FileError(name, "",
                    "E57 is not read; convert it to LAS or PLY first, e.g. "
                    "`pdal translate in.e57 out.las` (PDAL's E57 reader) or with CloudCompare");
  if (ext == ".laz") refuse_laz(name);
  if (h.starts_with("bmesh") || h.starts_with("camera") || h.starts_with("mesh "))
    return Format::kConf;
  if (ext == ".ply") return Format::kPly;
  if (ext == ".pcd") return Format::kPcd;
  if (ext == ".las") return Format::kLas;
  if (ext == ".conf") return Format::kConf;
  if (ext == ".xyz" || ext == ".csv" || ext == ".txt" || ext == ".pts" || ext == ".asc")
    return Format::kXyz;
  throw FileError(name, at_byte(0),
                  "unknown format, expected PLY ('ply' magic), PCD, LAS ('LASF'), Stanford "
                  ".conf or XYZ/CSV/PTS text (.xyz .csv .txt .pts .asc)");
}

// Float coordinates far from the origin, relative to the cloud's size, lost resolution when
// they were stored: say how much (once per file).
void warn_float_resolution(const PointCloud& cloud, const std::string& name, SourceInfo& info) {
  if (cloud.position_type != ScalarType::kFloat32 || cloud.empty()) return;
  const Bounds b = compute_bounds(cloud);
  const double reach = std::max({std::abs(b.min.x), std::abs(b.min.y), std::abs(b.min.z),
                                 std::abs(b.max.x), std::abs(b.max.y), std::abs(b.max.z)});
  const float far = static_cast<float>(reach);
  const double step = double(std::nextafter(far, INFINITY)) - double(far);
  // A float holds 24 bits; a step of 1e-5 of the diagonal (a cloud about 100 times its size
  // from the origin) leaves 17 of them for the cloud itself.
  const double diagonal = b.diagonal();
  if (!(diagonal > 0.0) || step <= 1e-5 * diagonal) return;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "coordinates are 32-bit floats up to %.6g from the origin, so they are "
                "quantized to steps of %.3g there (%.2g of the cloud's diagonal %.6g); store "
                "them as double or relative to a nearby origin",
                reach, step, step / diagonal, diagonal);
  info.warn(name, "", buf);
}

// One file of a format other than .conf.
PointCloud read_single(Format format, const std::filesystem::path& path, const ReadOptions& options,
                       SourceInfo& info) {
  const std::string name = path.string();
  if (!options.columns.empty() && format != Format::kXyz)
    throw FileError(name, "",
                    "column names are given, but this is not a text cloud (they apply to "
                    "XYZ, CSV and PTS files)");
  PointCloud cloud;
  switch (format) {
    case Format::kPly:
      cloud = read_ply(path, options, &info);
      break;
    case Format::kPcd:
      cloud = read_pcd(path, options, &info);
      break;
    case Format::kLas:
      cloud = read_las(path, options, &info);
      break;
    case Format::kXyz:
      cloud = read_xyz(path, options, &info);
      break;
    case Format::kConf:
      throw Error("read_single: a .conf");
  }
  warn_float_resolution(cloud, name, info);
  return cloud;
}

PointCloud read_conf_scans(const std::filesystem::path& path, const ReadOptions& options,
                           SourceInfo& info) {
  const std::string name = path.string();
  const ConfFile conf = parse_conf(path);
  for (const ConfEntry& m : conf.meshes) {
    std::error_code ec;
    const bool here = std::filesystem::exists(m.file, ec);
    info.warn(name, at_line(m.line),
              "mesh '" + m.name + "' not merged: only bmesh entries are scans to merge" +
                  (here ? "" : " (and no file of that name is here)"));
  }
  std::vector<Format> formats;
  for (const ConfEntry& e : conf.scans) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(e.file, ec))
      throw FileError(name, at_line(e.line), "scan file '" + e.file.string() + "' not found");
    const Format format = detect_format(e.file);
    if (format == Format::kConf)
      throw FileError(
          name, at_line(e.line),
          "scan file '" + e.file.string() + "' is a .conf; a .conf file cannot list another .conf");
    formats.push_back(format);
  }
  // The scans are read in parallel; their warnings, and the first failure, go in the .conf's
  // order, whatever the schedule.
  const std::size_t scans = conf.scans.size();
  std::vector<PointCloud> parts(scans);
  std::vector<SourceInfo> part_info(scans);
  std::vector<std::exception_ptr> failed(scans);
  parallel_for(scans, 1, [&](std::size_t begin, std::size_t end) {
    for (std::size_t s = begin; s < end; ++s) try {
        parts[s] = read_single(formats[s], conf.scans[s].file, options, part_info[s]);
      } catch (...) {
        failed[s] = std::current_exception();
      }
  });
  for (const std::exception_ptr& f : failed)
    if (f) std::rethrow_exception(f);
  std::uint64_t in_file = 0;
  for (std::size_t s = 0; s < scans; ++s) {
    SourceInfo& part = part_info[s];
    in_file += part.points_in_file;
    for (std::string& w : part.warnings)
      if (info.warnings.size() < SourceInfo::kMaxWarnings)
        info.warnings.push_back(std::move(w));
      else
        ++info.warnings_dropped;
    info.warnings_dropped += part.warnings_dropped;
    info.scans_merged.push_back(conf.scans[s].file.string());
  }
  PointCloud merged = merge_conf_scans(conf, std::move(parts));
  info.format = "conf";
  info.encoding = "text";
  info.points_in_file = in_file;
  if (conf.camera)
    info.other_elements.push_back("camera (scanalyze's viewing camera, not a scanner pose)");
  for (const ConfEntry& m : conf.meshes)
    info.other_elements.push_back("mesh " + m.name + " (line " + std::to_string(m.line) +
                                  ", not merged)");
  return merged;
}

}  // namespace

PointCloud read_cloud(const std::filesystem::path& path, const ReadOptions& options,
                      SourceInfo* info) {
  SourceInfo local;
  SourceInfo& out = info ? *info : local;
  const Format format = detect_format(path);
  if (format == Format::kConf) return read_conf_scans(path, options, out);
  return read_single(format, path, options, out);
}

}  // namespace speclink
