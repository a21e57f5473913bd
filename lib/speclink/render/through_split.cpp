#include "speclink/render/through_split.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/core/frame.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/camera.h"
#include "speclink/render/light_tracer.h"
#include "speclink/render/lights.h"
#include "speclink/render/planner.h"
#include "speclink/render/render_scene.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

constexpr int kThroughSamples = 16;
constexpr double kThroughRaysPerSample = 4.0;  // the budget's guess before the pilot measures
constexpr int kCoverage = 8;  // points per side of a pixel where its lights' coverage is read

// Whether one of the four fixed points of pixel (x, y) meets a rough mirror or glass or a sphere or
// quad light first (Integrator::first_met): what decides a pixel's split, on no sample of it.
bool meets_first(const Integrator& integrator, const Camera& cam, int x, int y) {
  for (const glm::dvec2 at : {glm::dvec2(0.25, 0.25), glm::dvec2(0.75, 0.25),
                              glm::dvec2(0.25, 0.75), glm::dvec2(0.75, 0.75)})
    if (integrator.first_met(camera_ray(cam, x + at.x, double(y) + at.y)) !=
        Integrator::FirstMet::kOther)
      return true;
  return false;
}

// Marks the pixels that the outline of a sphere or quad light's image crosses (as seen from the
// eye, whatever stands in front of it; a step of at most half a pixel along it): a light that
// covers a sliver of a pixel meets none of its four probes.
void mark_light_outlines(const World& world, const Camera& cam, std::vector<std::uint8_t>& marks) {
  const CameraModel model(cam);
  const glm::dvec3 eye = cam.eye;
  const auto mark = [&](const glm::dvec3& x) {
    if (const std::optional<glm::dvec2> px = model.raster(x)) marks[model.pixel_index(*px)] = 1;
  };
  const auto steps = [&](double angle) {  // along an outline `angle` long, as seen from the eye
    return int(std::clamp(std::ceil(2.0 * angle * model.focal()), 8.0, 1e6));
  };
  for (const Light& l : world.lights()) {
    if (l.kind == Light::Kind::kSphere) {
      const glm::dvec3 to = l.position - eye;
      const double d = glm::length(to);
      if (!(d > l.radius)) continue;  // the eye inside the light
      const glm::dvec3 w = to / d;
      glm::dvec3 u, v;
      orthonormal_basis(w, u, v);
      const double alpha = std::asin(l.radius / d);
      const int n = steps(2.0 * std::numbers::pi * alpha);
      for (int i = 0; i < n; ++i) {
        const double phi = 2.0 * std::numbers::pi * i / n;
        mark(eye + std::cos(alpha) * w + std::sin(alpha) * (std::cos(phi) * u + std::sin(phi) * v));
      }
    } else if (l.kind == Light::Kind::kQuad) {
      const glm::dvec3 c[4] = {l.position, l.position + l.e1, l.position + l.e1 + l.e2,
                               l.position + l.e2};
      for (int e = 0; e < 4; ++e) {
        const glm::dvec3 a = c[e], b = c[(e + 1) % 4];
        const double angle = std::acos(
            std::clamp(glm::dot(glm::normalize(a - eye), glm::normalize(b - eye)), -1.0, 1.0));
        const int n = steps(angle);
        for (int i = 0; i <= n; ++i) mark(a + (b - a) * (double(i) / n));
      }
    }
  }
}

}  // namespace

ThroughPilot pilot_through(const Integrator& integrator, const Camera& cam,
                           const RenderOptions& options, double budget) {
  ThroughPilot out;
  out.width = cam.width;
  out.height = cam.height;
  const std::size_t pixels = std::size_t(cam.width) * std::size_t(cam.height);
  const World& world = integrator.scene().world();
  bool rough = false;  // a rough mirror or glass to meet: a point cloud or a normal-mapped surface
  for (std::uint32_t id = 0; id < world.object_count(); ++id)
    rough = rough ||
            (world.object(id).rough() && world.material(world.object(id).material_id).specular());
  // The variance of the emission a sample of pixel (x, y) sees directly, over a grid of
  // kCoverage^2 points (a shadow ray to each light point met): a light that covers a sliver of
  // the pixel is missed by most of the pilot's few samples, which then read no variance there.
  // (A sliver narrower than the grid's 1/8 pixel can fall between its points.)
  const RenderScene& scene = integrator.scene();
  const bool lights = scene.area_lights();
  const auto lights_seen_variance = [&](int x, int y) {
    if (!lights) return 0.0;
    double s1 = 0.0, s2 = 0.0;
    for (int a = 0; a < kCoverage; ++a)
      for (int b = 0; b < kCoverage; ++b) {
        const Ray ray =
            camera_ray(cam, x + (a + 0.5) / kCoverage, double(y) + (b + 0.5) / kCoverage);
        const std::optional<LightHit> lh =
            scene.hit_light(ray, std::numeric_limits<double>::infinity());
        if (lh && scene.visible(ray.origin, ray.origin + lh->t * ray.dir)) {
          const double l = channel_mean(lh->radiance);
          s1 += l;
          s2 += l * l;
        }
      }
    constexpr double n = double(kCoverage) * kCoverage;
    return std::max(0.0, s2 / n - (s1 / n) * (s1 / n));
  };
  if ((!rough && !lights) || pixels == 0) return out;
  // Not even four probes per pixel and two samples for a tenth of them: the lights' outlines
  // alone, with no sample, their variance from the grid and their cost the budget's guess.
  const bool probes = budget >= 4.8 * double(pixels);
  if (!probes && !lights) return out;
  std::vector<std::uint8_t>& through = out.pixels_through;
  through.assign(pixels, 0);
  if (probes)
    parallel_for(pixels, 256, [&](std::size_t begin, std::size_t end) {
      DenormalsZeroScope denormals;
      for (std::size_t p = begin; p < end; ++p)
        through[p] = meets_first(integrator, cam, int(p % std::size_t(cam.width)),
                                 int(p / std::size_t(cam.width)));
    });
  if (lights) mark_light_outlines(world, cam, through);
  // And the pixels beside them: a cloud's or a light's silhouette (a thin part, the bottom where
  // it meets the floor) covers parts of pixels whose four probes all miss it, and a glint or the
  // light's edge seen there is as rare and as bright as inside.
  const int w = cam.width, h = cam.height;
  std::vector<std::uint8_t> probed = through;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!probed[std::size_t(y) * std::size_t(w) + std::size_t(x)]) continue;
      for (int v = std::max(0, y - 1); v <= std::min(h - 1, y + 1); ++v)
        for (int u = std::max(0, x - 1); u <= std::min(w - 1, x + 1); ++u)
          through[std::size_t(v) * std::size_t(w) + std::size_t(u)] = 1;
    }
  std::vector<std::size_t> chosen;
  for (std::size_t p = 0; p < pixels; ++p)
    if (through[p]) chosen.push_back(p);
  out.count = chosen.size();
  if (chosen.empty()) {
    through.clear();
    return out;
  }
  if (!probes) {
    DenormalsZeroScope denormals;
    for (const std::size_t p : chosen) {
      out.sampled.push_back(std::uint32_t(p));
      out.var.push_back(
          lights_seen_variance(int(p % std::size_t(cam.width)), int(p / std::size_t(cam.width))));
      out.cost.push_back(kThroughRaysPerSample);
    }
    return out;
  }
  out.pilot_cost = 4.0 * double(pixels);
  const double per_pixel =
      std::max(0.0, budget - out.pilot_cost) / (kThroughRaysPerSample * double(chosen.size()));
  const int m = int(std::clamp(std::floor(per_pixel), 2.0, double(kThroughSamples)));
  const std::size_t every =
      per_pixel >= 2.0 ? 1 : std::size_t(std::ceil(2.0 / std::max(per_pixel, 1e-9)));
  std::vector<std::size_t> sampled;
  for (std::size_t k = 0; k < chosen.size(); k += every) sampled.push_back(chosen[k]);
  if (sampled.size() < 2) {
    through.clear();
    return out;
  }
  std::vector<double> var(sampled.size(), 0.0), cost(sampled.size(), 0.0);
  parallel_for(sampled.size(), 8, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    for (std::size_t k = begin; k < end; ++k) {
      const std::size_t p = sampled[k];
      const int x = int(p % std::size_t(cam.width)), y = int(p / std::size_t(cam.width));
      Rng rng(Rng::mix(options.seed ^ 0x2b992ddfa23249d6ULL, p));
      Integrator::Warm warm;
      double sum = 0.0, sum2 = 0.0, rays = 0.0;
      for (int s = 0; s < m; ++s) {
        const glm::dvec2 j = uniform2(rng);
        RenderStats st;
        const double l = channel_mean(
            integrator.radiance(camera_ray(cam, x + j.x, double(y) + j.y), rng, warm, st, nullptr,
                                {}, Integrator::FirstVertexTerms::kDirect, nullptr));
        const double v = std::isfinite(l) ? l : 0.0;
        sum += v;
        sum2 += v * v;
        rays += counted_rays(st) + 1.0;  // its view ray included
      }
      var[k] = std::max({0.0, (sum2 - sum * sum / m) / (m - 1.0), lights_seen_variance(x, y)});
      cost[k] = rays / m;
    }
  });
  for (std::size_t k = 0; k < sampled.size(); ++k) out.pilot_cost += cost[k] * m;
  out.sampled.assign(sampled.begin(), sampled.end());
  out.var = std::move(var);
  out.cost = std::move(cost);
  return out;
}

ThroughSplit through_split(const ThroughPilot& pilot, double e_other, double ts) {
  ThroughSplit out;
  const std::size_t n = pilot.sampled.size();
  if (n == 0 || pilot.count == 0 || !(ts > 0.0) || !std::isfinite(e_other)) return out;
  double v_mean = 0.0, c_mean = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    v_mean += pilot.var[i] / double(n);
    c_mean += pilot.cost[i] / double(n);
  }
  if (!(v_mean > 0.0) || !(c_mean > 0.0) || !std::isfinite(v_mean)) return out;
  // Each pixel's v and c: its window's sampled pixels (summed-area tables) and the prior.
  const int w = pilot.width, h = pilot.height;
  const std::size_t stride = std::size_t(w) + 1;
  std::vector<double> sv(stride * std::size_t(h + 1), 0.0), sc(sv.size(), 0.0), sn(sv.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t p = pilot.sampled[i];
    const std::size_t at = (p / std::size_t(w) + 1) * stride + p % std::size_t(w) + 1;
    sv[at] = pilot.var[i];
    sc[at] = pilot.cost[i];
    sn[at] = 1.0;
  }
  for (int y = 1; y <= h; ++y)
    for (int x = 1; x <= w; ++x) {
      const std::size_t a = std::size_t(y) * stride + std::size_t(x);
      for (std::vector<double>* t : {&sv, &sc, &sn})
        (*t)[a] += (*t)[a - 1] + (*t)[a - stride] - (*t)[a - stride - 1];
    }
  const auto box = [&](const std::vector<double>& t, int x0, int y0, int x1, int y1) {
    return t[std::size_t(y1) * stride + std::size_t(x1)] -
           t[std::size_t(y0) * stride + std::size_t(x1)] -
           t[std::size_t(y1) * stride + std::size_t(x0)] +
           t[std::size_t(y0) * stride + std::size_t(x0)];
  };
  std::vector<std::uint32_t> at;  // the pixels that meet one
  std::vector<double> v, c;       // theirs
  at.reserve(pilot.count);
  for (std::size_t p = 0; p < pilot.pixels_through.size(); ++p) {
    if (!pilot.pixels_through[p]) continue;
    const int x = int(p % std::size_t(w)), y = int(p / std::size_t(w));
    const int x0 = std::max(0, x - kThroughWindow), x1 = std::min(w, x + kThroughWindow + 1);
    const int y0 = std::max(0, y - kThroughWindow), y1 = std::min(h, y + kThroughWindow + 1);
    const double k = box(sn, x0, y0, x1, y1);
    at.push_back(std::uint32_t(p));
    v.push_back((box(sv, x0, y0, x1, y1) + kThroughPrior * v_mean) / (k + kThroughPrior));
    c.push_back((box(sc, x0, y0, x1, y1) + kThroughPrior * c_mean) / (k + kThroughPrior));
  }
  std::vector<double> k(at.size(), 1.0);
  const auto settle = [&](double lambda) {  // each K at lambda, and sqrt(T / E) they give
    double e = e_other, t = ts;
    for (std::size_t i = 0; i < at.size(); ++i) {
      k[i] = std::clamp(lambda * std::sqrt(v[i] / c[i]), 1.0, double(kMaxThroughSplit));
      e += v[i] / k[i];
      t += (k[i] - 1.0) * c[i];
    }
    return std::sqrt(t / e);
  };
  double lambda = settle(0.0);
  for (int it = 0; it < 64; ++it) {
    const double next = settle(lambda);
    if (!std::isfinite(next)) return out;
    const bool done = std::abs(next - lambda) <= 1e-4 * lambda;
    lambda = next;
    if (done) break;
  }
  settle(lambda);
  out.k.assign(pilot.pixels_through.size(), 0);
  double sum = 0.0;
  for (std::size_t i = 0; i < at.size(); ++i) {
    const int ki = int(std::max(1L, std::lround(k[i])));
    out.k[at[i]] = std::uint8_t(ki);
    out.max = std::max(out.max, ki);
    sum += ki;
  }
  out.mean = sum / double(at.size());
  if (out.max == 1) out.k.clear();
  return out;
}

}  // namespace speclink
