#include "speclink/render/planner.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numbers>

#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/sampling.h"
#include "speclink/render/through_split.h"

namespace speclink {
namespace {

// Photons per pixel and camera sample, at the least and the most.
constexpr double kMinRatio = 1.0, kMaxRatio = 64.0;
// The camera side takes a tile from light tracing only where the error it removes is worth this
// many times its cost at the rate photons remove error (the pilot's variances come from a few
// samples), and only where it sees at least this share of light tracing's caustic there (a
// technique that sees nothing has no variance to measure).
constexpr double kMargin = 2.0, kSeenShare = 0.5;
// Light tracing's pilot, per light: kPhotonShare photons per pixel and sample of the render
// (half the fewest it traces, kMinRatio), within these bounds.
constexpr double kPhotonShare = 0.5;
constexpr std::uint64_t kMinPilotPhotons = 65536, kMaxPilotPhotons = 1 << 20;
// The camera pass's pilot costs at most this share of the render it plans (in counted rays; the
// render's cost is that of the plan a probe of the pilot gives).
constexpr double kPilotShare = 0.1;
// The pilot's estimate of the rest of a pixel (direct light, what lies behind mirrors and glass)
// averages this many stratified samples, as the render's are.
constexpr std::uint32_t kStrata = 4;
// Pilot camera samples: per planning tile of `group` x `group` tiles, `rows` runs of `run`
// consecutive pixels (so that the connections' warm seeds work as in the render), two samples
// per pixel (the pair's difference estimates the variance of one sample of the pixel). From the
// largest to the smallest: the planner runs the largest its budget allows; the last is the
// probe that measures the cost of a pilot pixel.
struct Layout {
  int group, run, rows;
};
constexpr std::array<Layout, 8> kLayouts{
    {{1, 8, 4}, {1, 8, 2}, {1, 8, 1}, {1, 4, 1}, {1, 2, 1}, {1, 1, 1}, {2, 1, 1}, {4, 1, 1}}};
// Fewer pilot pixels of a kind than this in a tile: its kPathsOnly choice is the image's.
constexpr int kFewPixels = 2;
// Fewer of light tracing's pilot photons than this landed in a tile: its K is bounded below.
constexpr double kFewLandings = 16.0;
// The camera split the plan chooses per tile, at the most (its variances come from few samples).
constexpr int kMaxAutoSplit = 16;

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
  int pixels = 0;                    // pilot pixels of the caustics
  std::array<int, 2> seen{0, 0};     // of those, with a first diffuse vertex seen directly / not
  std::array<int, 2> samples{0, 0};  // their samples with a first diffuse vertex of each kind
  std::vector<CameraMoments> lights;
  // The camera pass without its first vertex's caustics, per sample, from its own (denser)
  // pilot pixels: its cost over them, its variance over those whose every sample sees a
  // diffuse point directly, and the share of their samples whose first diffuse vertex lies
  // behind mirrors and glass (summed over the pixels).
  int base_pixels = 0;
  double base_cost = 0.0, direct_var = 0.0, base_through = 0.0;
  // Its variance per sample summed over every pilot pixel, and that of its direct light alone
  // (without the first vertex's environment light: what the camera split's samples count).
  double base_var = 0.0, direct_light_var = 0.0;
  // The base pilot's samples of the camera side's caustics behind mirrors and glass, and their
  // cost per light.
  int through_samples = 0;
  std::vector<double> through_cost;
};

// Light tracing's pilot of one light: per pixel the variance one photon adds (K = M sum v^2 -
// (sum v)^2 for splats v of M photons), per tile that summed, its caustic and landings, and the
// cost of a photon.
struct PhotonMoments {
  std::vector<double> k, sum, landed;  // per tile
  double landed_total = 0.0, cost = 0.0;
};

// The image's planning tiles: `size` x `size` pixels, a multiple of LightCoverage::kTile.
struct Tiles {
  int width, height, size, nx, ny;
  Tiles(int width_, int height_, int group)
      : width(width_),
        height(height_),
        size(group * LightCoverage::kTile),
        nx((width_ + size - 1) / size),
        ny((height_ + size - 1) / size) {}
  std::size_t count() const { return std::size_t(nx) * std::size_t(ny); }
  int x0(std::size_t t) const { return int(t % std::size_t(nx)) * size; }
  int y0(std::size_t t) const { return int(t / std::size_t(nx)) * size; }
  int w(std::size_t t) const { return std::min(size, width - x0(t)); }
  int h(std::size_t t) const { return std::min(size, height - y0(t)); }
  double pixels(std::size_t t) const { return double(w(t)) * double(h(t)); }
  std::size_t of(int x, int y) const {
    return std::size_t(y / size) * std::size_t(nx) + std::size_t(x / size);
  }
};

// Light tracing's pilot of light li: the film of `photons` photons, with moments.
struct PhotonPilot {
  LightFilm film;
  std::uint64_t photons = 0;
  double cost = 0.0;  // counted rays
};
PhotonPilot pilot_photons(const Integrator& integrator, const CameraModel& camera, std::size_t li,
                          std::uint64_t photons, RenderStats& stats) {
  const Camera& cam = camera.camera();
  const std::size_t lights = integrator.scene().world().lights().size();
  LightCoverage all(cam.width, cam.height, lights);
  all.set_all(li, true);
  std::vector<std::uint64_t> one(lights, 0);
  one[li] = photons;
  const LightTracer lt(integrator.scene(), camera, integrator.options(), one, all);
  PhotonPilot pilot;
  pilot.film.moments = true;
  pilot.photons = photons;
  RenderStats st;
  lt.trace(pilot.film, st);
  stats.add(st);
  pilot.cost = counted_rays(st);
  return pilot;
}

// Its moments per planning tile.
PhotonMoments photon_moments_of(const PhotonPilot& pilot, const Tiles& tiles) {
  const LightFilm& film = pilot.film;
  PhotonMoments pm;
  pm.k.assign(tiles.count(), 0.0);
  pm.sum.assign(tiles.count(), 0.0);
  pm.landed.assign(tiles.count(), 0.0);
  pm.cost = pilot.cost / double(pilot.photons);
  for (std::size_t p = 0; p < film.pixels.size(); ++p) {
    const std::size_t t =
        tiles.of(int(p % std::size_t(tiles.width)), int(p / std::size_t(tiles.width)));
    const double sum = channel_mean(film.pixels[p]);
    pm.k[t] += std::max(0.0, double(pilot.photons) * film.squares[p] - sum * sum);
    pm.sum[t] += sum;
    pm.landed[t] += film.splats[p];
    pm.landed_total += film.splats[p];
  }
  return pm;
}

// The camera pass's pilot of the caustics: per planning tile the layout's runs of pixels, per
// pixel two samples of each light's camera-side caustic at the first diffuse vertex, with
// connections and, where kMis could go without, with path tracing alone. cost: the pilot's, in
// counted rays.
std::vector<TileMoments> pilot_camera(const Integrator& integrator, const Camera& cam,
                                      const Tiles& tiles, const Layout& layout,
                                      const RenderOptions& options,
                                      const std::vector<std::uint8_t>& paths_choice,
                                      double& cost_out) {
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
      for (int row = 0; row < layout.rows; ++row) {
        const int y =
            std::min(tiles.y0(t) + (2 * row + 1) * tiles.size / (2 * layout.rows), cam.height - 1);
        const int x0 = std::min(tiles.x0(t) + (tiles.size - layout.run) / 2, cam.width - 1);
        Integrator::Warm warm;
        for (int x = x0; x < std::min(x0 + layout.run, cam.width); ++x) {
          ++m.pixels;
          const std::uint64_t pixel =
              std::uint64_t(y) * std::uint64_t(cam.width) + std::uint64_t(x);
          Rng rng(Rng::mix(options.seed ^ 0x6a09e667f3bcc909ULL, pixel));
          std::fill(value.begin(), value.end(), 0.0);
          std::fill(cost.begin(), cost.end(), 0.0);
          bool seen[2][2] = {{false, false}, {false, false}};
          for (int s = 0; s < 2; ++s) {
            const glm::dvec2 jitter = uniform2(rng);
            const std::optional<Integrator::FirstVertex> v =
                integrator.first_vertex(camera_ray(cam, x + jitter.x, y + jitter.y), rng);
            if (!v) continue;
            const int kind = v->direct_view ? 0 : 1;
            seen[s][kind] = true;
            ++m.samples[std::size_t(kind)];
            for (std::size_t li = 0; li < lights; ++li) {
              std::fill(flags.begin(), flags.end(), LightModes::kLightTraced);  // li alone counts
              for (const int paths : {0, 1}) {
                if (paths && !paths_choice[li]) continue;
                flags[li] = paths ? LightModes::kPathsOnly : 0;
                RenderStats sc;
                const glm::dvec3 e = integrator.caustic_irradiance(
                    v->x, v->n, rng, warm, sc, nullptr, LightModes{flags, true});
                value[at(s, kind, li, paths)] =
                    channel_mean(v->weight * v->albedo * e) / std::numbers::pi;
                cost[at(s, kind, li, paths)] = counted_rays(sc);
              }
            }
          }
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
    }
  });
  cost_out = 0.0;
  for (const TileMoments& m : moments) {
    for (const CameraMoments& cm : m.lights)
      for (int k = 0; k < 2; ++k)
        cost_out += 2.0 * (cm.connected[std::size_t(k)].cost + cm.paths[std::size_t(k)].cost);
  }
  return moments;
}

// The camera pass without its first vertices' caustics (direct light, what lies behind mirrors
// and glass), which costs a few rays a sample, per 8 x 8 tile: its cost per sample summed over
// its pilot pixels, and its variance per sample summed over those whose every sample sees a
// diffuse point directly.
struct BasePilot {
  struct Tile {
    int pixels = 0;
    double cost = 0.0, direct_var = 0.0, through = 0.0, var = 0.0, direct_light_var = 0.0;
    // The camera side's caustic at a first diffuse vertex behind mirrors and glass (one per
    // tile, the first the pattern meets), its cost per light, with connections.
    int through_samples = 0;
    std::vector<double> through_cost;
  };
  int nx = 0;
  std::vector<Tile> tiles;
  // The pilot's, in counted rays: all of it, and its connected samples' share.
  double cost = 0.0, through_cost = 0.0;
};

// Per 8 x 8 tile a grid x grid pattern of pixels, two samples each (each the mean of kStrata
// stratified ones, as the render's are), added to `pilot`.
void pilot_base(const Integrator& integrator, const Camera& cam, int grid,
                const RenderOptions& options, BasePilot& pilot) {
  const std::size_t lights = integrator.scene().world().lights().size();
  constexpr int kTile = LightCoverage::kTile;
  const int nx = (cam.width + kTile - 1) / kTile, ny = (cam.height + kTile - 1) / kTile;
  pilot.nx = nx;
  pilot.tiles.resize(std::size_t(nx) * std::size_t(ny));
  std::vector<BasePilot::Tile> added(pilot.tiles.size());
  parallel_for(added.size(), 1, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    std::vector<std::uint8_t> flags(lights, LightModes::kLightTraced);
    for (std::size_t t = begin; t < end; ++t) {
      BasePilot::Tile& b = added[t];
      b.through_cost.assign(lights, 0.0);
      const int tx = int(t % std::size_t(nx)) * kTile, ty = int(t / std::size_t(nx)) * kTile;
      Integrator::Warm warm;
      for (int gy = 0; gy < grid; ++gy)
        for (int gx = 0; gx < grid; ++gx) {
          // 1, 2 and 4 take distinct pixels (offsets 4; 2, 6; 1, 3, 5, 7).
          const int x = std::min(tx + (2 * gx + 1) * kTile / (2 * grid), cam.width - 1);
          const int y = std::min(ty + (2 * gy + 1) * kTile / (2 * grid), cam.height - 1);
          const std::uint64_t pixel =
              std::uint64_t(y) * std::uint64_t(cam.width) + std::uint64_t(x);
          Rng rng(Rng::mix(options.seed ^ 0x3c6ef372fe94f82bULL, pixel));
          Rng view_rng(Rng::mix(options.seed ^ 0x510e527fade682d1ULL, pixel));
          double base[2] = {0.0, 0.0}, direct_light[2] = {0.0, 0.0}, cost = 0.0;
          int through = 0;
          bool direct = true;
          for (int s = 0; s < 2; ++s) {
            const std::uint64_t pattern =
                Rng::mix(options.seed ^ 0xbb67ae8584caa73bULL, 2 * pixel + std::uint64_t(s));
            for (std::uint32_t k = 0; k < kStrata; ++k) {
              const PixelSample ps{k, kStrata, pattern};
              const glm::dvec2 j = ps.point(kJitterDimension);
              const Ray ray = camera_ray(cam, x + j.x, y + j.y);
              RenderStats st;
              glm::dvec3 env(0.0);  // the first vertex's environment light
              const glm::dvec3 l =
                  integrator.radiance(ray, rng, warm, st, &ps, {},
                                      Integrator::FirstVertexTerms::kNoCaustics, nullptr, &env);
              base[s] += channel_mean(l) / kStrata;
              direct_light[s] += channel_mean(l - env) / kStrata;
              cost +=
                  0.5 * (counted_rays(st) + 1.0) / kStrata;  // per sample, its view ray included
              const bool seen_directly = integrator.direct_view(ray).has_value();
              direct = direct && seen_directly;
              if (seen_directly) continue;
              const std::optional<Integrator::FirstVertex> v =
                  integrator.first_vertex(ray, view_rng);
              if (!v) continue;
              ++through;
              if (b.through_samples > 0) continue;
              ++b.through_samples;
              for (std::size_t li = 0; li < lights; ++li) {
                std::fill(flags.begin(), flags.end(), LightModes::kLightTraced);
                flags[li] = 0;  // li alone, with connections
                RenderStats sc;
                integrator.caustic_irradiance(v->x, v->n, view_rng, warm, sc, nullptr,
                                              LightModes{flags, false});
                b.through_cost[li] += counted_rays(sc);
              }
            }
          }
          ++b.pixels;
          b.cost += cost;
          b.through += through / (2.0 * kStrata);
          // One stratified mean's variance, as one sample's.
          const double var = 0.5 * (base[0] - base[1]) * (base[0] - base[1]) * kStrata;
          b.var += var;
          b.direct_light_var += 0.5 * (direct_light[0] - direct_light[1]) *
                                (direct_light[0] - direct_light[1]) * kStrata;
          if (direct) b.direct_var += var;
        }
    }
  });
  for (std::size_t t = 0; t < added.size(); ++t) {
    pilot.tiles[t].pixels += added[t].pixels;
    pilot.tiles[t].cost += added[t].cost;
    pilot.tiles[t].direct_var += added[t].direct_var;
    pilot.tiles[t].var += added[t].var;
    pilot.tiles[t].direct_light_var += added[t].direct_light_var;
    pilot.tiles[t].through += added[t].through;
    pilot.tiles[t].through_samples += added[t].through_samples;
    pilot.tiles[t].through_cost.resize(lights, 0.0);
    for (std::size_t li = 0; li < lights; ++li) {
      pilot.tiles[t].through_cost[li] += added[t].through_cost[li];
      pilot.cost += added[t].through_cost[li];
      pilot.through_cost += added[t].through_cost[li];
    }
    pilot.cost += 2.0 * kStrata * added[t].cost;
  }
}

// The base pilot's moments added to the planning tiles', in tile order (the sums do not depend
// on the thread count).
void add_base(const BasePilot& pilot, const Tiles& tiles, std::vector<TileMoments>& moments) {
  for (std::size_t t = 0; t < pilot.tiles.size(); ++t) {
    const int tx = int(t % std::size_t(pilot.nx)) * LightCoverage::kTile;
    const int ty = int(t / std::size_t(pilot.nx)) * LightCoverage::kTile;
    TileMoments& m = moments[tiles.of(tx, ty)];
    m.base_pixels += pilot.tiles[t].pixels;
    m.base_cost += pilot.tiles[t].cost;
    m.direct_var += pilot.tiles[t].direct_var;
    m.base_var += pilot.tiles[t].var;
    m.direct_light_var += pilot.tiles[t].direct_light_var;
    m.base_through += pilot.tiles[t].through;
    m.through_samples += pilot.tiles[t].through_samples;
    m.through_cost.resize(pilot.tiles[t].through_cost.size(), 0.0);
    for (std::size_t li = 0; li < m.through_cost.size(); ++li)
      m.through_cost[li] += pilot.tiles[t].through_cost[li];
  }
}

// One light's plan over the planning tiles.
struct LightDecision {
  double ratio = 0.0;        // photons per pixel and sample (unrounded); 0: none
  double camera_cost = 0.0;  // the camera side's caustics of the light per sample, over the image
  // The same with light tracing on every tile seen directly (the camera side's caustics only
  // behind mirrors and glass).
  double traced_ratio = 0.0, traced_camera_cost = 0.0;
  std::vector<std::uint8_t> traced;      // per tile: light tracing at the points seen directly
  std::vector<std::uint8_t> paths_only;  // per tile: kMis's paths alone
};

// Light li's plan from the pilot's moments, for a render of `samples` samples whose camera pass
// costs base_cost per sample (without the caustics of its first diffuse vertices).
LightDecision decide_light(std::size_t li, const Tiles& tiles,
                           const std::vector<TileMoments>& moments, const PhotonMoments& pm,
                           std::uint64_t photons, bool paths_choice, double samples,
                           double base_cost) {
  const double pixels = double(tiles.width) * double(tiles.height);
  LightDecision d;
  d.traced.assign(tiles.count(), 1);
  d.paths_only.assign(tiles.count(), 0);
  // Connections or kMis's paths alone, per tile, for the first diffuse vertices behind mirrors
  // and glass (the image's choice where the tile has few of them), and for those seen
  // directly where light tracing leaves them to the camera side: the smaller variance x cost.
  Moments image_connected, image_paths;
  for (const TileMoments& m : moments)
    for (int k = 0; k < 2; ++k) {
      image_connected.add(m.lights[li].connected[std::size_t(k)]);
      image_paths.add(m.lights[li].paths[std::size_t(k)]);
    }
  const bool image_paths_only = paths_choice && paths_pay(image_paths, image_connected);
  // The camera side behind mirrors and glass costs, per sample there, what the caustic pilot's
  // samples there cost (its tile's, else the image's); how many pixels see through them comes
  // from the base pilot, whose pixels are many more (a coarse pilot's few may see none).
  int through_samples = 0;
  for (const TileMoments& m : moments) through_samples += m.samples[1];
  const auto per_through_sample = [](const Moments& chosen, int n) {
    return n > 0 ? 2.0 * chosen.cost / n : 0.0;  // Moments::cost sums a pair's mean
  };
  Moments image_through;
  for (const TileMoments& m : moments)
    image_through.add((image_paths_only ? m.lights[li].paths : m.lights[li].connected)[1]);
  double image_through_cost = per_through_sample(image_through, through_samples);
  if (through_samples == 0) {  // the caustic pilot saw none: the base pilot's (connected) ones
    double cost = 0.0;
    int n = 0;
    for (const TileMoments& m : moments) {
      n += m.through_samples;
      if (li < m.through_cost.size()) cost += m.through_cost[li];
    }
    image_through_cost = n > 0 ? cost / n : 0.0;
  }
  // Per tile, the camera side at the points seen directly (per sample over the tile's pixels).
  std::vector<double> direct_var(tiles.count(), 0.0), direct_cost(tiles.count(), 0.0);
  std::vector<double> direct_mean(tiles.count(), 0.0), base_direct_var(tiles.count(), 0.0);
  double through_cost = 0.0;  // behind mirrors and glass, per sample over the image
  for (std::size_t t = 0; t < tiles.count(); ++t) {
    const TileMoments& m = moments[t];
    const CameraMoments& cm = m.lights[li];
    const double scale = m.pixels > 0 ? tiles.pixels(t) / m.pixels : 0.0;
    const bool paths_direct = paths_choice && paths_pay(cm.paths[0], cm.connected[0]);
    const Moments& direct = paths_direct ? cm.paths[0] : cm.connected[0];
    direct_var[t] = scale * direct.var;
    direct_cost[t] = scale * direct.cost;
    direct_mean[t] = m.pixels > 0 ? direct.sum / m.pixels : 0.0;
    base_direct_var[t] = m.base_pixels > 0 ? tiles.pixels(t) / m.base_pixels * m.direct_var : 0.0;
    bool paths_only = image_paths_only;
    if (paths_choice && cm.paths[1].pixels >= kFewPixels)
      paths_only = paths_pay(cm.paths[1], cm.connected[1]);
    d.paths_only[t] = paths_only;
    const double per_sample =
        m.samples[1] > 0
            ? per_through_sample(paths_only ? cm.paths[1] : cm.connected[1], m.samples[1])
            : image_through_cost;
    if (m.base_pixels > 0)
      through_cost += tiles.pixels(t) * (m.base_through / m.base_pixels) * per_sample;
  }
  // Which tiles seen directly light tracing keeps, and N = r S P photons: the plan with the
  // smallest error x time over those tiles. With the camera side on a set C of them, the error
  // is E = K / N + B (K: light tracing's per photon over the rest; B: the camera pass's per
  // sample over all of them, its caustics in C included, over S) and the time T = T0 + N c
  // (T0: S times the camera pass's per sample over the image, C's caustics included; the guide
  // and the pilot are spent whatever the plan), so the best N is sqrt(K T0 / (B c)), and the
  // photons per sample do not depend on S. Tiles go to the camera side in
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
    // Where fewer than kFewLandings pilot photons landed their K says little: photons that
    // reach a pixel with probability q and carry its value I add I^2 / q, with q at most
    // (landed + 1) / M per tile and I the camera side's mean there (from a few pilot pixels,
    // and heavy-tailed: where more photons landed, their own K is the better estimate).
    const double tile_pixels = tiles.pixels(t);
    const double k_t =
        pm.landed[t] >= kFewLandings
            ? pm.k[t]
            : std::max(pm.k[t], tile_pixels * tile_pixels * direct_mean[t] * direct_mean[t] *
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
    const double t0 = samples * camera_cost;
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
  double k = k_all, b = b_all, camera_sum = camera_all;
  double best = score(k, b, camera_sum, &d.traced_ratio);
  d.traced_camera_cost = through_cost;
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
  for (std::size_t m = 0; m < best_m; ++m) d.traced[order[m].tile] = 0;
  k = k_all;
  b = b_all;
  camera_sum = camera_all;
  for (std::size_t m = 0; m < best_m; ++m) {
    k -= std::min(k, order[m].k);
    b += order[m].var;
    camera_sum += order[m].cost;
  }
  score(k, b, camera_sum, &d.ratio);
  d.camera_cost = camera_sum - base_cost;
  return d;
}

// The camera split per planning tile (RenderOptions::camera_split; docs/method.md section 2.5,
// step 5). Uniformly more samples lower
// the camera pass's summed variance E at the rate E / T of its cost T (E ~ 1 / S, T ~ S for S
// samples): V_c, C_c per sample the caustics the plan leaves to the camera side (the caustic
// pilot's moments of the technique chosen), V_b, C_b the rest (the base pilot's), E S = sum_t P_t
// (V_b + V_c) and T / S = sum_t P_t (C_b + C_c) over the tiles' pixels P_t. A tile's direct
// light (variance V_d per sample) over K S samples lowers it at the rate V_d / (K^2 S^2 C_b):
// more samples pay there until that falls to E / T, at K = sqrt(V_d T / (C_b E)) / S. (Light
// tracing's photons are set where their rate meets the camera pass's, so its E / T stands for
// the render's.)
void plan_split(const Tiles& tiles, const std::vector<TileMoments>& moments, int group,
                const ThroughPilot& through, RenderPlan& plan) {
  const LightCoverage& cov = plan.coverage;
  plan.split.assign(std::size_t(cov.tiles_x()) * std::size_t(cov.tiles_y()), 1);
  std::vector<double> vd(tiles.count(), 0.0), cb(tiles.count(), 0.0);
  double en = 0.0, tn = 0.0;  // E S and T / S
  // E S over the pixels whose pilot samples all saw a diffuse point directly (the rest meet
  // mirrors and glass first: step 6 below measures their variance apart).
  double e_other = 0.0;
  for (std::size_t t = 0; t < tiles.count(); ++t) {
    const TileMoments& m = moments[t];
    if (m.base_pixels == 0) continue;
    vd[t] = m.direct_light_var / m.base_pixels;
    cb[t] = m.base_cost / m.base_pixels;
    double vc = 0.0, cc = 0.0;
    const int x0 = tiles.x0(t), y0 = tiles.y0(t);  // the coverage is the same over the tile
    for (std::size_t li = 0; m.pixels > 0 && li < m.lights.size(); ++li)
      for (std::size_t k = 0; k < 2; ++k) {
        if (k == 0 && cov.covers(li, x0, y0)) continue;  // light tracing's
        const CameraMoments& cm = m.lights[li];
        const Moments& mo = (cov.paths_only(li, x0, y0) ? cm.paths : cm.connected)[k];
        vc += mo.var;
        cc += mo.cost;
      }
    if (m.pixels > 0) {
      vc /= m.pixels;
      cc /= m.pixels;
    }
    en += tiles.pixels(t) * (m.base_var / m.base_pixels + vc);
    e_other += tiles.pixels(t) * (m.direct_var / m.base_pixels + vc);
    tn += tiles.pixels(t) * (cb[t] + cc);
  }
  // A non-finite pilot value (a sample's overflow) leaves the split off rather than guess.
  if (!(en > 0.0) || !(tn > 0.0) || !std::isfinite(en) || !std::isfinite(tn)) return;
  for (std::size_t t = 0; t < tiles.count(); ++t) {
    if (!(vd[t] > 0.0) || !(cb[t] > 0.0) || !std::isfinite(vd[t])) continue;
    const double k = std::min(std::sqrt(vd[t] * tn / (cb[t] * en)), double(kMaxAutoSplit));
    const auto split = std::uint8_t(std::max(1L, std::lround(k)));
    if (split == 1) continue;
    const int tx0 = tiles.x0(t) / LightCoverage::kTile, ty0 = tiles.y0(t) / LightCoverage::kTile;
    for (int ty = ty0; ty < std::min(ty0 + group, cov.tiles_y()); ++ty)
      for (int tx = tx0; tx < std::min(tx0 + group, cov.tiles_x()); ++tx)
        plan.split[std::size_t(ty) * std::size_t(cov.tiles_x()) + std::size_t(tx)] = split;
  }
  for (const std::uint8_t k : plan.split)
    if (k > 1) {
      ++plan.split_tiles;
      plan.split_extra += k - 1;
    }
  // The pixels that meet rough mirrors or glass or lights first (through_split.h), whose variance
  // the base pilot's few samples through mirrors and glass, scaled to their tiles' pixels, would
  // stand in for by luck: E_o is E S over the pixels seen directly.
  ThroughSplit ts = through_split(through, e_other, tn);
  if (ts.k.empty()) return;
  plan.through = std::move(ts.k);
  plan.through_split = ts.mean;
  plan.through_split_max = ts.max;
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
  const auto seconds_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  // Whether kMis's paths alone are a choice for a light (its chains can be path traced).
  std::vector<std::uint8_t> paths_choice(lights, 0);
  for (std::size_t li = 0; li < lights; ++li)
    paths_choice[li] = options.caustics == CausticMethod::kMis && !is_delta(light_list[li]);

  // Light tracing's pilot.
  const std::uint64_t photons = std::clamp<std::uint64_t>(
      std::uint64_t(kPhotonShare * samples * pixels), kMinPilotPhotons, kMaxPilotPhotons);
  const auto photon_start = std::chrono::steady_clock::now();
  std::vector<PhotonPilot> photon_pilots;
  for (std::size_t li = 0; li < lights; ++li)
    photon_pilots.push_back(pilot_photons(integrator, camera, li, photons, plan.pilot_stats));
  plan.pilot_photon_seconds = seconds_since(photon_start);
  plan.pilot_photon_cost = counted_rays(plan.pilot_stats);

  // The camera pass per sample over the image without its first vertices' caustics, scaled
  // from the pilot's pixels.
  const auto base_cost_of = [&](const Tiles& tiles, const std::vector<TileMoments>& moments) {
    double cost = 0.0;
    for (std::size_t t = 0; t < tiles.count(); ++t)
      if (moments[t].base_pixels > 0)
        cost += tiles.pixels(t) / moments[t].base_pixels * moments[t].base_cost;
    return cost;
  };
  // The probe, the smallest layout: the cost of a pilot pixel, and the render's cost, which sets
  // the pilot's budget (kPilotShare of it): that of the probe's plan with light tracing on every
  // tile seen directly (a coarse probe's camera-side tiles are large, and overstate it).
  const auto camera_start = std::chrono::steady_clock::now();
  BasePilot base_pilot;
  pilot_base(integrator, cam, 2, options, base_pilot);
  Layout layout = kLayouts.back();
  double probe_cost = 0.0;
  const Tiles probe_tiles(cam.width, cam.height, layout.group);
  std::vector<TileMoments> moments =
      pilot_camera(integrator, cam, probe_tiles, layout, options, paths_choice, probe_cost);
  add_base(base_pilot, probe_tiles, moments);
  probe_cost += base_pilot.cost;
  plan.guide_cost = double(integrator.guide_rays());
  int base_grid = 2;
  {
    int probe_pixels = 0;
    for (const TileMoments& m : moments) probe_pixels += m.pixels;
    const double base_cost = base_cost_of(probe_tiles, moments);
    double estimate = samples * base_cost;
    for (std::size_t li = 0; li < lights; ++li) {
      const PhotonMoments pm = photon_moments_of(photon_pilots[li], probe_tiles);
      const LightDecision d =
          decide_light(li, probe_tiles, moments, pm, photons, paths_choice[li], samples, base_cost);
      estimate += samples * d.traced_camera_cost + d.traced_ratio * samples * pixels * pm.cost;
    }
    plan.render_cost_estimate = estimate;
    // The base pilot: a 4 x 4 pattern more per tile (four times its radiance samples' cost, and
    // as many connected samples) within the budget.
    if (4.0 * (base_pilot.cost - base_pilot.through_cost) + base_pilot.through_cost <=
        kPilotShare * estimate)
      base_grid = 4;
    const double per_pixel = probe_pixels > 0 ? (probe_cost - base_pilot.cost) / probe_pixels : 0.0;
    for (const Layout& l : kLayouts) {
      const double pilot_pixels =
          double(Tiles(cam.width, cam.height, l.group).count()) * l.run * l.rows;
      if (pilot_pixels * per_pixel <= kPilotShare * estimate) {
        layout = l;
        break;
      }
    }
  }
  plan.pilot_camera_cost = probe_cost;
  if (layout.group != kLayouts.back().group || layout.run != kLayouts.back().run ||
      layout.rows != kLayouts.back().rows) {
    double cost = 0.0;
    moments = pilot_camera(integrator, cam, Tiles(cam.width, cam.height, layout.group), layout,
                           options, paths_choice, cost);
    plan.pilot_camera_cost += cost;
  } else {
    for (TileMoments& m : moments) {
      m.base_pixels = m.through_samples = 0;
      m.base_cost = m.direct_var = m.base_through = m.base_var = m.direct_light_var = 0.0;
      m.through_cost.clear();
    }
  }
  if (base_grid > 2) {
    const double before = base_pilot.cost;
    pilot_base(integrator, cam, base_grid, options, base_pilot);
    plan.pilot_camera_cost += base_pilot.cost - before;
  }
  // Half the pilot's share of the render for the pixels that meet rough mirrors or glass or lights
  // first.
  ThroughPilot through_pilot =
      options.camera_split == RenderOptions::kAutoSplit
          ? pilot_through(integrator, cam, options, 0.5 * kPilotShare * plan.render_cost_estimate)
          : ThroughPilot{};
  plan.pilot_camera_cost += through_pilot.pilot_cost;
  plan.pilot_camera_seconds = seconds_since(camera_start);
  const Tiles tiles(cam.width, cam.height, layout.group);
  add_base(base_pilot, tiles, moments);
  plan.pilot_tile = tiles.size;
  plan.pilot_pixels = layout.run * layout.rows;
  // The coverage's tiles in planning tile t.
  const auto for_each_tile = [&](std::size_t t, const auto& f) {
    const int tx0 = tiles.x0(t) / LightCoverage::kTile, ty0 = tiles.y0(t) / LightCoverage::kTile;
    for (int ty = ty0; ty < std::min(ty0 + layout.group, plan.coverage.tiles_y()); ++ty)
      for (int tx = tx0; tx < std::min(tx0 + layout.group, plan.coverage.tiles_x()); ++tx)
        f(tx, ty);
  };
  std::vector<PhotonMoments> photon_moments;
  for (const PhotonPilot& p : photon_pilots) photon_moments.push_back(photon_moments_of(p, tiles));
  // The camera pass per sample without first-vertex caustics.
  const double base_cost = base_cost_of(tiles, moments);
  for (const TileMoments& m : moments) plan.pilot_camera_samples += std::uint64_t(2 * m.pixels);

  for (std::size_t li = 0; li < lights; ++li) {
    LightPlan& lp = plan.lights[li];
    const LightDecision d = decide_light(li, tiles, moments, photon_moments[li], photons,
                                         paths_choice[li], samples, base_cost);
    double ratio = d.ratio;
    for (std::size_t t = 0; t < tiles.count(); ++t) {
      const bool seen_directly = moments[t].seen[0] > 0;
      // No point seen directly: light tracing may take the tile (a point the pilot missed).
      const bool lt = ratio > 0.0 && (d.traced[t] || !seen_directly);
      const bool paths_only = d.paths_only[t];
      const bool counted_paths_only =
          paths_only && (moments[t].seen[1] > 0 || (seen_directly && !lt));
      for_each_tile(t, [&](int tx, int ty) {
        plan.coverage.set(tx, ty, li, lt);
        plan.coverage.set_paths_only(tx, ty, li, paths_only);
        if (seen_directly) ++(lt ? lp.tiles_traced : lp.tiles_camera);
        if (counted_paths_only) ++lp.tiles_paths_only;
      });
    }
    if (ratio == 0.0) continue;  // nothing of its caustics reached the camera: the camera side
    // Three significant digits: what the log shows is what runs.
    const double unit = std::pow(10.0, std::floor(std::log10(ratio)) - 2.0);
    ratio = std::round(ratio / unit) * unit;
    lp.photons_per_sample = ratio;
    lp.photons = plan.photons[li] = std::uint64_t(std::llround(ratio * samples * pixels));
  }
  if (options.camera_split == RenderOptions::kAutoSplit)
    plan_split(tiles, moments, layout.group, through_pilot, plan);
  plan.pilot_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return plan;
}

}  // namespace speclink
