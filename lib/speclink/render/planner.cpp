#include "speclink/render/planner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

// Photons per pixel and camera sample when the pilot leaves the choice open (bounds of the
// budget rule): below the lower one light tracing's image is mostly empty pixels, above the
// upper one a render's time goes to photons whatever the camera pass would gain.
constexpr double kMinRatio = 0.25, kMaxRatio = 256.0;
// The camera-side technique takes a tile only where it is this much more efficient (the pilot's
// variances come from a few samples), and only where it sees at least this share of the light
// tracing's caustic there (a technique that sees nothing has no variance to measure).
constexpr double kMargin = 2.0, kSeenShare = 0.5;
// Pilot camera samples: a run of kRun consecutive pixels across the middle row of each tile (so
// that the connections' warm seeds work as in the render), two samples per pixel.
constexpr int kRun = 4, kPairs = 2;

double cost_of(const RenderStats& s) {
  return double(s.rays) + kSolverRayCost * double(s.solver_rays);
}

struct TileMoments {
  int pixels = 0;  // pilot pixels
  int direct = 0;  // pilot samples that see a diffuse point directly
  double base_var = 0.0, base_cost = 0.0;
  std::vector<double> var, cost, mean;  // per light: the camera-side caustic's
};

}  // namespace

RenderPlan plan_render(const Integrator& integrator, const CameraModel& camera,
                       const RenderOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const RenderScene& scene = integrator.scene();
  const Camera& cam = camera.camera();
  const std::size_t lights = scene.world().lights().size();
  const double pixels = double(cam.width) * double(cam.height);
  const double samples = double(options.samples);
  RenderPlan plan;
  plan.photons.assign(lights, 0);
  plan.lights.assign(lights, {});
  plan.coverage = LightCoverage(cam.width, cam.height, lights);
  if (options.light_paths == 0.0 || options.caustics == CausticMethod::kNone ||
      scene.casters().empty() || lights == 0)
    return plan;
  if (options.light_paths > 0.0) {
    for (std::size_t li = 0; li < lights; ++li) {
      plan.photons[li] = std::uint64_t(std::llround(options.light_paths * samples * pixels));
      plan.lights[li].photons = plan.photons[li];
      plan.lights[li].photons_per_sample = options.light_paths;
      plan.coverage.set_all(li, true);
    }
    return plan;
  }
  plan.piloted = true;
  const int tx_n = plan.coverage.tiles_x(), ty_n = plan.coverage.tiles_y();
  const std::size_t tiles = std::size_t(tx_n) * std::size_t(ty_n);
  const auto tile_of = [&](std::size_t p) {
    const int x = int(p % std::size_t(cam.width)), y = int(p / std::size_t(cam.width));
    return std::size_t(y / LightCoverage::kTile) * std::size_t(tx_n) +
           std::size_t(x / LightCoverage::kTile);
  };

  // Light tracing's pilot, one light at a time: per pixel the variance one photon adds
  // (K = M sum v^2 - (sum v)^2 for splats v of M photons), where its splats land, and its cost.
  const std::uint64_t pilot_photons = std::max<std::uint64_t>(65536, std::uint64_t(pixels));
  std::vector<std::vector<double>> k_pixel(lights);
  std::vector<std::vector<double>> landed(lights, std::vector<double>(tiles, 0.0));
  std::vector<std::vector<double>> lt_sum(lights, std::vector<double>(tiles, 0.0));
  std::vector<double> landed_total(lights, 0.0), photon_cost(lights, 0.0);
  LightCoverage all(cam.width, cam.height, lights);
  for (std::size_t li = 0; li < lights; ++li) all.set_all(li, true);
  for (std::size_t li = 0; li < lights; ++li) {
    std::vector<std::uint64_t> one(lights, 0);
    one[li] = pilot_photons;
    const LightTracer lt(scene, camera, integrator.options(), one, all);
    LightFilm film;
    film.moments = true;
    RenderStats st;
    lt.trace(film, st);
    plan.pilot_stats.add(st);
    photon_cost[li] = cost_of(st) / double(pilot_photons);
    k_pixel[li].assign(film.pixels.size(), 0.0);
    for (std::size_t p = 0; p < film.pixels.size(); ++p) {
      const double sum = channel_mean(film.pixels[p]);
      k_pixel[li][p] = std::max(0.0, double(pilot_photons) * film.squares[p] - sum * sum);
      landed[li][tile_of(p)] += film.splats[p];
      lt_sum[li][tile_of(p)] += sum;
      landed_total[li] += film.splats[p];
    }
  }

  // The camera pass's pilot: per tile a run of pixels, two samples each; per sample the radiance
  // with every light's caustics at a directly seen point left out (what the camera pass costs
  // where light tracing carries them all), and per light the camera-side caustic there.
  std::vector<std::uint8_t> all_traced(lights, 1), only(lights, 1);
  std::vector<TileMoments> moments(tiles);
  parallel_for(tiles, 1, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    std::vector<std::uint8_t> skip(lights, 1);
    for (std::size_t t = begin; t < end; ++t) {
      TileMoments& m = moments[t];
      m.var.assign(lights, 0.0);
      m.cost.assign(lights, 0.0);
      m.mean.assign(lights, 0.0);
      const int tx = int(t % std::size_t(tx_n)), ty = int(t / std::size_t(tx_n));
      const int y = std::min(ty * LightCoverage::kTile + LightCoverage::kTile / 2, cam.height - 1);
      const int x0 = tx * LightCoverage::kTile + (LightCoverage::kTile - kRun) / 2;
      Integrator::Warm warm;
      for (int x = std::min(x0, cam.width - 1); x < std::min(x0 + kRun, cam.width); ++x) {
        ++m.pixels;
        double base[kPairs];
        std::vector<double> caustic(kPairs * lights, 0.0);
        for (int s = 0; s < kPairs; ++s) {
          const std::uint64_t pixel =
              std::uint64_t(y) * std::uint64_t(cam.width) + std::uint64_t(x);
          Rng rng(
              Rng::mix(options.seed ^ 0x6a09e667f3bcc909ULL, pixel * kPairs + std::uint64_t(s)));
          const glm::dvec2 jitter = uniform2(rng);
          const Ray ray = camera_ray(cam, x + jitter.x, y + jitter.y);
          RenderStats st;
          base[s] = channel_mean(integrator.radiance(ray, rng, warm, st, nullptr, all_traced));
          m.base_cost += cost_of(st);
          const std::optional<Integrator::DirectView> dv = integrator.direct_view(ray);
          if (!dv) continue;
          ++m.direct;
          for (std::size_t li = 0; li < lights; ++li) {
            std::fill(skip.begin(), skip.end(), 1);
            skip[li] = 0;
            RenderStats sc;
            const glm::dvec3 e =
                integrator.caustic_irradiance(dv->x, dv->n, rng, warm, sc, nullptr, skip);
            const double c = channel_mean(dv->albedo * e) / std::numbers::pi;
            caustic[std::size_t(s) * lights + li] = c;
            m.cost[li] += cost_of(sc);
            m.mean[li] += c;
          }
        }
        m.base_var += 0.5 * (base[0] - base[1]) * (base[0] - base[1]);
        for (std::size_t li = 0; li < lights; ++li) {
          const double d = caustic[li] - caustic[lights + li];
          m.var[li] += 0.5 * d * d;
        }
      }
    }
  });

  for (const TileMoments& m : moments)
    plan.pilot_camera_samples += std::uint64_t(kPairs * m.pixels);
  // Per tile and light, the technique with the higher efficiency 1 / (variance x cost), both
  // per unit (a camera sample of each of the tile's pixels; one photon of the light).
  for (std::size_t li = 0; li < lights; ++li) {
    LightPlan& lp = plan.lights[li];
    for (std::size_t t = 0; t < tiles; ++t) {
      const TileMoments& m = moments[t];
      const int tx = int(t % std::size_t(tx_n)), ty = int(t / std::size_t(tx_n));
      if (m.direct == 0) {
        plan.coverage.set(tx, ty, li, true);  // no point seen directly: nothing to decide
        continue;
      }
      const int w = std::min(LightCoverage::kTile, cam.width - tx * LightCoverage::kTile);
      const int h = std::min(LightCoverage::kTile, cam.height - ty * LightCoverage::kTile);
      const double tile_pixels = double(w) * double(h);
      const double camera_var = tile_pixels * m.var[li] / m.pixels;
      const double camera_cost = tile_pixels * m.cost[li] / (kPairs * m.pixels);
      const double camera_mean = m.mean[li] / (kPairs * m.pixels);
      double lt_var = 0.0;
      for (int y = ty * LightCoverage::kTile; y < ty * LightCoverage::kTile + h; ++y)
        for (int x = tx * LightCoverage::kTile; x < tx * LightCoverage::kTile + w; ++x)
          lt_var += k_pixel[li][std::size_t(y) * std::size_t(cam.width) + std::size_t(x)];
      const double lt_cost =
          landed_total[li] > 0.0 ? photon_cost[li] * landed[li][t] / landed_total[li] : 0.0;
      const double lt_mean = lt_sum[li][t] / tile_pixels;
      const bool camera_side = camera_var > 0.0 && camera_mean >= kSeenShare * lt_mean &&
                               kMargin * camera_var * camera_cost < lt_var * lt_cost;
      plan.coverage.set(tx, ty, li, !camera_side);
      ++(camera_side ? lp.tiles_camera : lp.tiles_traced);
    }
  }

  // The camera pass's variance and cost per sample over the whole image, with the camera-side
  // caustics of the tiles it keeps; then per light N = S sqrt(K / var) sqrt(cost / cost_photon).
  double pilot_pixels = 0.0, camera_var = 0.0, camera_cost = 0.0;
  for (std::size_t t = 0; t < tiles; ++t) {
    const TileMoments& m = moments[t];
    const int tx = int(t % std::size_t(tx_n)), ty = int(t / std::size_t(tx_n));
    pilot_pixels += m.pixels;
    camera_var += m.base_var;
    camera_cost += m.base_cost / kPairs;
    for (std::size_t li = 0; li < lights; ++li)
      if (m.direct > 0 &&
          !plan.coverage.covers(li, tx * LightCoverage::kTile, ty * LightCoverage::kTile)) {
        camera_var += m.var[li];
        camera_cost += m.cost[li] / kPairs;
      }
  }
  camera_var *= pixels / std::max(1.0, pilot_pixels);
  camera_cost *= pixels / std::max(1.0, pilot_pixels);
  for (std::size_t li = 0; li < lights; ++li) {
    double k = 0.0;
    for (std::size_t p = 0; p < k_pixel[li].size(); ++p)
      if (plan.coverage.covers(li, int(p % std::size_t(cam.width)),
                               int(p / std::size_t(cam.width))))
        k += k_pixel[li][p];
    LightPlan& lp = plan.lights[li];
    if (!(k > 0.0) || !(photon_cost[li] > 0.0)) {
      // Nothing of this light's caustics reached the camera: the camera-side technique keeps it.
      plan.coverage.set_all(li, false);
      lp.tiles_camera += lp.tiles_traced;
      lp.tiles_traced = 0;
      continue;
    }
    double ratio = camera_var > 0.0 ? std::sqrt(k / camera_var) *
                                          std::sqrt(camera_cost / photon_cost[li]) / pixels
                                    : kMaxRatio;
    ratio = std::clamp(ratio, kMinRatio, kMaxRatio);
    // Three significant digits: what the log shows is what runs.
    const double unit = std::pow(10.0, std::floor(std::log10(ratio)) - 2.0);
    ratio = std::round(ratio / unit) * unit;
    lp.photons_per_sample = ratio;
    lp.photons = plan.photons[li] = std::uint64_t(std::llround(ratio * samples * pixels));
  }
  plan.pilot_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return plan;
}

}  // namespace speclink
