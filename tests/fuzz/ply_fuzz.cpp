// libFuzzer target for the PLY reader: any input must either give a consistent cloud (with
// in-range triangles and grid cells) or throw a speclink::Error; never crash or hang.
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "speclink/core/error.h"
#include "speclink/io/ply.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  speclink::ReadOptions options;
  options.max_points = 1 << 20;
  options.reject_nonfinite = size % 2 == 1;  // both non-finite policies
  try {
    std::vector<glm::uvec3> triangles;
    speclink::SourceInfo info;
    const speclink::PointCloud cloud =
        speclink::read_ply_buffer(bytes, "fuzz.ply", options, &info, &triangles);
    cloud.check_consistent();
    for (const glm::uvec3& t : triangles)
      if (t.x >= cloud.size() || t.y >= cloud.size() || t.z >= cloud.size()) std::abort();
    for (const std::int32_t cell : cloud.grid.cell_point)
      if (cell >= static_cast<std::int64_t>(cloud.size())) std::abort();
    if (cloud.size() + cloud.nonfinite_dropped != info.points_in_file) std::abort();
  } catch (const speclink::Error&) {
  }
  return 0;
}
