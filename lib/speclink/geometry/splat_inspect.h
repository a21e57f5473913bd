// What tests and benchmarks check of a SplatCloud's private layout (geometry/splat_layout.h):
// cluster rows, BVH boxes, the float pre-tests. Plain copies, returned by functions defined in
// the splat sources, so that no caller compiles the layout's kernels (those that mirror a
// kernel call the kernel itself).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink::splat_inspect {

// Splats kClusterSize c ... kClusterSize c + cluster_size(c) - 1 form cluster c (a leaf of the
// median-split k-d tree that orders them); BVH nodes have kBvhWidth children.
inline constexpr std::size_t kClusterSize = 8;
inline constexpr std::size_t kBvhWidth = 8;
inline constexpr std::int32_t kNoChild = std::numeric_limits<std::int32_t>::min();

std::size_t cluster_count(const SplatCloud& s);
std::size_t cluster_size(const SplatCloud& s, std::size_t c);
// Cluster c's neighbour row, decoded: every cluster (c included) holding a splat that overlaps
// one of c's, sorted. row_lines: the 64-byte lines the stored row spans.
std::vector<std::uint32_t> neighbours(const SplatCloud& s, std::size_t c);
std::size_t row_lines(const SplatCloud& s, std::size_t c);
// Hits on cluster c are shaded from the clusters their ray tested (every splat of its row thin).
bool shade_tested(const SplatCloud& s, std::size_t c);
// Sheet thickness <= kThinSheet radii: the splat's box holds its sheet within its ball.
bool thin(const SplatCloud& s, std::size_t i);
// Every array of the layout is aligned for its type.
bool aligned(const SplatCloud& s);

// The point the float copies are relative to (the centres' bounding-box centre).
glm::dvec3 origin(const SplatCloud& s);
// The disk the exact test intersects: origin + the cluster's float centre offset, its float
// normal (as stored, unit to float precision) and radius.
struct Disk {
  glm::dvec3 centre{0.0}, normal{0.0};
  double radius = 0.0;
};
Disk disk(const SplatCloud& s, std::size_t i);

// The BVH, node 0 the root: child k's box relative to origin() (empty: lo > hi), child >= 0 a
// node, < 0 the cluster ~child, or kNoChild.
struct Node {
  std::array<glm::vec3, kBvhWidth> lo, hi;
  std::array<std::int32_t, kBvhWidth> child;
};
std::vector<Node> bvh(const SplatCloud& s);

// The traversal's float pre-test of splat i against the ray with tfar (conservative: false only
// if hit_splat(i, ray, t) is empty for every t <= tfar), and the same for every splat of
// cluster c at once (bit k for splat kClusterSize c + k).
bool may_hit(const SplatCloud& s, std::size_t i, const Ray& ray, float tfar);
unsigned may_hit_cluster(const SplatCloud& s, std::size_t c, const Ray& ray, float tfar);

}  // namespace speclink::splat_inspect
