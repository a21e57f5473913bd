#include "speclink/cloud/orientation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/coincident.h"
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

// An edge of Prim's frontier; the queue pops the smallest (weight, to, from).
struct Edge {
  float weight;
  std::uint32_t to, from;
  bool operator>(const Edge& o) const {
    if (weight != o.weight) return weight > o.weight;
    if (to != o.to) return to > o.to;
    return from > o.from;
  }
};

// A point in no component (it has no normal).
constexpr std::uint32_t kNoComponent = ~std::uint32_t{0};

// Fills component_of, if given, with each point's component index (or kNoComponent).
template <class Access>
void orient_mst(const PointCloud& cloud, Access& a, const OrientOptions& options,
                const KdTree* tree, OrientReport& report,
                std::vector<std::uint32_t>* component_of = nullptr) {
  if (options.k < 1) throw std::invalid_argument("orient_normals: k must be at least 1");
  const std::size_t n = a.size();
  KdTree own;
  if (!tree) {
    own = KdTree(cloud.positions);
    tree = &own;
  }
  if (tree->size() != n) throw std::invalid_argument("orient_normals: tree size mismatch");
  NeighbourTable knn;
  tree->knn_self(options.k, SelfMatch::kExclude, knn);

  // The symmetric graph over points with a normal, as compressed rows.
  std::vector<std::uint32_t> degree(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!a.valid(i)) continue;
    for (std::uint32_t j : knn.indices(i)) {
      if (!a.valid(j)) continue;
      ++degree[i], ++degree[j];
    }
  }
  std::vector<std::size_t> offset(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) offset[i + 1] = offset[i] + degree[i];
  std::vector<std::uint32_t> adjacent(offset[n]);
  std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    if (!a.valid(i)) continue;
    for (std::uint32_t j : knn.indices(i)) {
      if (!a.valid(j)) continue;
      adjacent[fill[i]++] = j;
      adjacent[fill[j]++] = static_cast<std::uint32_t>(i);
    }
  }
  knn = NeighbourTable{};

  // Seeds in order of decreasing height.
  std::vector<std::uint32_t> by_height(n);
  std::iota(by_height.begin(), by_height.end(), 0u);
  std::sort(by_height.begin(), by_height.end(), [&](std::uint32_t x, std::uint32_t y) {
    const double zx = cloud.positions[x].z, zy = cloud.positions[y].z;
    return zx > zy || (zx == zy && x < y);
  });
  std::vector<char> visited(n, 0);
  if (component_of) component_of->assign(n, kNoComponent);
  std::priority_queue<Edge, std::vector<Edge>, std::greater<Edge>> frontier;
  auto push_edges = [&](std::uint32_t from) {
    const glm::dvec3 nf = a.normal(from);
    for (std::size_t e = offset[from]; e < offset[from + 1]; ++e) {
      const std::uint32_t to = adjacent[e];
      if (visited[to]) continue;
      const float w = float(1.0 - std::abs(glm::dot(nf, a.normal(to))));
      frontier.push(Edge{w, to, from});
    }
  };
  for (const std::uint32_t seed : by_height) {
    if (visited[seed] || !a.valid(seed)) continue;
    const auto component = static_cast<std::uint32_t>(report.components++);
    visited[seed] = 1;
    if (component_of) (*component_of)[seed] = component;
    face(a, seed, glm::dvec3(0.0, 0.0, 1.0), report);
    push_edges(seed);
    while (!frontier.empty()) {
      const Edge e = frontier.top();
      frontier.pop();
      if (visited[e.to]) continue;
      visited[e.to] = 1;
      if (component_of) (*component_of)[e.to] = component;
      if (glm::dot(a.normal(e.from), a.normal(e.to)) < 0.0) {
        a.flip(e.to);
        ++report.flipped;
      }
      push_edges(e.to);
    }
  }
}

// kMst, then each component flipped as a whole if sum n . (p - centroid) < 0 over it.
template <class Access>
void orient_outward(const PointCloud& cloud, Access& a, const OrientOptions& options,
                    const KdTree* tree, OrientReport& report) {
  const std::size_t n = a.size();
  std::vector<char> before(n, 0);  // sign bit of one nonzero component, to count net flips
  auto sign_of = [&a](std::size_t i) {
    const glm::dvec3 v = a.normal(i);
    return char(v.x != 0.0 ? v.x < 0.0 : v.y != 0.0 ? v.y < 0.0 : v.z < 0.0);
  };
  for (std::size_t i = 0; i < n; ++i)
    if (a.valid(i)) before[i] = sign_of(i);
  std::vector<std::uint32_t> component_of;
  orient_mst(cloud, a, options, tree, report, &component_of);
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
                     const KdTree* tree, OrientReport& report) {
  if (options.method == Method::kMst)
    orient_mst(cloud, a, options, tree, report);
  else
    orient_outward(cloud, a, options, tree, report);
}

// kMst and kOutward over the cloud's distinct positions (cloud/coincident.h): copies of a point
// would fill each other's neighbourhoods, cutting them off from the surface. Each position is
// represented by its first point with a normal; the other points there are then turned to it.
template <class Access>
void orient_graph(const PointCloud& cloud, Access& a, const OrientOptions& options,
                  const KdTree* tree, OrientReport& report) {
  if (options.k < 1) throw std::invalid_argument("orient_normals: k must be at least 1");
  if (tree && tree->size() != cloud.size())
    throw std::invalid_argument("orient_normals: tree size mismatch");
  const Coincident co = find_coincident(cloud.positions);
  if (co.all_distinct()) {
    orient_distinct(cloud, a, options, tree, report);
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
  orient_distinct(distinct, sub, options, nullptr, report);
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
OrientReport orient(const PointCloud& cloud, Access a, const OrientOptions& options,
                    const KdTree* tree) {
  if (a.size() != cloud.size())
    throw std::invalid_argument("orient_normals: " + std::to_string(a.size()) + " normals for " +
                                std::to_string(cloud.size()) + " points");
  OrientReport report;
  switch (options.method) {
    case Method::kNone:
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
      orient_graph(cloud, a, options, tree, report);
      break;
  }
  return report;
}

}  // namespace

std::string_view to_string(OrientOptions::Method method) {
  switch (method) {
    case Method::kNone:
      return "none";
    case Method::kSensor:
      return "sensor";
    case Method::kViewpoint:
      return "viewpoint";
    case Method::kMst:
      return "mst";
    case Method::kOutward:
      return "outward";
  }
  return "unknown";
}

bool knows_sensors(const PointCloud& cloud) {
  if (cloud.scans.empty()) return false;
  for (const Scan& s : cloud.scans)
    if (s.sensor.kind == Sensor::Kind::kNone) return false;
  return true;
}

OrientReport orient_normals(const PointCloud& cloud, SurfaceEstimates& estimates,
                            const OrientOptions& options, const KdTree* tree) {
  return orient(cloud, EstimateAccess{estimates}, options, tree);
}

OrientReport orient_normals(const PointCloud& cloud, std::span<glm::vec3> normals,
                            const OrientOptions& options, const KdTree* tree) {
  return orient(cloud, NormalAccess{normals}, options, tree);
}

}  // namespace speclink
