// XYZ / CSV text clouds: one point a line, "x y z [nx ny nz] [more...]", separated by
// spaces, tabs or commas; '#' starts a comment. A first line of names (e.g. "x,y,z,nx,ny,nz")
// labels the columns; without one, columns 4-6 are normals when there are at least 6 and
// the rest become channels named scalar_<column>.
#pragma once

#include <filesystem>
#include <string_view>

#include "speclink/io/cloud_io.h"

namespace speclink {

PointCloud read_xyz(const std::filesystem::path& path, const ReadOptions& options = {},
                    SourceInfo* info = nullptr);
PointCloud read_xyz_buffer(std::string_view text, std::string_view name,
                           const ReadOptions& options = {}, SourceInfo* info = nullptr);

}  // namespace speclink
