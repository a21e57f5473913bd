#include "speclink/cloud/hole_fill.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/shape_from_normals.h"
#include "speclink/core/error.h"
#include "speclink/io/pcl_module.h"

namespace speclink {
namespace {

template <class T>
void append_vector(std::vector<T>& a, const std::vector<T>& b) {
  a.insert(a.end(), b.begin(), b.end());
}

std::uint32_t find_root(std::vector<std::uint32_t>& parent, std::uint32_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

void append(SurfaceEstimates& a, const SurfaceEstimates& b) {
  if (b.size() == 0) return;
  if (a.size() == 0) {
    a = b;
    return;
  }
  if (a.method != b.method || a.has_curvature() != b.has_curvature())
    throw std::invalid_argument("append: the estimates differ in method or curvature");
  append_vector(a.normal, b.normal);
  append_vector(a.variation, b.variation);
  append_vector(a.k1, b.k1);
  append_vector(a.k2, b.k2);
  append_vector(a.dir1, b.dir1);
  append_vector(a.shape, b.shape);
  append_vector(a.status, b.status);
  append_vector(a.k_used, b.k_used);
}

void append(PointCloud& cloud, SurfaceEstimates& estimates, const HoleFill& fill) {
  if (estimates.size() != cloud.size())
    throw std::invalid_argument("append: " + std::to_string(estimates.size()) + " estimates for " +
                                std::to_string(cloud.size()) + " points");
  if (!cloud.scans.empty() && cloud.scans.size() >= 65535)
    throw std::invalid_argument("append: the cloud has no scan index left for the fill");
  append(estimates, fill.estimates);
  const std::size_t before = cloud.size();
  append_vector(cloud.positions, fill.positions);
  if (cloud.has_normals()) append_vector(cloud.normals, fill.estimates.normal);
  for (Channel& c : cloud.channels) c.values.resize(cloud.size(), 0.0);
  if (!cloud.scans.empty()) {
    cloud.scan_of_point.resize(before, 0);  // materialized if there was one scan
    cloud.scan_of_point.resize(cloud.size(), std::uint16_t(cloud.scans.size()));
    cloud.scans.push_back({"fill_holes", Sensor{}, fill.size()});
  }
}

HoleFill fill_holes(const PointCloud& cloud, const SurfaceEstimates& estimates,
                    const HoleFillOptions& options) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point start = Clock::now();
  if (estimates.size() != cloud.size())
    throw std::invalid_argument("fill_holes: " + std::to_string(estimates.size()) +
                                " estimates for " + std::to_string(cloud.size()) + " points");
  if (options.depth != 0 && (options.depth < 1 || options.depth > 12))
    throw std::invalid_argument("fill_holes: depth must be 0 (automatic) or in [1, 12]");
  if (!(options.gap > 0.0)) throw std::invalid_argument("fill_holes: gap must be positive");
  if (options.k < 3) throw std::invalid_argument("fill_holes: k must be at least 3");

  std::vector<glm::dvec3> points;
  std::vector<glm::dvec3> normals;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!has_normal(estimates.status[i])) continue;
    points.push_back(cloud.positions[i]);
    normals.push_back(glm::dvec3(estimates.normal[i]));
  }
  if (points.size() < 16)
    throw std::invalid_argument("fill_holes: " + std::to_string(points.size()) +
                                " points have a normal, expected at least 16");
  glm::dvec3 lo = points[0], hi = points[0];
  for (const glm::dvec3& p : points) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const glm::dvec3 centre = 0.5 * (lo + hi);
  const KdTree tree(points);

  HoleFill fill;
  // Spacing a: the median distance to the 8th neighbour over up to 20,000 points, over 1.5
  // (a square grid of pitch a has its 8th neighbour at 1.41 a, uniform random samples at 1.6 a).
  {
    const std::size_t stride = std::max<std::size_t>(1, points.size() / 20000);
    std::vector<glm::dvec3> sample;
    for (std::size_t i = 0; i < points.size(); i += stride) sample.push_back(points[i]);
    NeighbourTable table;
    tree.knn_batch(sample, 9, table);
    std::vector<float> d8;
    for (std::size_t r = 0; r < table.rows(); ++r)
      if (table.count[r] == 9) d8.push_back(std::sqrt(table.dist2s(r)[8]));
    if (d8.empty()) throw std::invalid_argument("fill_holes: cannot measure the cloud's spacing");
    std::nth_element(d8.begin(), d8.begin() + d8.size() / 2, d8.end());
    fill.spacing = d8[d8.size() / 2] / 1.5;
  }
  const double a = fill.spacing;
  if (!(a > 0.0))
    throw std::invalid_argument("fill_holes: the cloud's points coincide (spacing 0)");
  // Poisson's cube: kScale times the cloud's bounding cube (PCL's default 1.1 clips the surface
  // that closes a hole at the edge of the box, like the bunny's bottom).
  constexpr double kScale = 1.6;
  const double extent = kScale * std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  const int automatic = std::clamp(int(std::ceil(std::log2(extent / (3.0 * a)))), 5, 10);
  fill.depth = options.depth == 0 ? automatic : std::min(options.depth, automatic + 2);

  // The Poisson surface, in float coordinates about the centre.
  const pcl_module::Api& pcl = pcl_module::api("filling holes (Poisson reconstruction)");
  std::vector<float> input(6 * points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const glm::dvec3 p = points[i] - centre;
    for (int c = 0; c < 3; ++c) {
      input[6 * i + c] = float(p[c]);
      input[6 * i + 3 + c] = float(normals[i][c]);
    }
  }
  pcl_module::PoissonMesh mesh;
  if (const std::string e = pcl.poisson(input.data(), points.size(), fill.depth,
                                        options.threads > 0 ? options.threads : 0,  // 0: all cores
                                        float(kScale), mesh);
      !e.empty())
    throw Error(e);
  const std::size_t nv = mesh.vertices.size() / 3;
  std::vector<glm::dvec3> vertex(nv);
  for (std::size_t i = 0; i < nv; ++i)
    vertex[i] = centre + glm::dvec3(mesh.vertices[3 * i], mesh.vertices[3 * i + 1],
                                    mesh.vertices[3 * i + 2]);
  std::vector<glm::uvec3> triangles(mesh.triangles.size() / 3);
  for (std::size_t t = 0; t < triangles.size(); ++t)
    triangles[t] = {mesh.triangles[3 * t], mesh.triangles[3 * t + 1], mesh.triangles[3 * t + 2]};
  fill.mesh_vertices = nv;
  fill.mesh_triangles = triangles.size();

  // Area-weighted vertex normals, and connected components of the mesh.
  std::vector<glm::dvec3> vertex_normal(nv, glm::dvec3(0.0));
  std::vector<std::uint32_t> parent(nv);
  std::iota(parent.begin(), parent.end(), 0u);
  for (const glm::uvec3& t : triangles) {
    const glm::dvec3 n = glm::cross(vertex[t.y] - vertex[t.x], vertex[t.z] - vertex[t.x]);
    for (int c = 0; c < 3; ++c) vertex_normal[t[c]] += n;
    const std::uint32_t r0 = find_root(parent, t.x);
    parent[find_root(parent, t.y)] = r0;
    parent[find_root(parent, t.z)] = r0;
  }
  std::vector<double> vertex_distance(nv, 0.0);
  {
    NeighbourTable nearest;
    tree.knn_batch(vertex, 1, nearest);
    // Orientation: the mesh's winding against the cloud's normals where the two meet; and the
    // components that meet the cloud (Poisson can leave small closed blobs in empty space).
    double vote = 0.0;
    std::vector<std::uint8_t> touches(nv, 0);
    for (std::size_t i = 0; i < nv; ++i) {
      vertex_distance[i] = std::sqrt(double(nearest.dist2s(i)[0]));
      if (vertex_distance[i] > 2.0 * a) continue;
      touches[find_root(parent, std::uint32_t(i))] = 1;
      const double len = glm::length(vertex_normal[i]);
      if (len > 0.0) vote += glm::dot(vertex_normal[i], normals[nearest.indices(i)[0]]) / len;
    }
    const double sign = vote < 0.0 ? -1.0 : 1.0;
    for (std::size_t i = 0; i < nv; ++i) {
      const double len = glm::length(vertex_normal[i]);
      vertex_normal[i] = len > 0.0 ? sign * vertex_normal[i] / len : glm::dvec3(0.0);
      if (!touches[find_root(parent, std::uint32_t(i))]) vertex_normal[i] = glm::dvec3(0.0);
    }
  }

  // Samples on a barycentric lattice finer than pitch / 2, one kept per cell of a grid (the one
  // nearest the cell's centre), on triangles not entirely near the cloud.
  struct Best {
    glm::dvec3 p, n;
    double d2;
  };
  std::unordered_map<std::uint64_t, Best> cells;
  // The grid's pitch is the spacing, or 2^-20 of the cube if that is coarser (Poisson's cells
  // are at least 2^-10 of it), so that cell coordinates fit 21 bits.
  const double pitch = std::max(a, extent * 0x1p-20);
  const glm::dvec3 origin = centre - glm::dvec3(0.5 * extent + pitch);
  const double gap = options.gap * a;
  for (const glm::uvec3& t : triangles) {
    const glm::dvec3 p0 = vertex[t.x], p1 = vertex[t.y], p2 = vertex[t.z];
    const glm::dvec3 n0 = vertex_normal[t.x], n1 = vertex_normal[t.y], n2 = vertex_normal[t.z];
    if (n0 == glm::dvec3(0.0) || n1 == glm::dvec3(0.0) || n2 == glm::dvec3(0.0)) continue;
    const double edge =
        std::max({glm::length(p1 - p0), glm::length(p2 - p1), glm::length(p0 - p2)});
    // Every point of the triangle is within `edge` of each vertex.
    const double dmin =
        std::min({vertex_distance[t.x], vertex_distance[t.y], vertex_distance[t.z]});
    if (dmin + edge <= gap) continue;
    const int m = std::clamp(int(std::ceil(edge / (0.5 * pitch))), 1, 64);
    for (int i = 0; i <= m; ++i)
      for (int j = 0; i + j <= m; ++j) {
        const double u = double(i) / m, v = double(j) / m, w = 1.0 - u - v;
        const glm::dvec3 p = w * p0 + u * p1 + v * p2;
        const glm::dvec3 g = (p - origin) / pitch;  // in [0, 2^20 + 2): Poisson's cube
        const glm::dvec3 cell = glm::floor(g);
        const std::uint64_t key =
            std::uint64_t(cell.x) | std::uint64_t(cell.y) << 21 | std::uint64_t(cell.z) << 42;
        const glm::dvec3 off = g - cell - 0.5;
        const double d2 = glm::dot(off, off);
        auto [it, inserted] = cells.try_emplace(key, Best{p, glm::dvec3(0.0), d2});
        if (inserted || d2 < it->second.d2) {
          const glm::dvec3 n = w * n0 + u * n1 + v * n2;
          it->second = Best{p, n, d2};
        }
      }
  }
  std::vector<std::pair<std::uint64_t, Best>> kept(cells.begin(), cells.end());
  std::sort(kept.begin(), kept.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });  // deterministic
  std::vector<glm::dvec3> candidates(kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) candidates[i] = kept[i].second.p;
  NeighbourTable nearest;
  tree.knn_batch(candidates, 1, nearest);
  std::vector<glm::vec3> fill_normals;
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const double len = glm::length(kept[i].second.n);
    if (std::sqrt(double(nearest.dist2s(i)[0])) <= gap || !(len > 0.0)) continue;
    fill.positions.push_back(kept[i].second.p);
    fill_normals.push_back(glm::vec3(kept[i].second.n / len));
  }

  if (!fill.positions.empty()) {
    PointCloud fill_cloud;
    fill_cloud.positions = fill.positions;
    ShapeFromNormalsOptions so;
    so.k = options.k;
    fill.estimates = shape_from_normals(fill_cloud, fill_normals, so);
    if (!estimates.has_curvature()) {  // match the cloud's estimates, so that they append
      fill.estimates.method = estimates.method;
      fill.estimates.k1.clear();
      fill.estimates.k2.clear();
      fill.estimates.dir1.clear();
      fill.estimates.shape.clear();
    }
  }
  fill.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return fill;
}

}  // namespace speclink
