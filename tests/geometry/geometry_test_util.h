// Helpers shared by the geometry tests (the knife edge also by the connect and render tests).
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "speclink/cloud/surface_samples.h"
#include "speclink/geometry/splat_cloud.h"

namespace speclink::test {

class Rng {
 public:
  explicit Rng(std::uint32_t seed) : gen_(seed) {}
  double uniform(double lo = 0.0, double hi = 1.0) {
    return std::uniform_real_distribution<double>(lo, hi)(gen_);
  }
  glm::dvec3 unit() {
    std::normal_distribution<double> g;
    glm::dvec3 v;
    do v = {g(gen_), g(gen_), g(gen_)};
    while (glm::length(v) < 1e-6);
    return glm::normalize(v);
  }
  glm::dvec3 box(double h) { return {uniform(-h, h), uniform(-h, h), uniform(-h, h)}; }
  std::uint32_t index(std::uint32_t n) {
    return std::uniform_int_distribution<std::uint32_t>(0, n - 1)(gen_);
  }

 private:
  std::mt19937 gen_;
};

inline double max_abs(const glm::dmat3& m) {
  double r = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) r = std::max(r, std::abs(m[c][k]));
  return r;
}

// A unit vector orthogonal to n.
inline glm::dvec3 tangent_of(const glm::dvec3& n, const glm::dvec3& hint) {
  glm::dvec3 t = hint - n * glm::dot(hint, n);
  if (glm::length(t) < 1e-6)
    t = glm::cross(n, std::abs(n.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0));
  return glm::normalize(t);
}

// Unit sphere samples with exact outward normals and S = I - n n^T.
inline SplatCloud sphere_splats(std::size_t n, std::uint64_t seed,
                                const SplatOptions& options = {}) {
  std::vector<glm::dvec3> normals;
  const PointCloud cloud =
      sample_surface(Surface::sphere(1.0), n, 0.0, Density::kUniform, seed, &normals);
  std::vector<std::array<float, 6>> shapes(n);
  for (std::size_t i = 0; i < n; ++i) {
    const glm::dvec3 v = normals[i];
    shapes[i] = {float(1 - v.x * v.x), float(-v.x * v.y), float(-v.x * v.z),
                 float(1 - v.y * v.y), float(-v.y * v.z), float(1 - v.z * v.z)};
  }
  return SplatCloud::build(cloud.positions, normals, shapes, options);
}

// A knife edge as splats: two faces 2 x 1 at +-15 degrees from the plane z = 0, meeting at the
// edge x = z = 0 (along y) and opening towards -x, with exact outward normals (no curvature).
// Near the edge each face's disks overlap the other face's, so the blended shading normal of a
// hit there can point to the other side of the geometric normal (ns . ng < 0): thin features
// of real scans (ears, leaves, blades) do the same.
inline SplatCloud knife_edge_splats(SplatOptions::Surface surface) {
  const double b = 15.0 * std::numbers::pi / 180.0;
  const glm::dvec3 along_a(-std::cos(b), 0, std::sin(b)), along_b(-std::cos(b), 0, -std::sin(b));
  const glm::dvec3 normal_a(std::sin(b), 0, std::cos(b)), normal_b(std::sin(b), 0, -std::cos(b));
  std::vector<glm::dvec3> centres, normals;
  for (int i = 0; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) {
      centres.push_back(0.1 * i * along_a + glm::dvec3(0, 0.1 * j, 0));
      normals.push_back(normal_a);
      if (i == 0) continue;  // the edge row belongs to face a
      centres.push_back(0.1 * i * along_b + glm::dvec3(0, 0.1 * j + 0.05, 0));
      normals.push_back(normal_b);
    }
  SplatOptions options;
  options.surface = surface;
  return SplatCloud::build(centres, normals, {}, options);
}

}  // namespace speclink::test
