// Independent truths for render_bench's point-light scenes, computed without the renderer: a
// glass ball or a mirror ring (open cylinder) over a diffuse floor z = 0 under a point light.
// The caustic by photon binning: stratified directions from the light over the cone that holds
// the caster, followed analytically (ray-sphere and ray-cylinder roots, Snell, Fresnel as exact
// weights on both branches instead of sampled choices), each landing on the floor added to the
// pixel the camera sees it in, weighted by that pixel's image area per unit floor area. The
// direct light by supersampling each pixel (analytic shadows). Only for pixels whose whole area
// sees the floor directly (interior_floor_mask).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "speclink/core/frame.h"
#include "speclink/core/parallel.h"
#include "speclink/core/rng.h"
#include "speclink/geometry/world.h"
#include "speclink/render/camera.h"
#include "speclink/render/image.h"

namespace speclink::truth {

constexpr double kPi = std::numbers::pi;

struct PointLightScene {
  enum class Caster { kGlassBall, kMirrorRing };
  Caster caster = Caster::kGlassBall;
  glm::dvec3 centre{0.0};  // ball: centre; ring: the centre of its base circle (z = its bottom)
  double radius = 1.0;
  double height = 0.0;  // ring
  double ior = 1.5;     // ball
  double tint = 1.0;    // ring: mirror albedo
  double floor_half = 5.0, floor_albedo = 0.8;
  glm::dvec3 light{0.0};
  double intensity = 1.0;
  int max_events = 2;
  Camera camera;
};

// The nearer root t > eps of |o + t d - c| = r.
inline std::optional<double> sphere_hit(const glm::dvec3& o, const glm::dvec3& d,
                                        const glm::dvec3& c, double r, double eps = 1e-9) {
  const glm::dvec3 oc = o - c;
  const double b = glm::dot(oc, d), q = glm::dot(oc, oc) - r * r;
  const double disc = b * b - q;
  if (disc < 0.0) return std::nullopt;
  const double s = std::sqrt(disc);
  if (-b - s > eps) return -b - s;
  if (-b + s > eps) return -b + s;
  return std::nullopt;
}

// The nearer root t > eps on the open cylinder x^2 + y^2 = r^2 around centre, z in
// [centre.z, centre.z + height].
inline std::optional<double> cylinder_hit(const glm::dvec3& o, const glm::dvec3& d,
                                          const glm::dvec3& centre, double r, double height,
                                          double eps = 1e-9) {
  const double ox = o.x - centre.x, oy = o.y - centre.y;
  const double a = d.x * d.x + d.y * d.y;
  if (a == 0.0) return std::nullopt;
  const double b = ox * d.x + oy * d.y, q = ox * ox + oy * oy - r * r;
  const double disc = b * b - a * q;
  if (disc < 0.0) return std::nullopt;
  const double s = std::sqrt(disc);
  for (const double t : {(-b - s) / a, (-b + s) / a}) {
    if (!(t > eps)) continue;
    const double z = o.z + t * d.z - centre.z;
    if (z >= 0.0 && z <= height) return t;
  }
  return std::nullopt;
}

inline double fresnel(double cos_i, double eta) {
  const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
  if (k <= 0.0) return 1.0;
  const double cos_t = std::sqrt(k);
  const double rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
  const double rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

// The caster's first hit along o + t d (t > eps), or nullopt.
inline std::optional<double> caster_hit(const PointLightScene& s, const glm::dvec3& o,
                                        const glm::dvec3& d) {
  return s.caster == PointLightScene::Caster::kGlassBall
             ? sphere_hit(o, d, s.centre, s.radius)
             : cylinder_hit(o, d, s.centre, s.radius, s.height);
}

// Whether nothing blocks the segment from a to b (the caster is the only occluder).
inline bool clear(const PointLightScene& s, const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 d = b - a;
  const double len = glm::length(d);
  const std::optional<double> t = caster_hit(s, a, d / len);
  return !t || *t >= len * (1.0 - 1e-12);
}

// Pixels whose whole area (centre and four inset corners) sees the floor object directly.
inline std::vector<std::uint8_t> interior_floor_mask(const World& w, const Camera& cam,
                                                     std::uint32_t floor) {
  std::vector<std::uint8_t> mask(std::size_t(cam.width) * cam.height, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      bool all = true;
      for (const glm::dvec2 o :
           {glm::dvec2(0.5, 0.5), glm::dvec2(0.02, 0.02), glm::dvec2(0.98, 0.02),
            glm::dvec2(0.02, 0.98), glm::dvec2(0.98, 0.98)}) {
        const auto h = w.scene().intersect(camera_ray(cam, x + o.x, y + o.y));
        all = all && h && h->object_id == floor;
      }
      mask[std::size_t(y) * cam.width + x] = all ? 1 : 0;
    }
  return mask;
}

// The caustic radiance of the masked pixels from `photons` stratified directions (seed: their
// jitter), in an image of the camera's size (0 elsewhere).
inline Image caustic_by_photons(const PointLightScene& s, const std::vector<std::uint8_t>& mask,
                                std::uint64_t photons, std::uint64_t seed) {
  const Camera& cam = s.camera;
  const CameraModel model(cam);
  // The cone from the light that holds the caster's bounding sphere.
  const glm::dvec3 bc = s.caster == PointLightScene::Caster::kGlassBall
                            ? s.centre
                            : s.centre + glm::dvec3(0.0, 0.0, 0.5 * s.height);
  const double br = s.caster == PointLightScene::Caster::kGlassBall
                        ? s.radius
                        : std::hypot(s.radius, 0.5 * s.height) * (1.0 + 1e-9);
  const glm::dvec3 axis = glm::normalize(bc - s.light);
  const double sin_max = br / glm::length(bc - s.light);
  const double cos_max = std::sqrt(1.0 - sin_max * sin_max);
  const double solid_angle = 2.0 * kPi * (1.0 - cos_max);
  glm::dvec3 b1, b2;
  orthonormal_basis(axis, b1, b2);
  // Strata: an n x n grid over (cos theta, phi).
  const auto n = std::uint64_t(std::ceil(std::sqrt(double(photons))));
  const double flux = s.intensity * solid_angle / double(n * n);
  constexpr std::uint64_t kRows = 64;
  std::vector<std::vector<double>> films((n + kRows - 1) / kRows);
  parallel_for(n, kRows, [&](std::uint64_t begin, std::uint64_t end) {
    std::vector<double>& film = films[begin / kRows];
    film.assign(std::size_t(cam.width) * cam.height, 0.0);
    Rng rng(Rng::mix(seed, begin));
    for (std::uint64_t i = begin; i < end; ++i)
      for (std::uint64_t j = 0; j < n; ++j) {
        const double u = (double(i) + rng.uniform()) / double(n);
        const double v = (double(j) + rng.uniform()) / double(n);
        const double cos_t = 1.0 - u * (1.0 - cos_max), sin_t = std::sqrt(1.0 - cos_t * cos_t);
        const double phi = 2.0 * kPi * v;
        const glm::dvec3 d0 =
            glm::normalize(cos_t * axis + sin_t * (std::cos(phi) * b1 + std::sin(phi) * b2));
        // Branches of the Fresnel tree: (origin, direction, weight, events).
        struct Branch {
          glm::dvec3 o, d;
          double w;
          int events;
        };
        Branch stack[8];
        int top = 0;
        stack[top++] = {s.light, d0, flux, 0};
        while (top > 0) {
          const Branch br_ = stack[--top];
          const std::optional<double> t = caster_hit(s, br_.o, br_.d);
          if (t) {
            if (br_.events >= s.max_events) continue;
            const glm::dvec3 p = br_.o + *t * br_.d;
            if (s.caster == PointLightScene::Caster::kMirrorRing) {
              glm::dvec3 nrm = glm::normalize(glm::dvec3(p.x - s.centre.x, p.y - s.centre.y, 0.0));
              if (glm::dot(nrm, br_.d) > 0.0) nrm = -nrm;
              const glm::dvec3 r = br_.d - 2.0 * glm::dot(br_.d, nrm) * nrm;
              stack[top++] = {p, r, br_.w * s.tint, br_.events + 1};
              continue;
            }
            glm::dvec3 nrm = (p - s.centre) / s.radius;
            const bool outside = glm::dot(nrm, br_.d) < 0.0;
            if (!outside) nrm = -nrm;
            const double cos_i = -glm::dot(br_.d, nrm);
            const double eta = outside ? 1.0 / s.ior : s.ior;
            const double f = fresnel(cos_i, eta);
            const glm::dvec3 r = br_.d + 2.0 * cos_i * nrm;
            if (top < 7) stack[top++] = {p, r, br_.w * f, br_.events + 1};
            const double k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
            if (k > 0.0 && top < 7) {
              const glm::dvec3 tr =
                  glm::normalize(eta * br_.d + (eta * cos_i - std::sqrt(k)) * nrm);
              stack[top++] = {p, tr, br_.w * (1.0 - f), br_.events + 1};
            }
            continue;
          }
          // The floor: a caustic only after an event.
          if (br_.events < 1 || !(br_.d.z < 0.0)) continue;
          const double tf = -br_.o.z / br_.d.z;
          const glm::dvec3 x = br_.o + tf * br_.d;
          if (std::abs(x.x) > s.floor_half || std::abs(x.y) > s.floor_half) continue;
          const std::optional<glm::dvec2> px = model.raster(x);
          if (!px) continue;
          const std::size_t pix =
              std::size_t(int(px->y)) * std::size_t(cam.width) + std::size_t(int(px->x));
          if (!mask[pix] || !clear(s, x, cam.eye)) continue;
          const double cos_eye = glm::normalize(cam.eye - x).z;
          film[pix] += s.floor_albedo / kPi * br_.w * model.pixel_density(x, cos_eye);
        }
      }
  });
  Image im(cam.width, cam.height);
  std::vector<double> sum(std::size_t(cam.width) * cam.height, 0.0);
  for (const auto& f : films)
    for (std::size_t p = 0; p < f.size(); ++p) sum[p] += f[p];
  for (std::size_t p = 0; p < sum.size(); ++p) im.pixels[p] = glm::vec3(float(sum[p]));
  return im;
}

// The direct light of the masked pixels, k x k stratified points per pixel.
inline Image direct_by_supersampling(const PointLightScene& s,
                                     const std::vector<std::uint8_t>& mask, int k) {
  const Camera& cam = s.camera;
  Image im(cam.width, cam.height);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      if (!mask[std::size_t(y) * cam.width + x]) continue;
      double sum = 0.0;
      for (int a = 0; a < k; ++a)
        for (int b = 0; b < k; ++b) {
          const Ray r = camera_ray(cam, x + (a + 0.5) / k, y + (b + 0.5) / k);
          const glm::dvec3 p = r.origin + (-r.origin.z / r.dir.z) * r.dir;
          const glm::dvec3 d = s.light - p;
          const double d2 = glm::dot(d, d);
          if (d.z > 0.0 && clear(s, p, s.light))
            sum += s.floor_albedo / kPi * s.intensity * (d.z / std::sqrt(d2)) / d2;
        }
      im.at(x, y) = glm::vec3(float(sum / (k * k)));
    }
  return im;
}

}  // namespace speclink::truth
