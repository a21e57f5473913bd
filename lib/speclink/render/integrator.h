// The renderer (docs/method.md, "Rendering"): camera paths through mirrors and glass to the
// first diffuse vertex, where the radiance is albedo / pi times the irradiance from
//   - direct light: one shadow-ray sample per light (render/lights.h);
//   - caustics (light reaching the vertex through a chain of specular events), by one of
//     - kConnect: specular connections (render/caustic_search.h), searched where the photon
//       guide (render/caustic_guide.h) saw the chain's kind land;
//     - kPathTrace: path tracing (render/path_tracer.h; point lights' caustics stay black);
//     - kMis (the default): both, for area lights weighted by the balance heuristic over the
//       directions at x with mis_paths path-traced directions per diffuse vertex: p_conn =
//       pdf_A(s) |det J_perp| / cos_l for a connection to the light point s, p_pt = q cos / pi
//       for path tracing (q: the probability of its Fresnel choices). kBiased's seeds miss
//       chains with small basins, so for each path-traced chain the connections' search at x
//       runs again (from the warm seeds they had): if it misses the chain, the path counts it
//       alone (mis_search_again), which keeps the mean whatever the chance of finding it. A
//       path-traced chain of a kind the guide does not search at x counts nothing, as in
//       kConnect. Point lights: kConnect's estimate;
//     - kNone;
//   - the environment light (RenderOptions::environment, render/environment.h), if any: its
//     direct light and its caustics (path-traced alone) from environment_irradiance;
//   - optionally diffuse interreflection (diffuse_bounces).
// Each light path is counted by exactly one technique: emission hit by a camera path counts
// only before its first diffuse vertex (after a specular chain from the eye, weighted against
// the light images by the balance heuristic, render/light_images.h), and so does the environment a
// camera path escapes to; after it, direct light and caustics come from the estimators at the
// diffuse vertices.
//
// Materials: diffuse (albedo / pi, two-sided), mirror (albedo tint), dielectric (Fresnel; the
// albedo tints each refraction, reflection is untinted). With `glass_reflection` (default)
// camera paths sample the Fresnel reflection with probability F, and connections also search
// the chains in which events reflect off glass (weight F); `glass_reflection = false` makes
// glass only refract (weight 1 - F) everywhere.
#pragma once

#include <cstdint>
#include <functional>
#include <span>

#include <glm/vec3.hpp>

#include "speclink/core/rng.h"
#include "speclink/geometry/world.h"
#include "speclink/render/camera.h"
#include "speclink/render/caustic_guide.h"
#include "speclink/render/caustic_search.h"
#include "speclink/render/environment.h"
#include "speclink/render/image.h"
#include "speclink/render/light_tracer.h"
#include "speclink/render/path_tracer.h"
#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"
#include "speclink/render/sampler.h"
#include "speclink/render/specular.h"

namespace speclink {

class LightImages;  // render/light_images.h

class Integrator {
 public:
  // The world must be committed and outlive the integrator. Throws std::invalid_argument for
  // options out of range (RenderOptions::validate). Builds the caustic guide.
  Integrator(const World& world, const RenderOptions& options);
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  // Per-row state of the connections: the last solutions per light and chain kind.
  using Warm = CausticSearch::Warm;

  // Irradiance at x (unit normal n, the side light is gathered from), each a one-sample
  // estimate for the light sampling (exact for point lights). ps (optional): take the light
  // points from this pixel sample's patterns instead of rng.
  glm::dvec3 direct_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                               const PixelSample* ps = nullptr, RenderStats* stats = nullptr) const;
  // The environment's irradiance at x (0 without one): one environment sample and
  // environment_paths cosine-sampled paths (1 where the scene has no casters or without
  // caustics), weighted by the balance heuristic; with caustics the paths go on through mirrors
  // and glass and count, alone, the light that leaves after at least one specular event.
  glm::dvec3 environment_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                    bool caustics, const PixelSample* ps = nullptr,
                                    RenderStats* stats = nullptr) const;
  glm::dvec3 caustic_irradiance_connect(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                        Warm& warm, RenderStats& stats,
                                        const PixelSample* ps = nullptr) const;
  glm::dvec3 caustic_irradiance_path_traced(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                            const PixelSample* ps = nullptr) const;
  // Both, weighted by the balance heuristic (kMis), for the lights the modes count (path tracing
  // alone for those they do not connect).
  glm::dvec3 caustic_irradiance_mis(const glm::dvec3& x, const glm::dvec3& n, Rng& rng, Warm& warm,
                                    RenderStats& stats, const PixelSample* ps = nullptr,
                                    const LightModes& modes = {}) const;

  // The camera-side technique's caustic irradiance at x (CausticMethod: connections, path tracing,
  // both, or none), for the lights the modes count.
  glm::dvec3 caustic_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng, Warm& warm,
                                RenderStats& stats, const PixelSample* ps = nullptr,
                                const LightModes& modes = {}) const;

  // The diffuse point a camera ray meets first, seen directly (no mirror or glass before it),
  // with the normal radiance() gathers on there and its albedo; nullopt where the ray meets a
  // light, nothing, or a mirror or glass first.
  struct DirectView {
    glm::dvec3 x, n, albedo;
  };
  std::optional<DirectView> direct_view(const Ray& ray) const;
  // What a camera ray meets first, one trace: a sphere or quad light (a pixel on the edge of a
  // light's image is lit by the share of its samples that land on the light, a bright, binary
  // noise), a rough mirror or glass (WorldObject::rough: the light images, section 2.3 of
  // docs/method.md, solve the lights seen in smooth mirrors and glass, while a raw scan's noisy
  // normals or a normal map split them into glints their seeds mostly miss, which only camera
  // samples find), or something else.
  enum class FirstMet : std::uint8_t { kOther, kRoughSpecular, kLight };
  FirstMet first_met(const Ray& ray) const;

  // What radiance() gathers at a camera path's first diffuse vertex: everything; everything but
  // the caustics (the planner's pilot measures them apart); or direct light alone (the render's
  // extra camera samples, RenderOptions::camera_split, leave the caustics and the environment
  // to the full ones).
  enum class FirstVertexTerms : std::uint8_t { kAll, kNoCaustics, kDirect };
  // Radiance along a camera ray (one sample); ps (optional) at its first diffuse vertex.
  // modes: the plan's flags per light for the ray's pixel (LightModes), at its first diffuse
  // vertex: where the ray sees it directly, the kLightTraced lights' caustics are light
  // tracing's (render/light_tracer.h) and this counts none of them; kPathsOnly lights get no
  // connections. images (optional): the light images (render/light_images.h) also count the
  // lights seen through mirrors and glass; emission the ray meets after a specular chain from
  // the eye is then weighted against them. split (optional): set to the part of the result
  // that kDirect leaves out (the first vertex's caustics, with kAll, and environment light).
  glm::dvec3 radiance(const Ray& ray, Rng& rng, Warm& warm, RenderStats& stats,
                      const PixelSample* ps = nullptr, std::span<const std::uint8_t> modes = {},
                      FirstVertexTerms first = FirstVertexTerms::kAll,
                      const LightImages* images = nullptr, glm::dvec3* split = nullptr) const;

  // The first diffuse vertex of a camera path (Fresnel choices at glass sampled from rng), the
  // normal radiance() gathers on there, its albedo, the path's throughput to it and whether the
  // camera sees it directly; nullopt where the path ends first.
  struct FirstVertex {
    glm::dvec3 x, n, albedo, weight;
    bool direct_view;
  };
  std::optional<FirstVertex> first_vertex(const Ray& ray, Rng& rng) const;

  const RenderScene& scene() const { return scene_; }

  const RenderOptions& options() const { return options_; }
  // The caustic guide: photons that landed on a diffuse surface after a specular chain, and
  // the cells marked (after dilation), summed over the lights.
  std::uint64_t guide_landed() const { return guide_.landed(); }
  std::size_t guide_cells() const { return guide_.cells(); }
  // The chain kinds searched per light: (events, Fresnel mask) pairs whose photons landed
  // somewhere (with a guide), else every one.
  std::size_t chain_kinds() const { return guide_.chain_kinds(); }
  // The rays the caustic guide cast.
  std::uint64_t guide_rays() const { return guide_.rays(); }

 private:
  // One of kMis's path-traced directions at x, weighted against the connections. warm (with
  // mis_search_again): the warm seeds the connections had at x, to search again for its chain.
  glm::dvec3 mis_path(const glm::dvec3& x, const glm::dvec3& n, Rng& rng, const PixelSample* ps,
                      RenderStats& stats, SolveWorkspace& ws, const Warm* warm,
                      const LightModes& modes) const;

  RenderOptions options_;
  const Environment* environment_;  // options_.environment, or null
  RenderScene scene_;
  CausticGuide guide_;
  CausticSearch search_;
  CausticPathTracer path_tracer_;
};

// Progress of render(), called from the worker threads once per finished unit of a phase:
// blocks of photons (light tracing), then image rows; total: the phase's number of units.
enum class RenderPhase : std::uint8_t { kLightPaths, kRows };
using RenderProgress = std::function<void(RenderPhase phase, std::size_t total)>;

struct RenderPlan;

// Renders the world through `camera`: the plan (render/planner.h: a pilot when light_paths is
// auto), the light paths, then TBB over rows (deterministic for a seed, any thread count).
// plan (optional): what the planner decided.
Image render(const World& world, const Camera& camera, const RenderOptions& options,
             RenderStats* stats = nullptr, const RenderProgress& progress = {},
             RenderPlan* plan = nullptr);

}  // namespace speclink
