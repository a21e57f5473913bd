#include "speclink/cloud/orientation.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/parallel_sort.h>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <glm/vec4.hpp>

#include "speclink/cloud/coincident.h"
#include "speclink/cloud/kd_tree.h"
#include "speclink/core/morton.h"
#include "speclink/core/parallel.h"

namespace speclink {
namespace {

using Method = OrientOptions::Method;

// Normal access and flipping for the two kinds of input.
struct EstimateAccess {
  SurfaceEstimates& e;
  std::size_t size() const { return e.size(); }
  bool valid(std::size_t i) const { return has_normal(e.status[i]); }
  glm::dvec3 normal(std::size_t i) const { return glm::dvec3(e.normal[i]); }
  void flip(std::size_t i) { e.flip(i); }
};

struct NormalAccess {
  std::span<glm::vec3> n;
  std::size_t size() const { return n.size(); }
  bool valid(std::size_t i) const {
    const glm::vec3& v = n[i];
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) &&
           (v.x != 0.0f || v.y != 0.0f || v.z != 0.0f);
  }
  glm::dvec3 normal(std::size_t i) const { return glm::dvec3(n[i]); }
  void flip(std::size_t i) { n[i] = -n[i]; }
};

// The points idx[0..) of another access.
template <class Access>
struct SubsetAccess {
  Access& a;
  const std::vector<std::uint32_t>& idx;
  std::size_t size() const { return idx.size(); }
  bool valid(std::size_t i) const { return a.valid(idx[i]); }
  glm::dvec3 normal(std::size_t i) const { return a.normal(idx[i]); }
  void flip(std::size_t i) { a.flip(idx[i]); }
};

// Turns normal i towards `towards` (a direction): flips when n . towards < 0.
template <class Access>
void face(Access& a, std::size_t i, const glm::dvec3& towards, OrientReport& report) {
  const double d = glm::dot(a.normal(i), towards);
  if (d < 0.0) {
    a.flip(i);
    ++report.flipped;
  } else if (!(d > 0.0)) {
    ++report.unoriented;
  }
}

template <class Access>
void orient_sensor(const PointCloud& cloud, Access& a, OrientReport& report) {
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a.valid(i)) continue;
    const std::size_t s = cloud.scan_index(i);
    if (s >= cloud.scans.size()) {
      ++report.unoriented;
      continue;
    }
    const Sensor& sensor = cloud.scans[s].sensor;
    switch (sensor.kind) {
      case Sensor::Kind::kPoint:
        face(a, i, sensor.origin - cloud.positions[i], report);
        break;
      case Sensor::Kind::kDirection:
        face(a, i, sensor.direction, report);
        break;
      case Sensor::Kind::kNone:
        ++report.unoriented;
        break;
    }
  }
}

// A point in no component (it has no normal).
constexpr std::uint32_t kNoComponent = ~std::uint32_t{0};

// Union-find over points, with path halving and union by size.
class Components {
 public:
  explicit Components(std::size_t n) : parent_(n), size_(n, 1) {
    std::iota(parent_.begin(), parent_.end(), 0u);
  }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  bool join(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a == b) return false;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
    return true;
  }

 private:
  std::vector<std::uint32_t> parent_, size_;
};

// Fills component_of, if given, with each point's component index (or kNoComponent).
//
// The minimum spanning forest of the symmetric kNN graph over the points with a normal (edge
// weight 1 - |n_i . n_j|) by Kruskal: edges sorted by (weight, index) in parallel, joined with
// union-find; then from the highest point of each component (ties: lowest index), whose normal
// is turned to +z, each normal is turned to its parent's along the forest. Any minimum spanning
// forest orients like Prim's; equal weights go to the lower edge index, so the result is
// deterministic. The work runs on copies in space-filling-curve order (neighbours near in
// memory); only the flips reach the access.
template <class Access>
void orient_mst(const PointCloud& cloud, Access& a, const OrientOptions& options,
                OrientReport& report, std::vector<std::uint32_t>* component_of = nullptr) {
  if (options.k < 1) throw std::invalid_argument("orient_normals: k must be at least 1");
  const std::size_t n = a.size();
  if (component_of) component_of->assign(n, kNoComponent);
  // The points with a normal, in Morton order: original index, position, normal.
  std::vector<std::uint32_t> order;
  {
    const std::vector<std::uint32_t> all = morton_order(cloud.positions);
    order.reserve(n);
    for (std::uint32_t i : all)
      if (a.valid(i)) order.push_back(i);
  }
  const std::size_t m = order.size();
  if (m == 0) return;
  std::vector<glm::dvec3> pos(m);
  std::vector<glm::vec3> normal(m);
  parallel_for(m, 4096, [&](std::size_t begin, std::size_t end) {
    for (std::size_t s = begin; s < end; ++s) {
      pos[s] = cloud.positions[order[s]];
      normal[s] = glm::vec3(a.normal(order[s]));
    }
  });
  NeighbourTable knn;
  KdTree(pos).knn_self(options.k, SelfMatch::kExclude, knn);

  // Edges s -> t, each pair once: kept from s when s < t or when t does not list s. Counted,
  // then written, per block (deterministic order).
  constexpr std::size_t kBlock = 4096;
  const std::size_t blocks = (m + kBlock - 1) / kBlock;
  std::vector<std::size_t> block_edges(blocks + 1, 0);
  auto keeps = [&](std::size_t s, std::uint32_t t) {
    if (s < t) return true;
    for (std::uint32_t back : knn.indices(t))
      if (back == s) return false;
    return true;
  };
  parallel_for(m, kBlock, [&](std::size_t begin, std::size_t end) {
    std::size_t count = 0;
    for (std::size_t s = begin; s < end; ++s)
      for (std::uint32_t t : knn.indices(s)) count += keeps(s, t);
    block_edges[begin / kBlock + 1] = count;
  });
  for (std::size_t b = 0; b < blocks; ++b) block_edges[b + 1] += block_edges[b];
  const std::size_t edges = block_edges[blocks];
  if (edges >= (std::uint64_t(1) << 32))
    throw std::invalid_argument("orient_normals: too many graph edges");
  std::vector<std::uint32_t> from(edges), to(edges);
  std::vector<std::uint64_t> by_weight(edges);  // weight bits << 32 | edge
  parallel_for(m, kBlock, [&](std::size_t begin, std::size_t end) {
    std::size_t e = block_edges[begin / kBlock];
    for (std::size_t s = begin; s < end; ++s) {
      for (std::uint32_t t : knn.indices(s)) {
        if (!keeps(s, t)) continue;
        const float w = std::max(0.0f, 1.0f - std::abs(glm::dot(normal[s], normal[t])));
        from[e] = static_cast<std::uint32_t>(s);
        to[e] = t;
        by_weight[e] = std::uint64_t(std::bit_cast<std::uint32_t>(w)) << 32 | e;
        ++e;
      }
    }
  });
  knn = NeighbourTable{};
  tbb::parallel_sort(by_weight.begin(), by_weight.end());

  // The forest, as compressed rows of neighbours.
  Components sets(m);
  std::vector<std::uint32_t> forest;  // pairs
  forest.reserve(2 * m);
  for (const std::uint64_t key : by_weight) {
    const std::uint32_t e = std::uint32_t(key);
    if (sets.join(from[e], to[e])) forest.insert(forest.end(), {from[e], to[e]});
  }
  by_weight = {}, from = {}, to = {};
  std::vector<std::uint32_t> offset(m + 1, 0);
  for (std::uint32_t v : forest) ++offset[v + 1];
  for (std::size_t s = 0; s < m; ++s) offset[s + 1] += offset[s];
  std::vector<std::uint32_t> adjacent(forest.size());
  {
    std::vector<std::uint32_t> fill(offset.begin(), offset.end() - 1);
    for (std::size_t e = 0; e < forest.size(); e += 2) {
      adjacent[fill[forest[e]]++] = forest[e + 1];
      adjacent[fill[forest[e + 1]]++] = forest[e];
    }
  }

  // Seeds in order of decreasing height; each component oriented from its first.
  std::vector<std::uint32_t> by_height(m);
  std::iota(by_height.begin(), by_height.end(), 0u);
  tbb::parallel_sort(by_height.begin(), by_height.end(), [&](std::uint32_t x, std::uint32_t y) {
    return pos[x].z > pos[y].z || (pos[x].z == pos[y].z && order[x] < order[y]);
  });
  std::vector<char> visited(m, 0), flip(m, 0);
  std::vector<std::uint32_t> queue;
  queue.reserve(m);
  for (const std::uint32_t seed : by_height) {
    if (visited[seed]) continue;
    const auto component = static_cast<std::uint32_t>(report.components++);
    visited[seed] = 1;
    if (component_of) (*component_of)[order[seed]] = component;
    if (normal[seed].z < 0.0f) {
      flip[seed] = 1;
      normal[seed] = -normal[seed];
    } else if (!(normal[seed].z > 0.0f)) {
      ++report.unoriented;
    }
    queue.assign(1, seed);
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const std::uint32_t p = queue[q];
      for (std::uint32_t e = offset[p]; e < offset[p + 1]; ++e) {
        const std::uint32_t c = adjacent[e];
        if (visited[c]) continue;
        visited[c] = 1;
        if (component_of) (*component_of)[order[c]] = component;
        if (glm::dot(normal[p], normal[c]) < 0.0f) {
          flip[c] = 1;
          normal[c] = -normal[c];
        }
        queue.push_back(c);
      }
    }
  }
  for (std::size_t s = 0; s < m; ++s)
    if (flip[s]) a.flip(order[s]), ++report.flipped;
}

// kMst, then each component flipped as a whole if sum n . (p - centroid) < 0 over it.
template <class Access>
void orient_outward(const PointCloud& cloud, Access& a, const OrientOptions& options,
                    OrientReport& report) {
  const std::size_t n = a.size();
  std::vector<char> before(n, 0);  // sign bit of one nonzero component, to count net flips
  auto sign_of = [&a](std::size_t i) {
    const glm::dvec3 v = a.normal(i);
    return char(v.x != 0.0 ? v.x < 0.0 : v.y != 0.0 ? v.y < 0.0 : v.z < 0.0);
  };
  for (std::size_t i = 0; i < n; ++i)
    if (a.valid(i)) before[i] = sign_of(i);
  std::vector<std::uint32_t> component_of;
  orient_mst(cloud, a, options, report, &component_of);
  std::vector<glm::dvec3> centroid(report.components, glm::dvec3(0.0));
  std::vector<std::size_t> count(report.components, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (component_of[i] == kNoComponent) continue;
    centroid[component_of[i]] += cloud.positions[i];
    ++count[component_of[i]];
  }
  for (std::size_t c = 0; c < centroid.size(); ++c) centroid[c] /= double(count[c]);
  std::vector<double> balance(report.components, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = component_of[i];
    if (c != kNoComponent) balance[c] += glm::dot(a.normal(i), cloud.positions[i] - centroid[c]);
  }
  report.flipped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t c = component_of[i];
    if (c == kNoComponent) continue;
    if (balance[c] < 0.0) a.flip(i);
    report.flipped += sign_of(i) != before[i];
  }
}

template <class Access>
void orient_distinct(const PointCloud& cloud, Access& a, const OrientOptions& options,
                     OrientReport& report) {
  if (options.method == Method::kMst)
    orient_mst(cloud, a, options, report);
  else
    orient_outward(cloud, a, options, report);
}

// kMst and kOutward over the cloud's distinct positions (cloud/coincident.h): copies of a point
// would fill each other's neighbourhoods, cutting them off from the surface. Each position is
// represented by its first point with a normal; the other points there are then turned to it.
template <class Access>
void orient_graph(const PointCloud& cloud, Access& a, const OrientOptions& options,
                  OrientReport& report) {
  if (options.k < 1) throw std::invalid_argument("orient_normals: k must be at least 1");
  const Coincident co = find_coincident(cloud.positions);
  if (co.all_distinct()) {
    orient_distinct(cloud, a, options, report);
    return;
  }
  std::vector<std::uint32_t> rep(co.first);
  std::vector<char> has_valid(co.positions(), 0);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::uint32_t e = co.position_of[i];
    if (!has_valid[e] && a.valid(i)) has_valid[e] = 1, rep[e] = static_cast<std::uint32_t>(i);
  }
  PointCloud distinct;
  distinct.positions.resize(rep.size());
  for (std::size_t e = 0; e < rep.size(); ++e) distinct.positions[e] = cloud.positions[rep[e]];
  SubsetAccess<Access> sub{a, rep};
  orient_distinct(distinct, sub, options, report);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::uint32_t r = rep[co.position_of[i]];
    if (r == i || !a.valid(i) || !a.valid(r)) continue;
    if (glm::dot(a.normal(i), a.normal(r)) < 0.0) {
      a.flip(i);
      ++report.flipped;
    }
  }
}

template <class Access>
OrientReport orient(const PointCloud& cloud, Access a, OrientOptions options) {
  if (a.size() != cloud.size())
    throw std::invalid_argument("orient_normals: " + std::to_string(a.size()) + " normals for " +
                                std::to_string(cloud.size()) + " points");
  OrientReport report;
  if (options.method == Method::kAuto) {
    if (knows_sensors(cloud)) {
      options.method = Method::kSensor;
    } else {
      // The test in the file's frame: positions by the affine map, normals by the inverse
      // transpose of its linear part.
      const glm::dmat4& m = options.file_from_cloud;
      const bool identity = m == glm::dmat4(1.0);
      const glm::dmat3 normal_map = glm::transpose(glm::inverse(glm::dmat3(m)));
      PointCloud in_file;
      if (!identity) {
        in_file.positions.resize(cloud.size());
        for (std::size_t i = 0; i < cloud.size(); ++i)
          in_file.positions[i] = glm::dvec3(m * glm::dvec4(cloud.positions[i], 1.0));
      }
      std::vector<glm::vec3> normals(a.size(), glm::vec3(0.0f));
      for (std::size_t i = 0; i < a.size(); ++i)
        if (a.valid(i)) normals[i] = glm::vec3(identity ? a.normal(i) : normal_map * a.normal(i));
      report.view = camera_view(identity ? cloud : in_file, normals);
      options.method = report.view->is_camera() ? Method::kViewpoint : Method::kOutward;
      options.viewpoint = glm::dvec3(glm::inverse(m) * glm::dvec4(0.0, 0.0, 0.0, 1.0));
    }
  }
  report.used = options.method;
  switch (options.method) {
    case Method::kNone:
    case Method::kAuto:
      break;
    case Method::kSensor:
      orient_sensor(cloud, a, report);
      break;
    case Method::kViewpoint:
      for (std::size_t i = 0; i < a.size(); ++i)
        if (a.valid(i)) face(a, i, options.viewpoint - cloud.positions[i], report);
      break;
    case Method::kMst:
    case Method::kOutward:
      orient_graph(cloud, a, options, report);
      break;
  }
  return report;
}

}  // namespace

bool knows_sensors(const PointCloud& cloud) {
  if (cloud.scans.empty()) return false;
  for (const Scan& s : cloud.scans)
    if (s.sensor.kind == Sensor::Kind::kNone) return false;
  return true;
}

OrientReport orient_normals(const PointCloud& cloud, SurfaceEstimates& estimates,
                            const OrientOptions& options) {
  return orient(cloud, EstimateAccess{estimates}, options);
}

OrientReport orient_normals(const PointCloud& cloud, std::span<glm::vec3> normals,
                            const OrientOptions& options) {
  return orient(cloud, NormalAccess{normals}, options);
}

}  // namespace speclink
