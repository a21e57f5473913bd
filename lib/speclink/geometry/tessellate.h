// Analytic shapes turned into the other two representations, for comparing backends on the same
// surface (tests, benchmarks, `speclink connect` scenes): triangle meshes with exact vertex
// normals, and point samples (the raw input of the point-cloud pipeline, without normals).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/geometry/analytic.h"
#include "speclink/geometry/mesh.h"

namespace speclink {

// A point of `shape` from two uniform numbers in [0, 1): uniform over the canonical local
// shape (area-uniform for spheres, quads, disks and cylinders under similarity maps).
glm::dvec3 point_on(const AnalyticShape& shape, double u1, double u2);

// A mesh of the shape with `segments` divisions around (sphere: latitude-longitude grid with
// segments / 2 rings; cylinder: segments around, max(1, segments / 8) along the axis; quad:
// segments x segments; disk: a fan of rings), every vertex on the surface with its exact
// normal, wound counter-clockwise about it (a quad's with its texture coordinates (a, b) of
// corner + a e1 + b e2, so that a normal map reads the same on both). segments >= 3 (else
// std::invalid_argument). A quad's normal map is not carried over (set_normal_map does it).
TriangleMesh tessellate(const AnalyticShape& shape, int segments);

// n points of the shape, area-uniform on the canonical shape (deterministic for a seed).
std::vector<glm::dvec3> sample_points(const AnalyticShape& shape, std::size_t n,
                                      std::uint64_t seed);

}  // namespace speclink
