// Warps from uniform points of [0, 1)^2 to directions and points with known densities (the
// renderer's sampling routines; pbrt-v4's sampling.h in spirit).
#pragma once

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/core/rng.h"

namespace speclink {

// Two independent uniform numbers in [0, 1).
glm::dvec2 uniform2(Rng& rng);

// A direction about the unit normal n with density cos(theta) / pi: the unit disk by Shirley and
// Chiu's concentric map (area-preserving, and it keeps strata of the square compact, unlike the
// polar map), lifted to the hemisphere.
glm::dvec3 cosine_direction(const glm::dvec3& n, const glm::dvec2& u);
glm::dvec3 cosine_direction(const glm::dvec3& n, Rng& rng);

// A direction uniform on the unit sphere (density 1 / (4 pi)).
glm::dvec3 uniform_sphere(const glm::dvec2& u);

// A direction uniform in the cone of half-angle acos(cos_max) about the unit axis w (density
// 1 / (2 pi (1 - cos_max))).
glm::dvec3 uniform_cone(const glm::dvec3& w, double cos_max, const glm::dvec2& u);

}  // namespace speclink
