// Text clouds: XYZ, CSV and Leica PTS. One point a line, values separated by spaces, tabs or
// commas; '#' starts a comment.
//
// Columns are named by ReadOptions::columns, else by a first line of names ("x,y,z,nx,ny,nz",
// quotes allowed), else from the values:
//   1-3  x y z
//   4-6  nx ny nz if every row's 4-6 is a unit vector (length within 1 % of 1, or 0 0 0);
//        else, in rows of 7, x y z intensity red green blue (Leica's order) if 5-7 are
//        integers in 0..255; else red green blue if 4-6 are; else channels
//   the rest: channels scalar_<column> (column 4 of a PTS file of 4 or 7 columns: intensity).
// Names: x y z (any case); nx ny nz or normal_x normal_y normal_z (all three, else they are
// channels); r g b or red green blue -> red green blue; "_" skips a column; any other name is
// a channel. Channels are stored as the narrowest integer type holding every value (uchar,
// short, ushort, int, uint), else as double. SourceInfo::columns says what each column was
// taken as and why.
//
// PTS: a line holding only a whole number is a point count, and starts a block of that many
// points (Leica Cyclone writes one block per scan position); blocks follow one another.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "speclink/io/cloud_io.h"

namespace speclink {

PointCloud read_xyz(const std::filesystem::path& path, const ReadOptions& options = {},
                    SourceInfo* info = nullptr);
PointCloud read_xyz_buffer(std::string_view text, std::string_view name,
                           const ReadOptions& options = {}, SourceInfo* info = nullptr);

// Splits "x,y,z,red,green,blue" (commas or spaces) into names, checked as the reader checks
// them (x, y and z once each; nx ny nz all or none; no name twice except "_"). Throws
// std::invalid_argument saying what is wrong.
std::vector<std::string> parse_column_names(std::string_view list);

}  // namespace speclink
