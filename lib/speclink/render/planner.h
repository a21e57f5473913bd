// How much of each caustic technique a render runs, decided from a short pilot by measured
// variance per unit of cost (docs/method.md, "Planning the techniques"). Per light and tile of
// pixels: whether light tracing (render/light_tracer.h) or the camera-side technique
// (CausticMethod) carries the caustics at the diffuse points the camera sees directly, and
// whether kMis's camera side there and behind mirrors and glass runs its connections or its
// path-traced chains alone; each time the choice with the smaller product of per-sample variance
// and cost. Then each light's photon count, so that light tracing and the camera pass split the
// time in proportion to sigma sqrt(cost) each (which minimizes their summed variance at a given
// time). The camera pass's pilot is sized to cost a small share of the render it plans (a probe
// measures its cost first): planning tiles of several tiles and a pixel each for a short
// render, runs of pixels in every tile for a long one. Costs are counted rays (the solver's
// weighted by kSolverRayCost), not seconds, so the plan, and the image, are the same on every run
// and for any thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "speclink/render/camera.h"
#include "speclink/render/integrator.h"
#include "speclink/render/light_tracer.h"
#include "speclink/render/render_options.h"

namespace speclink {

// A ray cast by the connection solver costs about this many plain ray casts (its dual-number
// trace and the re-intersection of each hit's plane); the planner counts costs in plain rays.
constexpr double kSolverRayCost = 4.0;
// A render's or a pilot's cost in counted rays: its rays plus its solver iterations at
// kSolverRayCost each.
inline double counted_rays(const RenderStats& s) {
  return double(s.rays) + kSolverRayCost * double(s.solver_rays);
}

struct LightPlan {
  std::uint64_t photons = 0;
  double photons_per_sample = 0.0;  // per pixel and camera sample
  // Tiles the camera sees a diffuse point in directly, by which technique carries the light's
  // caustics there.
  std::size_t tiles_traced = 0, tiles_camera = 0;
  // Tiles where the camera side runs without connections to the light (kMis's paths alone).
  std::size_t tiles_paths_only = 0;
};

struct RenderPlan {
  std::vector<std::uint64_t> photons;  // per light
  LightCoverage coverage;
  std::vector<LightPlan> lights;
  // RenderOptions::camera_split per LightCoverage tile (row-major, coverage.tiles_x() wide):
  // the camera samples per pixel there are split() x samples, the extra ones of direct light
  // alone. Empty: 1 everywhere.
  std::vector<std::uint8_t> split;
  std::size_t split_tiles = 0;  // tiles split (K > 1)
  std::size_t split_extra = 0;  // their K - 1, summed
  // The split of the pixels whose camera rays meet a rough mirror or glass (a point cloud or a
  // normal-mapped surface) or a sphere or quad light first (one of
  // four fixed points of the pixel does, or of a pixel beside it), where it exceeds their tile's:
  // `through` per pixel, row-major (0: meets none; empty: none takes more than 1), from their own
  // pilot's direct light variance and cost around each pixel (one tile's few pilot pixels miss most
  // glints of a light seen in a rough mirror); through_split its mean over those pixels,
  // through_split_max its largest (1: none).
  double through_split = 1.0;
  int through_split_max = 1;
  std::vector<std::uint8_t> through;
  int split_at(int px, int py) const {
    if (split.empty()) return 1;
    const int t = (py / LightCoverage::kTile) * coverage.tiles_x() + px / LightCoverage::kTile;
    return split[std::size_t(t)];
  }
  bool piloted = false;  // decided from a pilot (RenderOptions::light_paths < 0)
  // What the plan cost, in seconds and in counted rays (the solver's weighted by
  // kSolverRayCost): the caustic guide (built before the plan), light tracing's pilot, and the
  // camera pass's (its probe of the cost per pilot pixel included).
  double pilot_seconds = 0.0, pilot_photon_seconds = 0.0, pilot_camera_seconds = 0.0;
  double guide_cost = 0.0, pilot_photon_cost = 0.0, pilot_camera_cost = 0.0;
  // The render's cost (counted rays) that the pilot's budget was set from: that of the plan the
  // probe's moments give with light tracing on every tile seen directly.
  double render_cost_estimate = 0.0;
  std::uint64_t pilot_camera_samples = 0;
  // The camera pilot's layout: planning tiles of pilot_tile x pilot_tile pixels (a multiple of
  // LightCoverage::kTile), pilot_pixels pilot pixels in each.
  int pilot_tile = 0, pilot_pixels = 0;
  RenderStats pilot_stats;  // the pilot's light tracing
};

// The plan for rendering through `camera` at options.samples: light_paths < 0 (auto) runs the
// pilot; light_paths > 0 traces that many photons per pixel and sample for every light, over
// every tile; 0 (or no caustics, no casters) none.
RenderPlan plan_render(const Integrator& integrator, const CameraModel& camera,
                       const RenderOptions& options);

}  // namespace speclink
