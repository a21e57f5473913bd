// Scattering at mirrors and glass as the renderer's sampled paths do it (camera paths, the path
// tracer's caustic chains, the caustic guide's photons); the connection solver has its own
// differentiable version (connect/optics.h).
#pragma once

#include <cstdint>
#include <optional>

#include <glm/vec3.hpp>

#include "speclink/core/rng.h"
#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/material.h"

namespace speclink {

// Fresnel reflectance of a dielectric interface for unpolarized light: cos_i > 0 the incident
// cosine, eta = n_incident / n_transmitted. 1 under total internal reflection.
double fresnel_dielectric(double cos_i, double eta);

// What a path does at glass where it could refract (total internal reflection always reflects).
enum class GlassChoice : std::uint8_t {
  kSample,   // reflect with probability F (weight 1), else refract (weight: the tint)
  kRefract,  // refract, weight (1 - F) times the tint
  kReflect,  // reflect, weight 1 (the guide's reflected branch)
};

// What a path carries through glass (Veach 1997, section 5.2). kRadiance: a camera path, which
// gathers radiance; radiance crossing from index n2 into n1 (towards the camera) is scaled by
// (n1 / n2)^2, so a refraction's weight takes eta^2 (eta = n1 / n2, 1 the camera's side). kPower:
// a photon from a light, which carries power: no such factor. The two then agree wherever the
// camera and the light lie in different media (a light inside glass, a floor under one sheet).
enum class Transport : std::uint8_t { kRadiance, kPower };

struct Scattered {
  Ray ray;                         // from the hit point, in the scattered direction
  glm::dvec3 weight{1.0};          // the BSDF weight of the event
  double choice = 1.0;             // kSample: the probability of the choice made (F or 1 - F)
  bool fresnel_reflected = false;  // reflected off glass where it could refract (not TIR)
};

// Scatters direction `dir` at a specular hit (mirror: reflect; dielectric: reflect or refract
// about the shading normal turned to the geometric normal's side, the side taken from dir.ng).
// nullopt where the path ends: the shading normal faces away from the ray, or the new direction
// lies on the wrong side of the geometric normal (reflected into the surface, refracted back
// out), as the connection tracer's PathEnd::kDegenerate. tnear: the new ray's offset.
std::optional<Scattered> scatter_specular(const HitRecord& hit, const Material& m,
                                          const glm::dvec3& dir, GlassChoice choice, Rng& rng,
                                          double tnear, Transport transport);

}  // namespace speclink
