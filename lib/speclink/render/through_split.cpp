#include "speclink/render/through_split.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/camera.h"
#include "speclink/render/light_tracer.h"
#include "speclink/render/planner.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

constexpr int kThroughSamples = 16;
constexpr double kThroughRaysPerSample = 4.0;  // the budget's guess before the pilot measures

// Whether one of the four fixed points of pixel (x, y) meets a mirror or glass point cloud first:
// what decides a pixel's split, on no sample of it.
bool meets_cloud_first(const Integrator& integrator, const Camera& cam, int x, int y) {
  for (const glm::dvec2 at : {glm::dvec2(0.25, 0.25), glm::dvec2(0.75, 0.25),
                              glm::dvec2(0.25, 0.75), glm::dvec2(0.75, 0.75)})
    if (integrator.meets_specular_cloud_first(camera_ray(cam, x + at.x, double(y) + at.y)))
      return true;
  return false;
}

}  // namespace

ThroughPilot pilot_through(const Integrator& integrator, const Camera& cam,
                           const RenderOptions& options, double budget) {
  ThroughPilot out;
  const std::size_t pixels = std::size_t(cam.width) * std::size_t(cam.height);
  const World& world = integrator.scene().world();
  bool clouds = false;  // a mirror or glass point cloud to meet
  for (std::uint32_t id = 0; id < world.object_count(); ++id)
    clouds = clouds || (world.object(id).backend == WorldObject::Backend::kCloud &&
                        world.material(world.object(id).material_id).specular());
  // Not even four probes per pixel and two samples for a tenth of them: none.
  if (!clouds || pixels == 0 || !(budget >= 4.8 * double(pixels))) return out;
  std::vector<std::uint8_t>& through = out.pixels_through;
  through.assign(pixels, 0);
  parallel_for(pixels, 256, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    for (std::size_t p = begin; p < end; ++p)
      through[p] = meets_cloud_first(integrator, cam, int(p % std::size_t(cam.width)),
                                     int(p / std::size_t(cam.width)));
  });
  std::vector<std::size_t> chosen;
  for (std::size_t p = 0; p < pixels; ++p)
    if (through[p]) chosen.push_back(p);
  out.share = double(chosen.size()) / double(pixels);
  out.pilot_cost = 4.0 * double(pixels);
  if (chosen.empty()) return out;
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
      var[k] = std::max(0.0, (sum2 - sum * sum / m) / (m - 1.0));
      cost[k] = rays / m;
    }
  });
  for (std::size_t k = 0; k < sampled.size(); ++k) {
    out.var += var[k] / double(sampled.size());
    out.cost += cost[k] / double(sampled.size());
    out.pilot_cost += cost[k] * m;
  }
  out.pixels = int(sampled.size());
  return out;
}

int through_split(const ThroughPilot& pilot, double p_through, double e_other, double ts) {
  const double v = pilot.var, c = pilot.cost;
  if (!(p_through > 0.0) || !(v > 0.0) || !(c > 0.0) || !std::isfinite(v)) return 1;
  double k = 1.0;
  for (int it = 0; it < 32; ++it) {
    const double e = e_other + p_through * v / k;
    const double next = std::clamp(std::sqrt(v * (ts + p_through * (k - 1.0) * c) / (c * e)), 1.0,
                                   double(kMaxThroughSplit));
    if (!std::isfinite(next)) return 1;
    if (std::abs(next - k) < 0.01) {
      k = next;
      break;
    }
    k = next;
  }
  return int(std::lround(k));
}

}  // namespace speclink
