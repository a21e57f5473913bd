// The one record every geometry backend returns and the only thing the solver and renderer see
// (docs/architecture.md; docs/method.md sections 1.1 and 1.3: intersection, normal, normal
// derivative).
//
// SIGN CONVENTION (project-wide, as cloud/local_fit.h): dn_dp is the derivative of the shading
// normal *as oriented in the record*, so a sphere of radius r with outward normals has
// dn_dp = (I - n n^T) / r. Normals are the surface's own orientation (outward for closed
// analytic shapes, +z side for flat ones, the vertex-normal side for meshes, the given side for
// splats); they are NOT flipped to face the ray. A caller that flips ns must flip dn_dp too.
#pragma once

#include <cstdint>
#include <limits>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace speclink {

// A ray o + t d, t in (tnear, tfar), 0 <= tnear. dir need not be unit: t is in multiples of
// dir.
// Rays that leave a surface should start with tnear ~ 1e-9 x the scene scale (analytic shapes,
// meshes); splat clouds also reject re-hits of the sheet the origin lies on
// (geometry/splat_cloud.h).
struct Ray {
  glm::dvec3 origin{0.0};
  glm::dvec3 dir{0.0, 0.0, 1.0};
  double tnear = 0.0;
  double tfar = std::numeric_limits<double>::infinity();
};

// The largest |coordinate| of any position the tracer takes: objects' bounds, lights, cameras,
// connection end points (World and the scene file and command lines check theirs). Embree's
// float rays are valid only below about 1.8e18, and a scene loses its precision far sooner.
inline constexpr double kMaxCoordinate = 1e15;
// The range as the error messages name it.
inline constexpr const char* kCoordinateRangeText = "+-1e15, the largest coordinate traced";
// Whether |c| <= kMaxCoordinate for every coordinate (false for NaN).
bool within_coordinate_range(const glm::dvec3& p);
// A ray Scene can trace: origin and direction within range (so finite), the direction non-zero,
// tnear and tfar not NaN. Scene::intersect / occluded treat any other ray as meeting nothing (no
// call to Embree, whose rays must be valid).
bool traceable(const Ray& ray);

struct HitRecord {
  double t = 0.0;      // ray parameter, recomputed in double (never Embree's float t)
  glm::dvec3 p{0.0};   // hit point o + t d
  glm::dvec3 ng{0.0};  // unit geometric normal of the primitive that was hit
  glm::dvec3 ns{0.0};  // unit shading normal (== ng for analytic shapes, flat triangles)
  // Shape operator d(ns)/dx in world space: exact along the hit primitive's surface (the plane
  // of ng for triangles and splats) and tangent, dn_dp * ns == 0 and ns^T * dn_dp == 0.
  glm::dmat3 dn_dp{0.0};
  std::uint32_t prim_id = 0;      // triangle / splat index, 0 for analytic shapes
  std::uint32_t object_id = 0;    // what Scene::add returned
  std::uint32_t material_id = 0;  // as given to Scene::add
};

// Turns the Jacobian J = dN/dx of an unnormalized normal field N (|N| = len, n = N / len) into
// the record's dn_dp: (I - n n^T) J / len, then restricted to the plane of ng by the oblique
// projection (I - n ng^T / (ng . n)), which keeps vectors orthogonal to ng and sends n to 0.
glm::dmat3 tangent_shape_operator(const glm::dmat3& jacobian, double len, const glm::dvec3& n,
                                  const glm::dvec3& ng);

}  // namespace speclink
