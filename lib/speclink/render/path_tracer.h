// Caustics by path tracing: one cosine-sampled direction from a diffuse point followed through
// mirrors and glass (Fresnel choices sampled, at most max_events events) until it meets a light.
// Point lights are never met: their caustics are black to this technique.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>

#include <glm/vec3.hpp>

#include "speclink/core/rng.h"
#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"
#include "speclink/render/sampler.h"

namespace speclink {

// A path-traced chain from x that reached a light after at least one specular event.
struct TracedChain {
  glm::dvec3 irradiance;  // its one-sample estimate of the caustic irradiance: pi T L
  std::size_t light;
  int events;
  std::uint32_t fresnel;  // which events were Fresnel reflections (TraceOptions::fresnel)
  glm::dvec3 v0;          // the first direction
  glm::dvec3 s;           // where it met the light
  double choice;          // the probability q of its Fresnel choices
};

class CausticPathTracer {
 public:
  CausticPathTracer(const RenderScene& scene, const RenderOptions& options);

  // One chain from x (unit normal n); the first direction from the pixel sample's pattern
  // (kPathDimension) or from rng. nullopt: it met no light, met one directly, or carries nothing.
  // rays (optional): += the rays it cast.
  std::optional<TracedChain> trace(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                   const PixelSample* ps, std::uint64_t* rays = nullptr) const;

 private:
  const RenderScene* scene_;
  const RenderOptions* options_;
};

}  // namespace speclink
