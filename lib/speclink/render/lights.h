// The renderer's lights (geometry/world.h's Light: point, sphere, quad) as its techniques use
// them, one function per question, so that a new kind of light touches this file and the scene
// loader only (Mitsuba's emitter interface: sample_direction / pdf_direction / eval):
//   - intersect_lights: where a ray meets an emitter (path tracing, and the check that a chain
//     ends at the first light it meets);
//   - sample_direct: a point for a shadow ray from x and the irradiance it carries;
//   - sample_point_toward / point_toward_pdf: a point of the light seen from x, per area (the
//     point a connection from x aims at; a photon's origin, x the casters' centre).
#pragma once

#include <cstddef>
#include <optional>
#include <span>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/world.h"

namespace speclink {

// A point light: a position and no area; no random numbers are drawn for it.
inline bool is_delta(const Light& l) { return l.kind == Light::Kind::kPoint; }

struct LightHit {
  double t;
  glm::dvec3 radiance;  // what the ray sees: the emission, or 0 at a quad's back
  std::size_t light;
};
// The nearest emitter along ray in (ray.tnear, tmax) other than lights[skip]: spheres and quads
// (a quad emits on its cross(e1, e2) side, its back is black and still blocks the path); point
// lights are never hit.
constexpr std::size_t kNoLight = ~std::size_t(0);
std::optional<LightHit> intersect_lights(std::span<const Light> lights, const Ray& ray, double tmax,
                                         std::size_t skip = kNoLight);

// The unit normal of the light's surface at a point s on it (sphere, quad).
glm::dvec3 light_normal(const Light& l, const glm::dvec3& s);

// A shadow-ray sample of light l from x (unit normal n, the side light is gathered from), from u
// uniform in [0, 1)^2: the point to test for visibility and the irradiance at x it stands for
// (cosine included, divided by the sample's density). Point: exact; sphere: uniform in the cone
// it subtends; quad: uniform over its area. nullopt where the light is behind x or x inside it.
struct DirectSample {
  glm::dvec3 point;
  glm::dvec3 irradiance;
};
std::optional<DirectSample> sample_direct(const Light& l, const glm::dvec3& x, const glm::dvec3& n,
                                          const glm::dvec2& u);

// A point s (normal n) of light l seen from x, sampled per area from u, and 1 / its density over
// the light's area (1 for a point light, which has none): the point a connection from x aims at,
// or where a photon aimed at the casters (x their centre) leaves. Sphere: a one-sample mixture
// of the projected disk facing x (most chains arrive from there) and, for a tenth of the
// samples, the whole sphere (chains that arrive from behind); quad: uniform.
struct LightPoint {
  glm::dvec3 p;
  glm::dvec3 n{0.0};
  double inverse_pdf = 1.0;
};
LightPoint sample_point_toward(const Light& l, const glm::dvec3& x, const glm::dvec2& u);
// The density over the light's area of sample_point_toward's point with normal n, seen from x
// (0 for a point light).
double point_toward_pdf(const Light& l, const glm::dvec3& x, const glm::dvec3& n);

}  // namespace speclink
