// ASPRS LAS 1.0-1.4 point clouds, uncompressed point formats 0-10: x y z (32-bit integers,
// scaled and offset into double), intensity, classification and, where the format has it, red
// green blue (16 bit). Other per-point fields, VLR payloads, waveform packets and extra bytes
// are skipped (info lists them). LAZ (compressed) files are refused with the command that
// converts them.
#pragma once

#include <filesystem>
#include <string_view>

#include "speclink/io/cloud_io.h"

namespace speclink {

// Channels: intensity (ushort), classification (uchar: the class number, without the flag
// bits of formats 0-5), red green blue (ushort, formats 2 3 5 7 8 10). No sensor.
PointCloud read_las(const std::filesystem::path& path, const ReadOptions& options = {},
                    SourceInfo* info = nullptr);

// Same, from a buffer in memory (`name` is used in error messages). For the fuzz target.
PointCloud read_las_buffer(std::string_view bytes, std::string_view name,
                           const ReadOptions& options = {}, SourceInfo* info = nullptr);

}  // namespace speclink
