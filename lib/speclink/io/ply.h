// speclink's own PLY reader (ascii, binary little/big endian; every scalar type; any
// elements and list properties) and writer. PCL's reader mis-reads the Stanford range scans.
#pragma once

#include <filesystem>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/core/enum_names.h"
#include "speclink/io/cloud_io.h"

namespace speclink {

// Vertices become the cloud: x y z required; nx ny nz become normals; every other scalar
// vertex property becomes a Channel. Cyberware range scans (obj_info is_cyberware_data 1)
// get a Stanford range_grid mapped to PointCloud::grid (obj_info num_cols x num_rows) and a
// sensor looking along -z from +z. If `triangles` is given, the face element (vertex_indices
// or vertex_index lists) is read and fan-triangulated; faces touching dropped vertices are
// dropped and the rest re-indexed.
PointCloud read_ply(const std::filesystem::path& path, const ReadOptions& options = {},
                    SourceInfo* info = nullptr, std::vector<glm::uvec3>* triangles = nullptr);

// Same, from a buffer in memory (`name` is used in error messages). For the fuzz target.
PointCloud read_ply_buffer(std::string_view bytes, std::string_view name,
                           const ReadOptions& options = {}, SourceInfo* info = nullptr,
                           std::vector<glm::uvec3>* triangles = nullptr);

}  // namespace speclink
