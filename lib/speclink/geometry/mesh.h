// Triangle meshes with optional per-vertex normals (docs/method.md section 1.3: "interpolated
// vertex normals: differentiate the barycentric blend and the normalization"). In a Scene they are
// Embree built-in triangles; every candidate hit is re-intersected in double here.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/cloud/point_cloud.h"
#include "speclink/geometry/hit_record.h"

namespace speclink {

struct TriangleMesh {
  std::vector<glm::dvec3> positions;
  std::vector<glm::uvec3> triangles;  // vertex indices, counter-clockwise about ng
  std::vector<glm::dvec3> normals;    // empty (flat shading) or one per vertex, any length > 0

  // Throws std::invalid_argument for an index out of range, a non-finite position, or a
  // normals array of the wrong size.
  void check() const;
};

// A mesh from a reader's output (io/ply.h read_ply(path, options, info, &triangles)): the
// cloud's positions and, if it has them, its normals as vertex normals.
TriangleMesh make_mesh(const PointCloud& cloud, std::vector<glm::uvec3> triangles);

// Smooth vertex normals: the area-weighted sum of the winding normals of the triangles around
// each vertex, normalized (zero for vertices of no or only degenerate triangles). Replaces
// mesh.normals.
void compute_vertex_normals(TriangleMesh& mesh);

// Double-precision intersection of triangle `prim` with the ray's line (Moller-Trumbore).
struct TriangleHit {
  double t = 0.0, u = 0.0, v = 0.0;  // p = (1 - u - v) p0 + u p1 + v p2
  bool inside = false;               // barycentrics in [0, 1] and t finite
};
TriangleHit intersect_triangle(const TriangleMesh& mesh, std::uint32_t prim, const Ray& ray);

// Nearest hit over all triangles by brute force (reference for tests; the Scene uses Embree).
std::optional<HitRecord> intersect_brute_force(const TriangleMesh& mesh, const Ray& ray);

// Fills p, ng, ns, dn_dp, prim_id of a hit on triangle `prim` at barycentrics (u, v) (which may
// lie slightly outside the triangle; the blend is extended linearly). ng is the winding normal,
// flipped to the side of the interpolated normal when there are vertex normals. Flat shading:
// ns = ng, dn_dp = 0. Degenerate (zero-area) triangles give zero normals.
void shade_triangle(const TriangleMesh& mesh, std::uint32_t prim, double u, double v,
                    HitRecord& hit);

}  // namespace speclink
