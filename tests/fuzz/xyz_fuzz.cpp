// libFuzzer target for the text reader (XYZ, CSV, PTS): any input must either give a
// consistent cloud (finite positions, every point counted, a description of every column) or
// throw a speclink::Error. The first byte picks the column names: from the file, or given.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "speclink/core/error.h"
#include "speclink/io/xyz.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  speclink::ReadOptions options;
  options.max_points = 1 << 20;
  options.reject_nonfinite = data[0] & 1;
  static const char* const kColumns[] = {"x,y,z", "x,y,z,nx,ny,nz", "x,y,z,intensity,r,g,b",
                                         "_,z,y,x"};
  if (data[0] & 2) options.columns = speclink::parse_column_names(kColumns[(data[0] >> 2) & 3]);
  try {
    speclink::SourceInfo info;
    const speclink::PointCloud cloud =
        speclink::read_xyz_buffer(text, data[0] & 16 ? "fuzz.pts" : "fuzz.xyz", options, &info);
    cloud.check_consistent();
    if (cloud.size() + cloud.nonfinite_dropped != info.points_in_file) std::abort();
    if (info.columns.empty()) std::abort();
    for (const glm::dvec3& p : cloud.positions)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) std::abort();
  } catch (const speclink::Error&) {
  }
  return 0;
}
