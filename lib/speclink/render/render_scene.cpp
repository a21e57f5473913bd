#include "speclink/render/render_scene.h"

#include <algorithm>

#include <glm/geometric.hpp>

#include "speclink/connect/search.h"

namespace speclink {

RenderScene::RenderScene(const World& world, const TraceOptions& trace)
    : world_(&world),
      tracer_(world),
      casters_(default_casters(world, trace)),
      scale_(world.scale()),
      dielectric_casters_(any_dielectric(world, casters_)) {
  for (const Light& l : world.lights()) area_lights_ = area_lights_ || !is_delta(l);
}

bool RenderScene::is_caster(std::uint32_t object) const {
  return std::binary_search(casters_.begin(), casters_.end(), object);
}

bool RenderScene::visible(const glm::dvec3& from, const glm::dvec3& to) const {
  const glm::dvec3 d = to - from;
  const double dist = glm::length(d);
  if (!(dist > 0.0)) return true;
  const Ray ray{from, d / dist, tracer_.tnear(from), dist * (1.0 - 1e-9)};
  return !world_->scene().occluded(ray);
}

std::optional<LightHit> RenderScene::hit_light(const Ray& ray, double tmax,
                                               std::size_t skip) const {
  return intersect_lights(world_->lights(), ray, tmax, skip);
}

}  // namespace speclink
