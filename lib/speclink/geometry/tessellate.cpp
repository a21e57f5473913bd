#include "speclink/geometry/tessellate.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <glm/geometric.hpp>

#include "speclink/core/rng.h"

namespace speclink {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

glm::dvec3 to_world(const AnalyticShape& s, const glm::dvec3& y) {
  return s.linear() * y + s.offset();
}

}  // namespace

glm::dvec3 point_on(const AnalyticShape& shape, double u1, double u2) {
  glm::dvec3 y(0.0);
  switch (shape.kind()) {
    case AnalyticShape::Kind::kSphere: {
      const double z = 1.0 - 2.0 * u1, r = std::sqrt(std::max(0.0, 1.0 - z * z));
      y = {r * std::cos(kTwoPi * u2), r * std::sin(kTwoPi * u2), z};
      break;
    }
    case AnalyticShape::Kind::kQuad:
      y = {2.0 * u1 - 1.0, 2.0 * u2 - 1.0, 0.0};
      break;
    case AnalyticShape::Kind::kDisk: {
      const double r = std::sqrt(u1);
      y = {r * std::cos(kTwoPi * u2), r * std::sin(kTwoPi * u2), 0.0};
      break;
    }
    case AnalyticShape::Kind::kCylinder:
      y = {std::cos(kTwoPi * u1), std::sin(kTwoPi * u1), 2.0 * u2 - 1.0};
      break;
  }
  return to_world(shape, y);
}

TriangleMesh tessellate(const AnalyticShape& shape, int segments) {
  if (segments < 3) throw std::invalid_argument("tessellate: segments must be >= 3");
  TriangleMesh mesh;
  std::vector<glm::dvec3> local;
  // A (rows + 1) x (cols + 1) grid of local points; wrap joins the last column to the first.
  const auto grid = [&](int rows, int cols, bool wrap, auto&& at) {
    const int stride = wrap ? cols : cols + 1;
    for (int i = 0; i <= rows; ++i)
      for (int j = 0; j < stride; ++j) local.push_back(at(i, j));
    for (int i = 0; i < rows; ++i) {
      for (int j = 0; j < cols; ++j) {
        const std::uint32_t a = i * stride + j, b = i * stride + (j + 1) % stride,
                            c = (i + 1) * stride + j, d = (i + 1) * stride + (j + 1) % stride;
        mesh.triangles.push_back({a, b, d});
        mesh.triangles.push_back({a, d, c});
      }
    }
  };
  switch (shape.kind()) {
    case AnalyticShape::Kind::kSphere: {
      const int rings = std::max(2, segments / 2);
      grid(rings, segments, true, [&](int i, int j) {
        const double th = std::numbers::pi * (1.0 - double(i) / rings);  // south to north
        const double ph = kTwoPi * double(j) / segments;
        // The poles exactly (sin(pi) is 1.2e-16), so that the triangles collapsed there are
        // dropped rather than kept as needles.
        const double s = i == 0 || i == rings ? 0.0 : std::sin(th);
        const double z = i == 0 ? -1.0 : i == rings ? 1.0 : std::cos(th);
        return glm::dvec3(s * std::cos(ph), s * std::sin(ph), z);
      });
      break;
    }
    case AnalyticShape::Kind::kCylinder: {
      const int rows = std::max(1, segments / 8);
      grid(rows, segments, true, [&](int i, int j) {
        const double ph = kTwoPi * double(j) / segments;
        return glm::dvec3(std::cos(ph), std::sin(ph), -1.0 + 2.0 * double(i) / rows);
      });
      break;
    }
    case AnalyticShape::Kind::kQuad:
      grid(segments, segments, false, [&](int i, int j) {
        return glm::dvec3(-1.0 + 2.0 * double(j) / segments, -1.0 + 2.0 * double(i) / segments,
                          0.0);
      });
      break;
    case AnalyticShape::Kind::kDisk: {
      const int rings = std::max(1, segments / 4);
      grid(rings, segments, true, [&](int i, int j) {
        const double r = std::max(1e-6, double(i) / rings);  // a tiny inner ring, not a point
        const double ph = kTwoPi * double(j) / segments;
        return glm::dvec3(r * std::cos(ph), r * std::sin(ph), 0.0);
      });
      break;
    }
  }
  mesh.positions.reserve(local.size());
  mesh.normals.reserve(local.size());
  for (const glm::dvec3& y : local) {
    const glm::dvec3 p = to_world(shape, y);
    glm::dvec3 n;
    glm::dmat3 s;
    shape.normal_and_shape(p, n, s);
    mesh.positions.push_back(p);
    mesh.normals.push_back(n);
  }
  // A quad's texture coordinates are its (a, b), as AnalyticShape's normal map samples them.
  if (shape.kind() == AnalyticShape::Kind::kQuad)
    for (const glm::dvec3& y : local)
      mesh.texcoords.emplace_back(0.5 * (y.x + 1.0), 0.5 * (y.y + 1.0));
  // Wind every triangle counter-clockwise about its vertex normals.
  for (glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 w = glm::cross(mesh.positions[t.y] - mesh.positions[t.x],
                                    mesh.positions[t.z] - mesh.positions[t.x]);
    const glm::dvec3 n = mesh.normals[t.x] + mesh.normals[t.y] + mesh.normals[t.z];
    if (glm::dot(w, n) < 0.0) std::swap(t.y, t.z);
  }
  // Drop triangles collapsed at the sphere's poles.
  std::erase_if(mesh.triangles, [&](const glm::uvec3& t) {
    const glm::dvec3 w = glm::cross(mesh.positions[t.y] - mesh.positions[t.x],
                                    mesh.positions[t.z] - mesh.positions[t.x]);
    return glm::dot(w, w) == 0.0;
  });
  return mesh;
}

std::vector<glm::dvec3> sample_points(const AnalyticShape& shape, std::size_t n,
                                      std::uint64_t seed) {
  Rng rng(seed);
  std::vector<glm::dvec3> points;
  points.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double u1 = rng.uniform(), u2 = rng.uniform();
    points.push_back(point_on(shape, u1, u2));
  }
  return points;
}

}  // namespace speclink
