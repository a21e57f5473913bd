#include "speclink/render/lights.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>

#include "speclink/render/sampling.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;
// The connections' sphere-light points: this share on the disk facing x, the rest on the whole
// sphere (chains that arrive from behind).
constexpr double kDiskShare = 0.9;

// The nearer root t > tnear of |o + t d - c| = r (d unit), or nullopt.
std::optional<double> sphere_root(const glm::dvec3& o, const glm::dvec3& d, const glm::dvec3& c,
                                  double r, double tnear) {
  const glm::dvec3 oc = o - c;
  const double b = glm::dot(oc, d);
  const double q = glm::dot(oc, oc) - r * r;
  const double disc = b * b - q;
  if (disc < 0.0) return std::nullopt;
  const double s = std::sqrt(disc);
  // The larger-magnitude root without cancellation, the other from t0 t1 = q.
  const double big = b > 0.0 ? -b - s : -b + s;
  double t0 = big, t1 = big != 0.0 ? q / big : big;
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > tnear) return t0;
  if (t1 > tnear) return t1;
  return std::nullopt;
}

}  // namespace

std::optional<LightHit> intersect_lights(std::span<const Light> lights, const Ray& ray, double tmax,
                                         std::size_t skip) {
  std::optional<LightHit> best;
  for (std::size_t li = 0; li < lights.size(); ++li) {
    if (li == skip) continue;
    const Light& l = lights[li];
    if (l.kind == Light::Kind::kSphere) {
      const std::optional<double> t =
          sphere_root(ray.origin, ray.dir, l.position, l.radius, ray.tnear);
      if (t && *t < tmax && (!best || *t < best->t)) best = LightHit{*t, l.emission, li};
    } else if (l.kind == Light::Kind::kQuad) {
      const glm::dvec3 n = glm::cross(l.e1, l.e2);
      const double dn = glm::dot(ray.dir, n);
      if (dn == 0.0) continue;
      const double t = glm::dot(l.position - ray.origin, n) / dn;
      if (!(t > ray.tnear && t < tmax) || (best && t >= best->t)) continue;
      // Coordinates of the hit in (e1, e2).
      const glm::dvec3 p = ray.origin + t * ray.dir - l.position;
      const double n2 = glm::dot(n, n);
      const double a = glm::dot(glm::cross(p, l.e2), n) / n2;
      const double b = glm::dot(glm::cross(l.e1, p), n) / n2;
      if (a < 0.0 || a > 1.0 || b < 0.0 || b > 1.0) continue;
      best = LightHit{t, dn < 0.0 ? l.emission : glm::dvec3(0.0), li};
    }
  }
  return best;
}

glm::dvec3 light_normal(const Light& l, const glm::dvec3& s) {
  return l.kind == Light::Kind::kSphere ? glm::normalize(s - l.position)
                                        : glm::normalize(glm::cross(l.e1, l.e2));
}

std::optional<DirectSample> sample_direct(const Light& l, const glm::dvec3& x, const glm::dvec3& n,
                                          const glm::dvec2& u) {
  switch (l.kind) {
    case Light::Kind::kPoint: {
      const glm::dvec3 d = l.position - x;
      const double d2 = glm::dot(d, d);
      const double cos_x = glm::dot(d, n) / std::sqrt(d2);
      if (!(cos_x > 0.0)) return std::nullopt;
      return DirectSample{l.position, l.emission * (cos_x / d2)};
    }
    case Light::Kind::kSphere: {
      // Uniform in the cone the sphere subtends: pdf 1 / (2 pi (1 - cos_max)).
      const glm::dvec3 to_c = l.position - x;
      const double dist = glm::length(to_c);
      if (!(dist > l.radius)) return std::nullopt;
      const double sin_max = l.radius / dist;
      const double cos_max = std::sqrt(std::max(0.0, 1.0 - sin_max * sin_max));
      const glm::dvec3 dir = uniform_cone(to_c / dist, cos_max, u);
      const double cos_x = glm::dot(dir, n);
      if (!(cos_x > 0.0)) return std::nullopt;
      const std::optional<double> t = sphere_root(x, dir, l.position, l.radius, 0.0);
      const double t_hit = t ? *t : dist;  // grazing the cone's edge
      return DirectSample{x + t_hit * dir, l.emission * (cos_x * 2.0 * kPi * (1.0 - cos_max))};
    }
    case Light::Kind::kQuad: {
      const glm::dvec3 y = l.position + u.x * l.e1 + u.y * l.e2;
      const glm::dvec3 nl = glm::cross(l.e1, l.e2);
      const double area = glm::length(nl);
      const glm::dvec3 d = y - x;
      const double d2 = glm::dot(d, d);
      const double dist = std::sqrt(d2);
      const double cos_x = glm::dot(d, n) / dist;
      const double cos_l = -glm::dot(d, nl) / (dist * area);
      if (!(cos_x > 0.0 && cos_l > 0.0)) return std::nullopt;
      return DirectSample{y, l.emission * (cos_x * cos_l * area / d2)};
    }
  }
  return std::nullopt;
}

LightPoint sample_point_toward(const Light& l, const glm::dvec3& x, const glm::dvec2& u) {
  LightPoint s{l.position};
  if (l.kind == Light::Kind::kSphere) {
    const glm::dvec3 to_x = glm::normalize(x - l.position);
    // Uniform on the projected disk = cosine-distributed normal about to_x.
    s.n = u.x < kDiskShare ? cosine_direction(to_x, {u.x / kDiskShare, u.y})
                           : uniform_sphere({(u.x - kDiskShare) / (1.0 - kDiskShare), u.y});
    s.p = l.position + l.radius * s.n;
    s.inverse_pdf = 1.0 / point_toward_pdf(l, x, s.n);
  } else if (l.kind == Light::Kind::kQuad) {
    s.p = l.position + u.x * l.e1 + u.y * l.e2;
    const glm::dvec3 cr = glm::cross(l.e1, l.e2);
    s.inverse_pdf = glm::length(cr);
    s.n = cr / s.inverse_pdf;
  }
  return s;
}

double point_toward_pdf(const Light& l, const glm::dvec3& x, const glm::dvec3& n) {
  if (l.kind == Light::Kind::kSphere) {
    const double r2 = l.radius * l.radius;
    const glm::dvec3 to_x = glm::normalize(x - l.position);
    return kDiskShare * std::max(0.0, glm::dot(n, to_x)) / (kPi * r2) +
           (1.0 - kDiskShare) / (4.0 * kPi * r2);
  }
  if (l.kind == Light::Kind::kQuad) return 1.0 / glm::length(glm::cross(l.e1, l.e2));
  return 0.0;
}

}  // namespace speclink
