#include "speclink/cloud/reference_surface.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <glm/geometric.hpp>

namespace speclink {

glm::dvec3 closest_on_triangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                               const glm::dvec3& c, glm::dvec3* bary) {
  auto out = [&](double u, double v, double w) {
    if (bary) *bary = {u, v, w};
    return a * u + b * v + c * w;
  };
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return out(1, 0, 0);
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return out(0, 1, 0);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return out(1 - v, v, 0);
  }
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return out(0, 0, 1);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return out(1 - w, 0, w);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return out(0, 1 - w, w);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return out(1 - v - w, v, w);
}

ReferenceSurface::ReferenceSurface(std::vector<glm::dvec3> vertices,
                                   std::vector<glm::uvec3> triangles, double reach)
    : v_(std::move(vertices)), t_(std::move(triangles)), cell_(reach) {
  if (!(reach > 0)) throw std::invalid_argument("ReferenceSurface: reach must be positive");
  vertex_normal_.assign(v_.size(), glm::dvec3(0.0));
  for (std::uint32_t i = 0; i < t_.size(); ++i) {
    const glm::uvec3 t = t_[i];
    if (t.x >= v_.size() || t.y >= v_.size() || t.z >= v_.size())
      throw std::invalid_argument("ReferenceSurface: triangle index out of range");
    const glm::dvec3 a = v_[t.x], b = v_[t.y], c = v_[t.z];
    const glm::dvec3 area_normal = glm::cross(b - a, c - a);  // |.| = 2 area
    for (std::uint32_t k : {t.x, t.y, t.z}) vertex_normal_[k] += area_normal;
    const glm::ivec3 lo = key(glm::min(glm::min(a, b), c)), hi = key(glm::max(glm::max(a, b), c));
    for (int x = lo.x; x <= hi.x; ++x)
      for (int y = lo.y; y <= hi.y; ++y)
        for (int z = lo.z; z <= hi.z; ++z) grid_[hash({x, y, z})].push_back(i);
  }
  for (glm::dvec3& n : vertex_normal_) {
    const double len = glm::length(n);
    if (len > 0) n /= len;
  }
}

glm::ivec3 ReferenceSurface::key(const glm::dvec3& p) const {
  return glm::ivec3(glm::floor(p / cell_));
}

std::uint64_t ReferenceSurface::hash(const glm::ivec3& k) {
  return (std::uint64_t(std::uint32_t(k.x)) * 73856093u) ^
         (std::uint64_t(std::uint32_t(k.y)) * 19349663u << 21) ^
         (std::uint64_t(std::uint32_t(k.z)) * 83492791u << 42);
}

std::optional<ReferenceSurface::Closest> ReferenceSurface::closest(const glm::dvec3& p) const {
  std::optional<Closest> best;
  double best_d = cell_;
  const glm::ivec3 k = key(p);
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z) {
        const auto it = grid_.find(hash(k + glm::ivec3(x, y, z)));
        if (it == grid_.end()) continue;
        for (std::uint32_t i : it->second) {
          const glm::uvec3 t = t_[i];
          glm::dvec3 bary;
          const glm::dvec3 q = closest_on_triangle(p, v_[t.x], v_[t.y], v_[t.z], &bary);
          const double d = glm::length(p - q);
          if (d >= best_d) continue;
          best_d = d;
          glm::dvec3 n = bary.x * vertex_normal_[t.x] + bary.y * vertex_normal_[t.y] +
                         bary.z * vertex_normal_[t.z];
          const double len = glm::length(n);
          if (len > 0) n /= len;
          best = Closest{d, q, n, i};
        }
      }
  return best;
}

double ReferenceSurface::distance(const glm::dvec3& p) const {
  const auto c = closest(p);
  return c ? c->distance : cell_;
}

}  // namespace speclink
