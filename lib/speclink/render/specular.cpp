#include "speclink/render/specular.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/geometric.hpp>

namespace speclink {

double fresnel_dielectric(double cos_i, double eta) {
  cos_i = std::clamp(cos_i, 0.0, 1.0);
  const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
  if (k <= 0.0) return 1.0;
  const double cos_t = std::sqrt(k);
  const double rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const double rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

std::optional<Scattered> scatter_specular(const HitRecord& hit, const Material& m,
                                          const glm::dvec3& v, GlassChoice choice, Rng& rng,
                                          double tnear, Transport transport) {
  const bool front = glm::dot(v, hit.ng) < 0.0;
  const glm::dvec3 ng = front ? hit.ng : -hit.ng;  // facing the incoming ray
  glm::dvec3 ns = glm::dot(hit.ns, hit.ng) >= 0.0 ? hit.ns : -hit.ns;
  if (!front) ns = -ns;
  const double cos_i = -glm::dot(v, ns);
  if (!(cos_i > 0.0)) return std::nullopt;  // the shading normal disagrees with the side
  Scattered s;
  glm::dvec3 out;
  const glm::dvec3 reflected_dir = v + 2.0 * cos_i * ns;
  if (m.kind == Material::Kind::kMirror) {
    out = reflected_dir;
    s.weight = m.albedo;
    if (glm::dot(out, ng) <= 0.0) return std::nullopt;
  } else {
    const double eta = front ? 1.0 / m.ior : m.ior;
    const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    const double f = fresnel_dielectric(cos_i, eta);
    bool reflected = k <= 0.0 || choice == GlassChoice::kReflect;
    if (!reflected) {
      if (choice == GlassChoice::kSample) {
        reflected = rng.uniform() < f;
        if (!reflected) s.weight = m.albedo;
        s.choice = reflected ? f : 1.0 - f;
      } else {
        s.weight = m.albedo * (1.0 - f);
      }
    }
    if (reflected) {
      s.fresnel_reflected = k > 0.0;
      out = reflected_dir;
      if (glm::dot(out, ng) <= 0.0) return std::nullopt;
    } else {
      out = eta * v + (eta * cos_i - std::sqrt(k)) * ns;
      if (glm::dot(out, ng) >= 0.0) return std::nullopt;
      if (transport == Transport::kRadiance) s.weight *= eta * eta;
    }
  }
  s.ray = Ray{hit.p, glm::normalize(out), tnear, std::numeric_limits<double>::infinity()};
  return s;
}

}  // namespace speclink
