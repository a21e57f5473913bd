#include "speclink/render/light_tracer.h"

#include "speclink/render/light_images.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include "speclink/core/finite.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/lights.h"
#include "speclink/render/sampling.h"
#include "speclink/render/specular.h"

namespace speclink {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The solid angle of the cone from y around a sphere, and its cosine; the whole sphere of
// directions (cos_max = -1) from inside it.
struct Cone {
  glm::dvec3 axis;
  double cos_max;
  double solid_angle;
};
Cone cone_to(const glm::dvec3& y, const glm::dvec3& centre, double radius) {
  const glm::dvec3 d = centre - y;
  const double dist = glm::length(d);
  if (!(dist > radius)) return {glm::dvec3(0.0, 0.0, 1.0), -1.0, 4.0 * kPi};
  const double sin_max = radius / dist;
  const double cos_max = std::sqrt(std::max(0.0, 1.0 - sin_max * sin_max));
  return {d / dist, cos_max, 2.0 * kPi * (1.0 - cos_max)};
}

}  // namespace

CasterDirections::CasterDirections(const RenderScene& scene) {
  Aabb all{glm::dvec3(kInf), glm::dvec3(-kInf)};
  for (const std::uint32_t id : scene.casters()) {
    const Aabb& b = scene.world().object(id).bounds;
    // Widened a little: a sphere through the box's corners, plus the scene's ray offsets.
    const double r = 0.5 * glm::length(b.max - b.min) * (1.0 + 1e-9) + 1e-9 * scene.scale();
    spheres_.push_back({0.5 * (b.min + b.max), r});
    all.min = glm::min(all.min, b.min);
    all.max = glm::max(all.max, b.max);
  }
  if (!spheres_.empty()) centre_ = 0.5 * (all.min + all.max);
}

CasterDirections::Sample CasterDirections::sample(const glm::dvec3& y, double u0,
                                                  const glm::dvec2& u) const {
  // Sphere c with probability Omega_c / sum Omega: the mixture's density at a direction is then
  // (the number of cones holding it) / sum Omega.
  double total = 0.0;
  for (const Sphere& s : spheres_) total += cone_to(y, s.centre, s.radius).solid_angle;
  double pick = u0 * total;
  std::size_t c = 0;
  for (; c + 1 < spheres_.size(); ++c) {
    const double w = cone_to(y, spheres_[c].centre, spheres_[c].radius).solid_angle;
    if (pick < w) break;
    pick -= w;
  }
  const Cone cone = cone_to(y, spheres_[c].centre, spheres_[c].radius);
  const glm::dvec3 dir =
      cone.cos_max <= -1.0 ? uniform_sphere(u) : uniform_cone(cone.axis, cone.cos_max, u);
  return {dir, pdf(y, dir)};
}

double CasterDirections::pdf(const glm::dvec3& y, const glm::dvec3& dir) const {
  double total = 0.0;
  int holding = 0;
  for (const Sphere& s : spheres_) {
    const Cone cone = cone_to(y, s.centre, s.radius);
    total += cone.solid_angle;
    holding += cone.cos_max <= -1.0 || glm::dot(dir, cone.axis) >= cone.cos_max ? 1 : 0;
  }
  return total > 0.0 ? holding / total : 0.0;
}

LightCoverage::LightCoverage(int width, int height, std::size_t lights)
    : tiles_x_((width + kTile - 1) / kTile),
      tiles_y_((height + kTile - 1) / kTile),
      lights_(lights),
      flags_(std::size_t(tiles_x_) * std::size_t(tiles_y_) * lights, 0) {}

namespace {
void set_flag(std::uint8_t& f, std::uint8_t bit, bool on) {
  f = on ? std::uint8_t(f | bit) : std::uint8_t(f & ~bit);
}
}  // namespace

void LightCoverage::set(int tile_x, int tile_y, std::size_t li, bool traced) {
  set_flag(flags_[(std::size_t(tile_y) * tiles_x_ + tile_x) * lights_ + li],
           LightModes::kLightTraced, traced);
}

void LightCoverage::set_all(std::size_t li, bool traced) {
  for (std::size_t t = 0; t < std::size_t(tiles_x_) * tiles_y_; ++t)
    set_flag(flags_[t * lights_ + li], LightModes::kLightTraced, traced);
}

void LightCoverage::set_paths_only(int tile_x, int tile_y, std::size_t li, bool paths_only) {
  set_flag(flags_[(std::size_t(tile_y) * tiles_x_ + tile_x) * lights_ + li], LightModes::kPathsOnly,
           paths_only);
}

std::span<const std::uint8_t> LightCoverage::at(int px, int py) const {
  if (flags_.empty()) return {};
  const std::size_t t = std::size_t(py / kTile) * tiles_x_ + std::size_t(px / kTile);
  return std::span<const std::uint8_t>(flags_).subspan(t * lights_, lights_);
}

bool LightCoverage::covers(std::size_t li, int px, int py) const {
  const std::span<const std::uint8_t> f = at(px, py);
  return li < f.size() && (f[li] & LightModes::kLightTraced);
}

bool LightCoverage::paths_only(std::size_t li, int px, int py) const {
  const std::span<const std::uint8_t> f = at(px, py);
  return li < f.size() && (f[li] & LightModes::kPathsOnly);
}

bool LightCoverage::any(std::size_t li) const {
  for (std::size_t t = 0; t < std::size_t(tiles_x_) * tiles_y_; ++t)
    if (flags_[t * lights_ + li] & LightModes::kLightTraced) return true;
  return false;
}

LightTracer::LightTracer(const RenderScene& scene, const CameraModel& camera,
                         const RenderOptions& options, std::vector<std::uint64_t> photons,
                         LightCoverage coverage, const LightImages* images)
    : scene_(&scene),
      camera_(&camera),
      options_(&options),
      images_(images),
      directions_(scene),
      photons_(std::move(photons)),
      coverage_(std::move(coverage)) {
  photons_.resize(scene.world().lights().size(), 0);
  for (std::size_t li = 0; li < photons_.size(); ++li)
    if (directions_.empty() || li >= coverage_.lights() || !coverage_.any(li)) photons_[li] = 0;
}

std::size_t LightTracer::blocks() const {
  std::size_t n = 0;
  for (const std::uint64_t p : photons_) n += std::size_t((p + kBlock - 1) / kBlock);
  return n + (images_ ? images_->blocks() : 0);
}

double LightTracer::emission_pdf(std::size_t li, const glm::dvec3& y, const glm::dvec3& n_y,
                                 const glm::dvec3& w_y) const {
  const Light& l = scene_->world().lights()[li];
  const double area = is_delta(l) ? 1.0 : point_toward_pdf(l, directions_.centre(), n_y);
  return area * directions_.pdf(y, w_y);
}

void LightTracer::trace_block(std::size_t li, std::size_t block, std::vector<LightSplat>& out,
                              RenderStats& stats) const {
  const World& world = scene_->world();
  const Light& l = world.lights()[li];
  const std::uint64_t n = photons_[li];
  const std::uint64_t begin = std::uint64_t(block) * kBlock;
  const std::uint64_t end = std::min<std::uint64_t>(n, begin + kBlock);
  Rng rng(Rng::mix(options_->seed ^ 0x2545f4914f6cdd1dULL, li * 1'000'003 + block));
  const GlassChoice glass =
      options_->glass_reflection ? GlassChoice::kSample : GlassChoice::kRefract;
  const double inv_n = 1.0 / double(n);
  for (std::uint64_t i = begin; i < end; ++i) {
    ++stats.light_photons;
    const LightPoint y = sample_point_toward(l, directions_.centre(), uniform2(rng));
    const double u0 = rng.uniform();
    const CasterDirections::Sample d = directions_.sample(y.p, u0, uniform2(rng));
    const double cos_y = is_delta(l) ? 1.0 : glm::dot(d.dir, y.n);
    if (!(cos_y > 0.0) || !(d.pdf > 0.0)) continue;
    glm::dvec3 weight = l.emission * (cos_y * y.inverse_pdf / d.pdf);
    Ray ray{y.p, d.dir, scene_->tnear(y.p), kInf};
    for (int events = 0;; ++events) {
      const std::optional<HitRecord> hit = world.scene().intersect(ray);
      ++stats.rays;
      // A chain ends at the first light it meets (the photon leaves its own light's surface
      // outward, which a sphere or quad cannot meet again on that segment).
      if (scene_->hit_light(ray, hit ? hit->t : kInf, events == 0 ? li : kNoLight)) break;
      if (!hit) break;
      const Material& m = world.material_of(*hit);
      if (m.specular()) {
        if (events >= options_->max_events) break;
        const std::optional<Scattered> s = scatter_specular(
            *hit, m, ray.dir, glass, rng, scene_->tnear(hit->p), Transport::kPower);
        if (!s) break;
        ray = s->ray;
        weight *= s->weight;
        continue;
      }
      if (events < 1) break;  // direct light: the shadow rays' business
      // The gathering side is the one the photon arrives from; the camera must see that side.
      const glm::dvec3 x = hit->p;
      const bool front = glm::dot(ray.dir, hit->ng) < 0.0;
      const glm::dvec3 ng = front ? hit->ng : -hit->ng;
      glm::dvec3 ns = glm::dot(hit->ns, hit->ng) >= 0.0 ? hit->ns : -hit->ns;
      if (!front) ns = -ns;
      const glm::dvec3 to_eye = camera_->eye() - x;
      const double dist = glm::length(to_eye);
      const glm::dvec3 e = to_eye / dist;
      const double cos_eye = glm::dot(e, ng);
      const double cos_in_g = -glm::dot(ray.dir, ng), cos_in_s = -glm::dot(ray.dir, ns);
      if (!(cos_eye > 0.0) || !(cos_in_s > 0.0) || !(cos_in_g > 0.0)) break;
      const std::optional<glm::dvec2> px = camera_->raster(x);
      if (!px) break;
      // Seen directly: nothing, and no light, between x and the eye.
      const Ray back{x, e, scene_->tnear(x), dist * (1.0 - 1e-9)};
      ++stats.rays;
      if (world.scene().occluded(back) || scene_->hit_light(back, back.tfar)) break;
      // The camera-side estimators gather cos against the shading normal; photons land per
      // geometric area: cos_in_s / cos_in_g carries one into the other.
      const glm::dvec3 value =
          weight * m.albedo *
          (cos_in_s / cos_in_g * camera_->pixel_density(x, cos_eye) * inv_n / kPi);
      if (!finite(value)) break;
      const int ix = std::min(int(px->x), camera_->camera().width - 1);
      const int iy = std::min(int(px->y), camera_->camera().height - 1);
      if (!coverage_.covers(li, ix, iy)) break;  // the camera-side techniques' tile
      out.push_back(
          {std::uint32_t(iy) * std::uint32_t(camera_->camera().width) + std::uint32_t(ix), value});
      ++stats.light_splats;
      break;
    }
  }
}

void add_splats(LightFilm& film, std::span<const LightSplat> splats) {
  for (const LightSplat& s : splats) {
    film.pixels[s.pixel] += s.value;
    if (film.moments) {
      const double y = channel_mean(s.value);
      film.squares[s.pixel] += y * y;
      ++film.splats[s.pixel];
    }
  }
}

void LightTracer::trace(LightFilm& film, RenderStats& stats,
                        const std::function<void(std::size_t)>& blocks_done) const {
  const Camera& cam = camera_->camera();
  const std::size_t pixels = std::size_t(cam.width) * std::size_t(cam.height);
  if (film.pixels.empty()) {
    film.width = cam.width;
    film.height = cam.height;
    film.pixels.assign(pixels, glm::dvec3(0.0));
  }
  if (film.moments && film.squares.empty()) {
    film.squares.assign(pixels, 0.0);
    film.splats.assign(pixels, 0);
  }
  trace_blocks(0, blocks(),
               [&](std::size_t, std::vector<LightSplat>&& splats, const RenderStats& s) {
                 add_splats(film, splats);
                 stats.add(s);
                 if (blocks_done) blocks_done(1);
               });
}

void LightTracer::trace_blocks(std::size_t begin, std::size_t end, const BlockDone& done) const {
  // Block i of the numbering over the lights: (light, block of that light).
  std::vector<std::pair<std::size_t, std::size_t>> order;
  std::size_t i = 0;
  for (std::size_t li = 0; li < photons_.size() && i < end; ++li)
    for (std::size_t b = 0; b < std::size_t((photons_[li] + kBlock - 1) / kBlock) && i < end;
         ++b, ++i)
      if (i >= begin) order.emplace_back(li, b);
  // Then the light images' blocks.
  for (std::size_t b = 0; images_ && b < images_->blocks() && i < end; ++b, ++i)
    if (i >= begin) order.emplace_back(kImages, b);
  struct Done {
    std::vector<LightSplat> splats;
    RenderStats stats;
  };
  parallel_ordered(
      order.size(),
      [&](std::size_t k) {
        DenormalsZeroScope denormals;
        Done d;
        if (order[k].first == kImages)
          images_->trace_block(order[k].second, d.splats, d.stats);
        else
          trace_block(order[k].first, order[k].second, d.splats, d.stats);
        return d;
      },
      [&](std::size_t k, Done&& d) { done(begin + k, std::move(d.splats), d.stats); });
}

}  // namespace speclink
