// What every technique of the renderer reads besides its options: the committed World, the
// specular tracer (ray offsets, and the differentiable traces of the connections), the casters
// (the mirror and glass objects a caustic chain may touch), and shadow and emitter queries.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/connect/tracer.h"
#include "speclink/geometry/world.h"
#include "speclink/render/lights.h"

namespace speclink {

class RenderScene {
 public:
  // The world must be committed and outlive this object.
  RenderScene(const World& world, const TraceOptions& trace);

  const World& world() const { return *world_; }
  const SpecularTracer& tracer() const { return tracer_; }
  const std::vector<std::uint32_t>& casters() const { return casters_; }
  bool is_caster(std::uint32_t object) const;
  // A sphere or quad light (what path tracing can hit).
  bool area_lights() const { return area_lights_; }
  // A dielectric among the casters.
  bool dielectric_casters() const { return dielectric_casters_; }
  double scale() const { return scale_; }

  // The self-intersection offset of a ray leaving x.
  double tnear(const glm::dvec3& x) const { return tracer_.tnear(x); }
  // Whether nothing blocks the segment from `from` to just before `to`.
  bool visible(const glm::dvec3& from, const glm::dvec3& to) const;
  // The nearest emitter along the ray before tmax other than light `skip` (intersect_lights
  // over the world's lights).
  std::optional<LightHit> hit_light(const Ray& ray, double tmax, std::size_t skip = kNoLight) const;

 private:
  const World* world_;
  SpecularTracer tracer_;
  std::vector<std::uint32_t> casters_;
  double scale_;
  bool area_lights_ = false;
  bool dielectric_casters_ = false;
};

}  // namespace speclink
