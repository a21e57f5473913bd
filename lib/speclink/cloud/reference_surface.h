// A triangle mesh as ground truth for raw scans: closest point, distance and interpolated
// normal (the Stanford zipper reconstruction against its range scans).
#pragma once

#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5), with its
// barycentric coordinates.
glm::dvec3 closest_on_triangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                               const glm::dvec3& c, glm::dvec3* barycentric = nullptr);

class ReferenceSurface {
 public:
  struct Closest {
    double distance;
    glm::dvec3 point;
    glm::dvec3 normal;  // area-weighted vertex normals interpolated at the point (unit)
    std::uint32_t triangle;
  };

  // Indexes the mesh in a uniform grid of cell size `reach`: queries are exact within reach.
  ReferenceSurface(std::vector<glm::dvec3> vertices, std::vector<glm::uvec3> triangles,
                   double reach);

  // The closest surface point within `reach`, or nothing.
  std::optional<Closest> closest(const glm::dvec3& p) const;
  // Distance to the surface, or `reach` when farther.
  double distance(const glm::dvec3& p) const;
  double reach() const { return cell_; }

 private:
  glm::ivec3 key(const glm::dvec3& p) const;
  static std::uint64_t hash(const glm::ivec3& k);

  std::vector<glm::dvec3> v_;
  std::vector<glm::uvec3> t_;
  std::vector<glm::dvec3> vertex_normal_;
  double cell_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> grid_;
};

}  // namespace speclink
