// libFuzzer target for the OBJ reader: any input must either give a consistent mesh (in-range
// triangles, finite positions, unit normals one per vertex, counts matching ObjInfo) or throw a
// speclink::Error; never crash, hang or throw anything else.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include <glm/geometric.hpp>

#include "speclink/core/error.h"
#include "speclink/io/obj.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    speclink::ObjInfo info;
    const speclink::ObjMesh mesh = speclink::read_obj_buffer(bytes, "fuzz.obj", &info);
    for (const glm::uvec3& t : mesh.triangles)
      if (t.x >= mesh.positions.size() || t.y >= mesh.positions.size() ||
          t.z >= mesh.positions.size())
        std::abort();
    if (mesh.triangles.empty() || mesh.triangles.size() != info.triangles) std::abort();
    if (info.faces == 0 || info.faces > info.triangles) std::abort();
    if (mesh.positions.size() + info.unused_positions != info.positions + info.split_vertices)
      std::abort();
    for (const glm::dvec3& p : mesh.positions)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) std::abort();
    if (!mesh.normals.empty()) {
      if (mesh.normals.size() != mesh.positions.size() || info.normals_ignored) std::abort();
      for (const glm::dvec3& n : mesh.normals)
        if (!(std::abs(glm::length(n) - 1.0) < 1e-6)) std::abort();
    }
  } catch (const speclink::Error&) {
  }
  return 0;
}
