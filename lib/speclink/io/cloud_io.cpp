#include "speclink/io/cloud_io.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <memory>

#include "speclink/core/error.h"
#include "speclink/io/conf.h"
#include "speclink/io/pcd.h"
#include "speclink/io/ply.h"
#include "speclink/io/xyz.h"

namespace speclink {
namespace {

enum class Format { kPly, kPcd, kXyz, kConf };

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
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
  if (h.starts_with("ply\n") || h.starts_with("ply\r")) return Format::kPly;
  if (h.starts_with("# .PCD") || h.starts_with("VERSION")) return Format::kPcd;
  if (h.starts_with("bmesh") || h.starts_with("camera")) return Format::kConf;
  const std::string ext = lower_extension(path);
  if (ext == ".ply") return Format::kPly;
  if (ext == ".pcd") return Format::kPcd;
  if (ext == ".conf") return Format::kConf;
  if (ext == ".xyz" || ext == ".csv" || ext == ".txt" || ext == ".pts" || ext == ".asc")
    return Format::kXyz;
  throw FileError(name, at_byte(0),
                  "unknown format, expected PLY ('ply' magic), PCD, Stanford .conf or "
                  "XYZ/CSV text (.xyz .csv .txt .pts)");
}

}  // namespace

PointCloud read_cloud(const std::filesystem::path& path, const ReadOptions& options,
                      SourceInfo* info) {
  switch (detect_format(path)) {
    case Format::kPly:
      return read_ply(path, options, info);
    case Format::kPcd:
      return read_pcd(path, options, info);
    case Format::kConf:
      return read_conf(path, options, info);
    case Format::kXyz:
      return read_xyz(path, options, info);
  }
  throw FileError(path.string(), "", "unknown format");
}

}  // namespace speclink
