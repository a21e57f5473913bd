// splat_inspect.h: copies of a SplatCloud's layout (plain flags). The functions that run a
// kernel (disk, may_hit, may_hit_cluster; neighbours, row_lines) are in the source that holds
// it, splat_traversal.cpp or splat_shading.cpp.
#include "speclink/geometry/splat_inspect.h"

#include <cstdint>
#include <type_traits>

#include "speclink/geometry/splat_layout.h"

namespace speclink::splat_inspect {

std::size_t cluster_count(const SplatCloud& s) { return s.layout().clusters_.size(); }

std::size_t cluster_size(const SplatCloud& s, std::size_t c) {
  return speclink::cluster_size(s.layout(), c);
}

bool shade_tested(const SplatCloud& s, std::size_t c) {
  return s.layout().clusters_[c].shade_tested != 0;
}

bool thin(const SplatCloud& s, std::size_t i) { return s.layout().thin(i); }

bool aligned(const SplatCloud& s) {
  const SplatCloud::Layout& l = s.layout();
  auto ok = [](const auto& v) {
    using T = typename std::remove_cvref_t<decltype(v)>::value_type;
    return reinterpret_cast<std::uintptr_t>(v.data()) % alignof(T) == 0;
  };
  return ok(l.splats_) && ok(l.clusters_) && ok(l.sheets_) && ok(l.row_units_) && ok(l.nodes_);
}

glm::dvec3 origin(const SplatCloud& s) { return s.layout().origin_; }

std::vector<Node> bvh(const SplatCloud& s) {
  std::vector<Node> out;
  for (const SplatCloud::Layout::BvhNode& n : s.layout().nodes_) {
    Node& node = out.emplace_back();
    for (std::size_t k = 0; k < kBvhWidth; ++k) {
      node.lo[k] = {n.lo_x[k], n.lo_y[k], n.lo_z[k]};
      node.hi[k] = {n.hi_x[k], n.hi_y[k], n.hi_z[k]};
    }
    node.child = n.child;
  }
  return out;
}

}  // namespace speclink::splat_inspect
