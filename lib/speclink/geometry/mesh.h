// Triangle meshes with optional per-vertex normals (docs/method.md section 1.3: "interpolated
// vertex normals: differentiate the barycentric blend and the normalization") and an optional
// tangent-space normal map (geometry/normal_map.h) sampled at per-vertex texture coordinates.
// In a Scene they are Embree built-in triangles; every candidate hit is re-intersected in
// double here.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/cloud/point_cloud.h"
#include "speclink/geometry/hit_record.h"

namespace speclink {

class NormalMap;

struct TriangleMesh {
  std::vector<glm::dvec3> positions;
  std::vector<glm::uvec3> triangles;  // vertex indices, counter-clockwise about ng
  std::vector<glm::dvec3> normals;    // empty (flat shading) or one per vertex, any length > 0
  std::vector<glm::dvec2> texcoords;  // empty or one per vertex (OBJ vt)
  // Set by set_normal_map: the map, and per vertex the direction of +s (the texture-area
  // weighted sum of its triangles' dp/ds; zero where every such triangle has no texture area).
  std::shared_ptr<const NormalMap> normal_map;
  std::vector<glm::dvec3> tangents;

  // Throws std::invalid_argument for an index out of range, a non-finite position or texture
  // coordinate, a normals, texcoords or tangents array of the wrong size, or a normal map
  // without texture coordinates and tangents.
  void check() const;
};

// Gives the mesh a normal map (nullptr removes it) and computes its tangents from the current
// positions and texture coordinates; call it after the last change to either. Throws
// std::invalid_argument if the mesh has no texture coordinates.
void set_normal_map(TriangleMesh& mesh, std::shared_ptr<const NormalMap> map);

// A mesh from a reader's output (io/ply.h read_ply(path, options, info, &triangles)): the
// cloud's positions and, if it has them, its normals as vertex normals.
TriangleMesh make_mesh(const PointCloud& cloud, std::vector<glm::uvec3> triangles);

// Smooth vertex normals: the area-weighted sum of the winding normals of the triangles around
// each vertex, normalized (zero for vertices of no or only degenerate triangles). Replaces
// mesh.normals. With `groups` (one id per vertex), vertices of equal id share the sum over all
// their triangles: copies of one position split for their texture coordinates stay smooth.
void compute_vertex_normals(TriangleMesh& mesh, std::span<const std::uint32_t> groups = {});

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
// ns = ng, dn_dp = 0. Degenerate (zero-area) triangles give zero normals. With a normal map,
// ns is the map's normal in the frame of the interpolated normal (or ng), the interpolated
// tangent and +t's side of the triangle's texture coordinates, and dn_dp its derivative; where
// that frame vanishes (no tangent) the map is left out.
void shade_triangle(const TriangleMesh& mesh, std::uint32_t prim, double u, double v,
                    HitRecord& hit);

}  // namespace speclink
