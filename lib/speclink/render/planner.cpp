#include "speclink/render/planner.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>

#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

// Photons per pixel and camera sample, at the least and the most.
constexpr double kMinRatio = 1.0, kMaxRatio = 64.0;
// The camera side takes a tile from light tracing only where the error it removes is worth this
// many times its cost at the rate photons remove error (the pilot's variances come from a few
// samples), and only where it sees at least this share of light tracing's caustic there (a
// technique that sees nothing has no variance to measure).
constexpr double kMargin = 2.0, kSeenShare = 0.5;
// Photons of light tracing's pilot, per light: at least this many, else one per pixel.
constexpr std::uint64_t kPilotPhotons = 65536;
// Pilot camera samples: a run of kRun consecutive pixels across the middle row of each tile (so
// that the connections' warm seeds work as in the render), two samples per pixel (the pair's
// difference estimates the variance of one sample of the pixel).
constexpr int kRun = 4;
// The pilot's estimate of the rest of a pixel (direct light, what lies behind mirrors and glass)
// averages this many stratified samples, as the render's are.
constexpr std::uint32_t kStrata = 4;
// Fewer pilot pixels of a kind than this in a tile: its kPathsOnly choice is the image's.
constexpr int kFewPixels = 2;

double cost_of(const RenderStats& s) {
  return double(s.rays) + kSolverRayCost * double(s.solver_rays);
}

// One estimator's pilot moments: summed pair variance, cost per evaluation, values, pixels.
struct Moments {
  double var = 0.0, cost = 0.0, sum = 0.0;
  int pixels = 0;
  void add(double a, double b, double cost_a, double cost_b) {
    var += 0.5 * (a - b) * (a - b);
    cost += 0.5 * (cost_a + cost_b);
    sum += 0.5 * (a + b);
    ++pixels;
  }
  void add(const Moments& o) {
    var += o.var;
    cost += o.cost;
    sum += o.sum;
    pixels += o.pixels;
  }
  // Variance x cost per pilot pixel squared: the inverse of the efficiency (a scale-free
  // comparison of two estimators over the same pixels).
  double work() const { return pixels > 0 ? var * cost / (double(pixels) * pixels) : 0.0; }
};

// Whether kMis's paths alone beat it with connections over the same pixels. Path tracing of a
// small light's caustic is heavy-tailed: a pilot's few paths mostly miss the light and show
// little variance, so they must also have seen kSeenShare of what the connections saw.
bool paths_pay(const Moments& paths, const Moments& connected) {
  return paths.pixels > 0 && paths.work() < connected.work() &&
         paths.sum >= kSeenShare * connected.sum;
}

// Per light, the camera side with connections (the CausticMethod) and without (kMis's paths
// alone), at first diffuse vertices seen directly ([0]) and through mirrors and glass ([1]).
struct CameraMoments {
  std::array<Moments, 2> connected, paths;
};

struct TileMoments {
  int pixels = 0;                 // pilot pixels
  std::array<int, 2> seen{0, 0};  // of those, with a first diffuse vertex seen directly / not
  // The camera pass without its first vertex's caustics, per sample: over all pilot pixels, and
  // over those whose both samples see the first vertex directly.
  double base_var = 0.0, base_cost = 0.0, direct_var = 0.0;
  std::vector<CameraMoments> lights;
};

// Light tracing's pilot of one light: per pixel the variance one photon adds (K = M sum v^2 -
// (sum v)^2 for splats v of M photons), per tile that summed, its caustic and landings, and the
// cost of a photon.
struct PhotonMoments {
  std::vector<double> k, sum, landed;  // per tile
  double landed_total = 0.0, cost = 0.0;
};

// The image's tiles.
struct Tiles {
  int width, height, nx, ny;
  std::size_t count() const { return std::size_t(nx) * std::size_t(ny); }
  int x0(std::size_t t) const { return int(t % std::size_t(nx)) * LightCoverage::kTile; }
  int y0(std::size_t t) const { return int(t / std::size_t(nx)) * LightCoverage::kTile; }
  int w(std::size_t t) const { return std::min(LightCoverage::kTile, width - x0(t)); }
  int h(std::size_t t) const { return std::min(LightCoverage::kTile, height - y0(t)); }
  double pixels(std::size_t t) const { return double(w(t)) * double(h(t)); }
  std::size_t of(int x, int y) const {
    return std::size_t(y / LightCoverage::kTile) * std::size_t(nx) +
           std::size_t(x / LightCoverage::kTile);
  }
};

PhotonMoments pilot_photons(const Integrator& integrator, const CameraModel& camera,
                            const Tiles& tiles, std::size_t li, std::uint64_t photons,
                            RenderStats& stats) {
  const std::size_t lights = integrator.scene().world().lights().size();
  LightCoverage all(tiles.width, tiles.height, lights);
  all.set_all(li, true);
  std::vector<std::uint64_t> one(lights, 0);
  one[li] = photons;
  const LightTracer lt(integrator.scene(), camera, integrator.options(), one, all);
  LightFilm film;
  film.moments = true;
  RenderStats st;
  lt.trace(film, st);
  stats.add(st);
  PhotonMoments pm;
  pm.k.assign(tiles.count(), 0.0);
  pm.sum.assign(tiles.count(), 0.0);
  pm.landed.assign(tiles.count(), 0.0);
  pm.cost = cost_of(st) / double(photons);
  for (std::size_t p = 0; p < film.pixels.size(); ++p) {
    const std::size_t t =
        tiles.of(int(p % std::size_t(tiles.width)), int(p / std::size_t(tiles.width)));
    const double sum = channel_mean(film.pixels[p]);
    pm.k[t] += std::max(0.0, double(photons) * film.squares[p] - sum * sum);
    pm.sum[t] += sum;
    pm.landed[t] += film.splats[p];
    pm.landed_total += film.splats[p];
  }
  return pm;
}

// The camera pass's pilot: per tile a run of pixels. Per pixel two samples of the radiance
// without the caustics of its first diffuse vertex (each the mean of kStrata stratified ones),
// and two of each light's camera-side caustic at the first diffuse vertex, with connections
// and, where kMis could go without, with path tracing alone.
std::vector<TileMoments> pilot_camera(const Integrator& integrator, const Camera& cam,
                                      const Tiles& tiles, const RenderOptions& options,
                                      const std::vector<std::uint8_t>& paths_choice) {
  const std::size_t lights = paths_choice.size();
  std::vector<TileMoments> moments(tiles.count());
  parallel_for(tiles.count(), 1, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    std::vector<std::uint8_t> flags(lights, LightModes::kLightTraced);
    // Per sample, kind of first vertex (seen directly, or not), light and estimator (0: with
    // connections, 1: paths alone): its caustic and cost, 0 where the sample's first vertex is
    // of the other kind (so that the pair's variance is that of the pixel's estimate of each).
    std::vector<double> value(8 * lights), cost(8 * lights);
    const auto at = [&](int s, int kind, std::size_t li, int paths) {
      return ((std::size_t(s) * 2 + std::size_t(kind)) * lights + li) * 2 + std::size_t(paths);
    };
    for (std::size_t t = begin; t < end; ++t) {
      TileMoments& m = moments[t];
      m.lights.assign(lights, {});
      const int y = std::min(tiles.y0(t) + LightCoverage::kTile / 2, cam.height - 1);
      const int x0 = std::min(tiles.x0(t) + (LightCoverage::kTile - kRun) / 2, cam.width - 1);
      Integrator::Warm warm;
      for (int x = x0; x < std::min(x0 + kRun, cam.width); ++x) {
        ++m.pixels;
        const std::uint64_t pixel = std::uint64_t(y) * std::uint64_t(cam.width) + std::uint64_t(x);
        Rng rng(Rng::mix(options.seed ^ 0x6a09e667f3bcc909ULL, pixel));
        std::fill(value.begin(), value.end(), 0.0);
        std::fill(cost.begin(), cost.end(), 0.0);
        double base[2], base_cost[2];
        bool direct[2] = {false, false}, seen[2][2] = {{false, false}, {false, false}};
        for (int s = 0; s < 2; ++s) {
          base[s] = base_cost[s] = 0.0;
          const std::uint64_t pattern =
              Rng::mix(options.seed ^ 0xbb67ae8584caa73bULL, 2 * pixel + std::uint64_t(s));
          for (std::uint32_t k = 0; k < kStrata; ++k) {
            const PixelSample ps{k, kStrata, pattern};
            const glm::dvec2 j = ps.point(kJitterDimension);
            RenderStats st;
            base[s] += channel_mean(integrator.radiance(camera_ray(cam, x + j.x, y + j.y), rng,
                                                        warm, st, &ps, {}, false)) /
                       kStrata;
            base_cost[s] += cost_of(st) / kStrata;
          }
          const glm::dvec2 jitter = uniform2(rng);
          const std::optional<Integrator::FirstVertex> v =
              integrator.first_vertex(camera_ray(cam, x + jitter.x, y + jitter.y), rng);
          if (!v) continue;
          const int kind = v->direct_view ? 0 : 1;
          direct[s] = v->direct_view;
          seen[s][kind] = true;
          for (std::size_t li = 0; li < lights; ++li) {
            std::fill(flags.begin(), flags.end(), LightModes::kLightTraced);  // li alone counts
            for (const int paths : {0, 1}) {
              if (paths && !paths_choice[li]) continue;
              flags[li] = paths ? LightModes::kPathsOnly : 0;
              RenderStats sc;
              const glm::dvec3 e = integrator.caustic_irradiance(v->x, v->n, rng, warm, sc, nullptr,
                                                                 LightModes{flags, true});
              value[at(s, kind, li, paths)] =
                  channel_mean(v->weight * v->albedo * e) / std::numbers::pi;
              cost[at(s, kind, li, paths)] = cost_of(sc);
            }
          }
        }
        // One stratified mean's variance, as one sample's.
        const double var = 0.5 * (base[0] - base[1]) * (base[0] - base[1]) * kStrata;
        m.base_var += var;
        m.base_cost += 0.5 * (base_cost[0] + base_cost[1]);
        if (direct[0] && direct[1]) m.direct_var += var;
        for (int kind = 0; kind < 2; ++kind) {
          if (!seen[0][kind] && !seen[1][kind]) continue;
          ++m.seen[std::size_t(kind)];
          for (std::size_t li = 0; li < lights; ++li)
            for (const int paths : {0, 1}) {
              if (paths && !paths_choice[li]) continue;
              CameraMoments& cm = m.lights[li];
              (paths ? cm.paths : cm.connected)[std::size_t(kind)].add(
                  value[at(0, kind, li, paths)], value[at(1, kind, li, paths)],
                  cost[at(0, kind, li, paths)], cost[at(1, kind, li, paths)]);
            }
        }
      }
    }
  });
  return moments;
}

}  // namespace

RenderPlan plan_render(const Integrator& integrator, const CameraModel& camera,
                       const RenderOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const RenderScene& scene = integrator.scene();
  const Camera& cam = camera.camera();
  const std::vector<Light>& light_list = scene.world().lights();
  const std::size_t lights = light_list.size();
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
  const Tiles tiles{cam.width, cam.height, plan.coverage.tiles_x(), plan.coverage.tiles_y()};
  // Whether kMis's paths alone are a choice for a light (its chains can be path traced).
  std::vector<std::uint8_t> paths_choice(lights, 0);
  for (std::size_t li = 0; li < lights; ++li)
    paths_choice[li] = options.caustics == CausticMethod::kMis && !is_delta(light_list[li]);

  const std::uint64_t photons = std::max<std::uint64_t>(kPilotPhotons, std::uint64_t(pixels));
  std::vector<PhotonMoments> photon_moments;
  for (std::size_t li = 0; li < lights; ++li)
    photon_moments.push_back(
        pilot_photons(integrator, camera, tiles, li, photons, plan.pilot_stats));
  const std::vector<TileMoments> moments =
      pilot_camera(integrator, cam, tiles, options, paths_choice);

  // What the render costs besides its photons: once, the guide and this pilot; per camera
  // sample, the camera pass without first-vertex caustics (scaled from the pilot's pixels).
  double fixed_cost = double(integrator.guide_rays());
  for (const PhotonMoments& pm : photon_moments) fixed_cost += pm.cost * double(photons);
  double base_cost = 0.0;
  for (std::size_t t = 0; t < tiles.count(); ++t) {
    const TileMoments& m = moments[t];
    plan.pilot_camera_samples += std::uint64_t(2 * m.pixels);
    fixed_cost += 2.0 * kStrata * m.base_cost;
    for (const CameraMoments& cm : m.lights)
      for (int k = 0; k < 2; ++k)
        fixed_cost += 2.0 * (cm.connected[std::size_t(k)].cost + cm.paths[std::size_t(k)].cost);
    if (m.pixels > 0) base_cost += tiles.pixels(t) / m.pixels * m.base_cost;
  }

  for (std::size_t li = 0; li < lights; ++li) {
    LightPlan& lp = plan.lights[li];
    const PhotonMoments& pm = photon_moments[li];
    // Connections or kMis's paths alone, per tile, for the first diffuse vertices behind mirrors
    // and glass (the image's choice where the tile has few of them), and for those seen
    // directly where light tracing leaves them to the camera side: the smaller variance x cost.
    Moments image_connected, image_paths;
    for (const TileMoments& m : moments)
      for (int k = 0; k < 2; ++k) {
        image_connected.add(m.lights[li].connected[std::size_t(k)]);
        image_paths.add(m.lights[li].paths[std::size_t(k)]);
      }
    const bool image_paths_only = paths_choice[li] && paths_pay(image_paths, image_connected);
    // Per tile, the camera side at the points seen directly (per sample over the tile's pixels).
    std::vector<double> direct_var(tiles.count(), 0.0), direct_cost(tiles.count(), 0.0);
    std::vector<double> direct_mean(tiles.count(), 0.0), base_direct_var(tiles.count(), 0.0);
    double through_cost = 0.0;  // behind mirrors and glass, per sample over the image
    for (std::size_t t = 0; t < tiles.count(); ++t) {
      const TileMoments& m = moments[t];
      const CameraMoments& cm = m.lights[li];
      const double scale = m.pixels > 0 ? tiles.pixels(t) / m.pixels : 0.0;
      const bool paths_direct = paths_choice[li] && paths_pay(cm.paths[0], cm.connected[0]);
      const Moments& direct = paths_direct ? cm.paths[0] : cm.connected[0];
      direct_var[t] = scale * direct.var;
      direct_cost[t] = scale * direct.cost;
      direct_mean[t] = m.pixels > 0 ? direct.sum / m.pixels : 0.0;
      base_direct_var[t] = scale * m.direct_var;
      bool paths_only = image_paths_only;
      if (paths_choice[li] && cm.paths[1].pixels >= kFewPixels)
        paths_only = paths_pay(cm.paths[1], cm.connected[1]);
      plan.coverage.set_paths_only(tiles.x0(t) / LightCoverage::kTile,
                                   tiles.y0(t) / LightCoverage::kTile, li, paths_only);
      through_cost += scale * (paths_only ? cm.paths[1] : cm.connected[1]).cost;
    }
    // Which tiles seen directly light tracing keeps, and N = r S P photons: the plan with the
    // smallest error x time over those tiles. With the camera side on a set C of them, the error
    // is E = K / N + B (K: light tracing's per photon over the rest; B: the camera pass's per
    // sample over all of them, its caustics in C included, over S) and the time T = T0 + N c
    // (T0: the fixed cost F and S times the camera pass's per sample over the image, C's
    // caustics included), so the best N is sqrt(K T0 / (B c)). Tiles go to the camera side in
    // the order of the light-tracing error they carry per unit of camera cost; every prefix of
    // that order is scored and the best kept.
    struct Candidate {
      std::size_t tile;
      double k, var, cost, key;
    };
    double k_all = 0.0, b_all = 0.0;
    std::vector<Candidate> order;
    for (std::size_t t = 0; t < tiles.count(); ++t) {
      if (moments[t].seen[0] == 0) continue;
      // Where few pilot photons landed their K says little: photons that reach a pixel with
      // probability q and carry its value I add I^2 / q, with q at most (landed + 1) / M per
      // tile and I the camera side's mean there.
      const double tile_pixels = tiles.pixels(t);
      const double k_t =
          std::max(pm.k[t], tile_pixels * tile_pixels * direct_mean[t] * direct_mean[t] *
                                double(photons) / (pm.landed[t] + 1.0));
      k_all += k_t;
      b_all += base_direct_var[t];
      // The camera side can take the tile only where it measured a variance and sees at least
      // kSeenShare of light tracing's caustic there.
      if (direct_var[t] > 0.0 && direct_mean[t] >= kSeenShare * pm.sum[t] / tile_pixels)
        order.push_back(
            {t, k_t, direct_var[t], direct_cost[t], k_t / std::max(1e-300, direct_cost[t])});
    }
    std::sort(order.begin(), order.end(), [](const Candidate& a, const Candidate& b) {
      return a.key != b.key ? a.key > b.key : a.tile < b.tile;
    });
    const double camera_all = base_cost + through_cost;
    // The score of the plan with the first m candidates on the camera side, and its ratio.
    const auto score = [&](double k, double b, double camera_cost, double* ratio_out) {
      const double t0 = fixed_cost + samples * camera_cost;
      if (!(k > 0.0) || !(pm.cost > 0.0)) {
        *ratio_out = 0.0;
        return (b / samples) * t0;
      }
      double r =
          b > 0.0 ? std::sqrt(k * t0 * samples / (b * pm.cost)) / (samples * pixels) : kMaxRatio;
      r = std::clamp(r, kMinRatio, kMaxRatio);
      *ratio_out = r;
      const double n = r * samples * pixels;
      return (k / n + b / samples) * (t0 + n * pm.cost);
    };
    double k = k_all, b = b_all, camera_sum = camera_all, ratio = 0.0;
    double best = score(k, b, camera_sum, &ratio);
    std::size_t best_m = 0;
    for (std::size_t m = 0; m < order.size(); ++m) {
      k -= std::min(k, order[m].k);
      b += order[m].var;
      camera_sum += order[m].cost;
      double r = 0.0;
      // The camera side must win by kMargin (its pilot variances come from a few samples).
      const double sc = kMargin * score(k, b, camera_sum, &r);
      if (sc < best) {
        best = sc / kMargin;
        best_m = m + 1;
      }
    }
    std::vector<std::uint8_t> traced(tiles.count(), 1);
    for (std::size_t m = 0; m < best_m; ++m) traced[order[m].tile] = 0;
    k = k_all;
    b = b_all;
    camera_sum = camera_all;
    for (std::size_t m = 0; m < best_m; ++m) {
      k -= std::min(k, order[m].k);
      b += order[m].var;
      camera_sum += order[m].cost;
    }
    score(k, b, camera_sum, &ratio);
    for (std::size_t t = 0; t < tiles.count(); ++t) {
      const int tx = tiles.x0(t) / LightCoverage::kTile, ty = tiles.y0(t) / LightCoverage::kTile;
      const bool seen_directly = moments[t].seen[0] > 0;
      // No point seen directly: light tracing may take the tile (a point the pilot missed).
      const bool lt = ratio > 0.0 && (traced[t] || !seen_directly);
      plan.coverage.set(tx, ty, li, lt);
      if (seen_directly) ++(lt ? lp.tiles_traced : lp.tiles_camera);
      if (plan.coverage.paths_only(li, tiles.x0(t), tiles.y0(t)) &&
          (moments[t].seen[1] > 0 || (seen_directly && !lt)))
        ++lp.tiles_paths_only;
    }
    if (ratio == 0.0) continue;  // nothing of its caustics reached the camera: the camera side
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
