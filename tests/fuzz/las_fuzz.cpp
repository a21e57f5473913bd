// libFuzzer target for the LAS reader: any input must either give a consistent cloud (finite
// positions, every point counted, channels of the format) or throw a speclink::Error; never
// crash, hang or allocate beyond the input's size.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "speclink/core/error.h"
#include "speclink/io/las.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  speclink::ReadOptions options;
  options.max_points = 1 << 20;
  options.reject_nonfinite = size % 2 == 1;  // both non-finite policies
  try {
    speclink::SourceInfo info;
    const speclink::PointCloud cloud = speclink::read_las_buffer(bytes, "fuzz.las", options, &info);
    cloud.check_consistent();
    if (cloud.size() + cloud.nonfinite_dropped != info.points_in_file) std::abort();
    for (const glm::dvec3& p : cloud.positions)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) std::abort();
    if (cloud.channels.size() != 2 && cloud.channels.size() != 5) std::abort();
  } catch (const speclink::Error&) {
  }
  return 0;
}
