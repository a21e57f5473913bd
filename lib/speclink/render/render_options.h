// What the renderer is asked to do (RenderOptions) and what it did (RenderStats), shared by the
// techniques in render/ (caustic_guide, caustic_search, path_tracer) and the integrator that
// composes them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>

#include "speclink/connect/solver.h"
#include "speclink/core/enum_names.h"

namespace speclink {

class Environment;

enum class CausticMethod : std::uint8_t { kConnect, kPathTrace, kMis, kNone };
template <>
struct EnumNames<CausticMethod> {
  static constexpr std::array<EnumName<CausticMethod>, 4> kValues{{
      {CausticMethod::kMis, "mis"},
      {CausticMethod::kConnect, "connect"},
      {CausticMethod::kPathTrace, "path-trace"},
      {CausticMethod::kNone, "none"},
  }};
};

// How kConnect weighs what it finds (docs/method.md, "Connections in the renderer").
enum class ConnectEstimator : std::uint8_t {
  // connect_seeds random seeds (plus warm ones), each distinct solution added once: low
  // variance, biased low when a solution's basin is small enough for M seeds to miss it.
  kBiased,
  // connect_seeds independent seed + solve trials, each converged one weighted by 1 / p from
  // Bernoulli trials (re-seeding until it is found again, at most max_trials; a capped estimate
  // is counted in RenderStats::caustic_capped and is a lower bound). No warm seeds.
  kUnbiased,
};
template <>
struct EnumNames<ConnectEstimator> {
  static constexpr std::array<EnumName<ConnectEstimator>, 2> kValues{{
      {ConnectEstimator::kBiased, "biased"},
      {ConnectEstimator::kUnbiased, "unbiased"},
  }};
};

struct RenderOptions {
  int samples = 16;  // per pixel, jittered
  // (camera_split - 1) x samples more camera samples per pixel of direct light alone
  // (docs/method.md section 2.5, step 5); kAutoSplit: the plan's per tile; 1: none.
  static constexpr int kAutoSplit = 0, kMaxSplit = 64;
  int camera_split = kAutoSplit;
  int max_depth = 8;        // specular bounces of a camera path before its diffuse vertex
  int diffuse_bounces = 0;  // indirect diffuse bounces (0: direct light and caustics only)
  CausticMethod caustics = CausticMethod::kMis;
  int max_events = 2;     // specular events of a caustic chain (both methods)
  int connect_seeds = 8;  // random seeds per caustic search and light
  // Seed each search also with the solutions of the previous pixel in the row (they converge in
  // a few steps, and a solution found once is rarely missed next door); a search that has them
  // runs only warm_random_seeds random seeds besides, to find solutions that appear.
  bool reuse_solutions = true;
  int warm_random_seeds = 4;
  // Random seeds per search of a chain kind that reflects off glass (glass_reflection): those
  // carry the Fresnel factor F (a few % at normal incidence) and doubled the searches of a
  // glass scene; warm searches run min(fresnel_seeds, warm_random_seeds).
  int fresnel_seeds = 2;
  // kBiased: where a chain found focuses light by more than 10x (|det J_perp| below a tenth of
  // its length squared: near a fold or a focus, where solutions come in pairs and the basin of
  // one is often small), the search runs again with this many more random seeds. 0: off.
  int focus_seeds = 32;
  // kBiased, with a guide: each search also aims seeds at the last specular vertex of up to
  // this many guide photons that landed in x's cell after a chain of the search's kind.
  // A photon that landed there followed a chain that exists (the guide aims photons at random
  // caster points, as the seeds do, but from the light), so it points at solutions where
  // random seeds from x miss them: chains through detailed geometry (the raw bunny scans) have
  // many solutions with tiny basins. A search with warm seeds (the previous pixel's solutions)
  // runs them after those, and only the photons that left the caster farther than photon_skip
  // guide cells from the first vertex of every solution found: on a smooth caster the others
  // would find the same solution again, on a detailed one the solutions lie close together and
  // the previous pixel's are a few of many. 0: off. photon_skip infinite: photons only in
  // searches without warm seeds.
  int photon_seeds = 32;
  double photon_skip = 1.0;
  ConnectEstimator estimator = ConnectEstimator::kBiased;
  // kMis: path-traced directions per diffuse vertex, for the area lights' chains (a path costs
  // a few ray casts, a connection search a few hundred); where the guide skips the area
  // lights' searches no path is traced.
  int mis_paths = 64;
  // kMis with kBiased: a path-traced chain that the connections could trace runs their search
  // at x again (to its light point, from their warm seeds); if that misses the chain, the path
  // counts it alone. Without it, chains whose basins the seeds miss are lost to both
  // techniques.
  bool mis_search_again = true;
  int max_trials = 256;          // kUnbiased: cap of the Bernoulli trials per solution
  bool glass_reflection = true;  // Fresnel reflection at dielectrics (sampled and connected)
  // kConnect and kMis: before rendering, trace this many photons per light through the casters and
  // search for connections only at diffuse points within one cell of where one landed (cells
  // of the scene diagonal / guide_resolution). Most diffuse points receive no caustic, and a
  // search that finds nothing costs every seed its whole budget. 0: search everywhere.
  int guide_photons = 200000;
  int guide_resolution = 256;
  // Light tracing (render/light_tracer.h) of the caustics at the diffuse points the camera sees
  // directly, in photons per light per pixel and camera sample. kAutoLightPaths (default): the
  // planner (render/planner.h) picks, per light and tile, light tracing or the camera-side
  // technique by measured variance per unit of cost, and the photon count; R > 0: R x samples
  // x pixels photons per light, light tracing everywhere the camera sees directly; 0: off.
  // CausticMethod serves the rest: points seen through mirrors and glass, and those after
  // diffuse bounces.
  static constexpr double kAutoLightPaths = -1.0;
  double light_paths = kAutoLightPaths;
  // The lights seen through mirrors and glass (render/light_images.h): chains solved from the
  // eye to this many points of each area light per camera sample per pixel (a point light's
  // once per chain), splatted into the film and weighted against the camera paths that meet the
  // light by the balance heuristic. 0: off (the camera paths alone).
  int light_image_samples = 256;
  // Stratified samples (render/sampler.h): a pixel's samples take their jitter, each light's
  // direct sample and each caustic search's light point from patterns that cover the square
  // evenly across the pixel (one correlated multi-jittered pattern per pixel and use), at the
  // first diffuse vertex. false: independent random points everywhere.
  bool stratified = true;
  std::uint64_t seed = 1;
  // The environment light (render/environment.h): what rays that leave the scene see. null: a
  // black world. Rays of a camera path before its first diffuse vertex see it; at a diffuse
  // vertex its light is one environment sample and environment_paths cosine-sampled paths,
  // weighted by the balance heuristic, the paths followed through mirrors and glass (up to
  // max_events events) for the environment's caustics. No connection, guide or light path
  // carries the environment.
  std::shared_ptr<const Environment> environment;
  // Paths per diffuse vertex for the environment where the scene has casters (1 elsewhere).
  int environment_paths = 8;
  // The connection solver; trace.max_events is set from max_events. Coarse iterations on the
  // splat clouds' disks while |r| > 10 % of the scene (SolveOptions::coarse_until). Without the
  // model step: the renderer's solves mostly start next to a solution (the previous pixel's) or
  // in a basin without one, where it saves no trace and costs its model solves.
  SolveOptions solve = [] {
    SolveOptions o;
    o.coarse_until = 0.1;
    o.model_step = false;
    return o;
  }();

  // Throws std::invalid_argument for options out of range (samples < 1, negative depths,
  // max_events < 1, connect_seeds < 0, environment_paths outside 1..1024, ...).
  void validate() const;
};

// What the camera-side techniques do per light at a camera path's first diffuse vertex, as the
// plan (render/planner.h) sets it per image tile: flags per light, and whether the camera sees
// the point directly (no mirror or glass before it).
struct LightModes {
  // At a point the camera sees directly, light tracing carries the light's caustics: the
  // camera-side techniques count none of them.
  static constexpr std::uint8_t kLightTraced = 1;
  // kMis without connections to the light: its path-traced chains alone (p_conn = 0).
  static constexpr std::uint8_t kPathsOnly = 2;
  std::span<const std::uint8_t> flags;  // per light; empty: none set
  bool direct_view = false;

  std::uint8_t at(std::size_t li) const { return li < flags.size() ? flags[li] : 0; }
  // Whether the camera-side techniques count the light's caustics here.
  bool counted(std::size_t li) const { return !(direct_view && (at(li) & kLightTraced)); }
  // Whether the connections search chains to the light here.
  bool connected(std::size_t li) const { return counted(li) && !(at(li) & kPathsOnly); }
};

struct RenderStats {
  std::uint64_t camera_samples = 0;
  std::uint64_t split_samples = 0;  // camera samples of direct light alone (camera_split)
  // Pixels that took their own split (RenderPlan::through: rough mirrors or glass, lights).
  std::uint64_t through_split_pixels = 0;
  std::uint64_t diffuse_vertices = 0;
  std::uint64_t caustic_searches = 0;  // connection searches (per diffuse vertex, light, events)
  std::uint64_t caustic_solves = 0;    // solver runs in them
  std::uint64_t caustic_paths = 0;     // distinct solutions that contributed
  std::uint64_t caustic_skipped = 0;   // searches the guide skipped (no photon landed near)
  std::uint64_t caustic_capped = 0;    // kUnbiased: 1 / p estimates that hit max_trials
  std::uint64_t caustic_traced = 0;    // path-traced caustic chains that reached a light
  std::uint64_t caustic_focus = 0;     // searches run again for a focusing chain (focus_seeds)
  std::uint64_t caustic_photon_seeds = 0;  // solves seeded by the guide's photons (photon_seeds)
  // kMis with kBiased: path-traced chains the connections' search, run again, did not find
  // (counted by path tracing alone)
  std::uint64_t caustic_missed = 0;
  // Scene queries (intersect, occluded) and the solver's ray casts: the deterministic cost the
  // planner weighs techniques by (render/planner.h).
  std::uint64_t rays = 0;
  std::uint64_t solver_rays = 0;
  std::uint64_t light_photons = 0;       // light tracing: photons traced
  std::uint64_t light_splats = 0;        // light tracing: photons that landed where the camera sees
  std::uint64_t light_image_solves = 0;  // light images (render/light_images.h): solves
  std::uint64_t light_image_splats = 0;  // light images: chains splatted into the film
  std::uint64_t guide_landed = 0;        // render(): the guide's photons that landed
  std::uint64_t guide_cells = 0;         // render(): the cells they marked, after dilation
  std::uint64_t chain_kinds = 0;         // render(): kinds searched (events, Fresnel subsets)
  std::uint64_t light_image_families = 0;  // render(): chains from the eye to a light found
  double light_image_seconds = 0.0;        // render(): time to find them
  double guide_seconds = 0.0;              // render(): time to build the guide
  double light_seconds = 0.0;              // render(): time to trace the light paths
  double pilot_seconds = 0.0;              // render(): time of the planner's pilot
  double seconds = 0.0;
  void add(const RenderStats& o);
};

}  // namespace speclink
