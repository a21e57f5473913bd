// PCD files through PCL's reader (ascii, binary, binary_compressed). speclink checks the
// header and the body size itself first, so that broken files get a precise error and never
// reach PCL with counts that do not fit the file.
#pragma once

#include <filesystem>
#include <string_view>

#include "speclink/io/cloud_io.h"

namespace speclink {

// Organized clouds (HEIGHT > 1) keep their grid: NaN pixels are dropped from the points but
// stay in PointCloud::grid as -1. VIEWPOINT becomes the scan's sensor (kPoint), except in an
// unorganized cloud whose VIEWPOINT is PCL's default 0 0 0 1 0 0 0 or absent: PCL writes that
// for every cloud without a pose, so there the scan has no sensor (kNone). In an organized
// cloud (a camera frame, in the camera's coordinates) the default is the camera.
// x y z -> positions, normal_x/y/z -> normals, rgb/rgba -> red green blue (alpha) uchar
// channels, every other field -> a channel (fields with COUNT > 1 as name_0, name_1, ...).
PointCloud read_pcd(const std::filesystem::path& path, const ReadOptions& options = {},
                    SourceInfo* info = nullptr);

// Validates a PCD header and body size in memory; throws FileError naming `name`.
void check_pcd(std::string_view bytes, std::string_view name, const ReadOptions& options = {});

}  // namespace speclink
