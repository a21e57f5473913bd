// What cloud/normals.cpp (the estimates) and cloud/scale_selection.cpp (the automatic
// neighbourhood sizes, k = 0) share; private to those two sources.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/point_cloud.h"

namespace speclink::normals_detail {

constexpr std::size_t kGrain = 256;  // points per parallel block

// The points the fits run over: those a tree was built over, the order to visit them in, and
// where each one's estimate goes.
struct Space {
  const std::vector<glm::dvec3>& pos;
  const KdTree& tree;
  std::vector<std::uint32_t> visit;             // indices into pos, space-filling-curve order
  const std::vector<std::uint32_t>* out_index;  // pos index -> estimate index; null: the same
  const PointCloud& cloud;                      // the points' scans, by estimate index
  std::size_t out(std::size_t i) const { return out_index ? (*out_index)[i] : i; }
  std::size_t scan(std::size_t i) const { return cloud.scan_index(out(i)); }
};

// Per-block scratch, reused for every point of the block.
struct Workspace {
  std::vector<Neighbour> neighbours;
  std::vector<glm::dvec3> offsets, own_offsets;
  std::vector<double> levels;
};

// Offsets from point i to its neighbours, exact for nearby points far from the origin.
void fill_offsets(const std::vector<glm::dvec3>& positions, std::size_t i,
                  std::span<const Neighbour> neighbours, std::vector<glm::dvec3>& offsets);
// Offsets below a few ulps of the coordinates are rounding noise.
double resolution_of(const glm::dvec3& q);
// The k nearest neighbours of q (within options.radius if > 0), sorted by (dist2, index), or,
// for `sorted` false and large k, in no particular order but the farthest last.
void query(const KdTree& tree, const glm::dvec3& q, int k, const NormalOptions& options,
           std::vector<Neighbour>& out, bool sorted = true);

// Neighbourhood sizes per pos index of `space` (see select_scales, normals.h): scale_selection.cpp.
// depth_levels (optional): the share of the seeds found on depth levels.
std::vector<std::uint16_t> scales(const Space& space, const NormalOptions& options,
                                  double* depth_levels = nullptr);

}  // namespace speclink::normals_detail
