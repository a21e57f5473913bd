#include "speclink/render/path_tracer.h"

#include <limits>
#include <numbers>

#include "speclink/render/sampling.h"
#include "speclink/render/specular.h"

namespace speclink {

CausticPathTracer::CausticPathTracer(const RenderScene& scene, const RenderOptions& options)
    : scene_(&scene), options_(&options) {}

std::optional<TracedChain> CausticPathTracer::trace(const glm::dvec3& x, const glm::dvec3& n,
                                                    Rng& rng, const PixelSample* ps,
                                                    std::uint64_t* rays) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (scene_->casters().empty()) return std::nullopt;
  const World& world = scene_->world();
  const glm::dvec2 u = ps ? ps->point(kPathDimension) : uniform2(rng);
  const glm::dvec3 v0 = cosine_direction(n, u);
  Ray ray{x, v0, scene_->tnear(x), kInf};
  glm::dvec3 weight(1.0);
  double q = 1.0;          // the probability of the Fresnel choices made
  std::uint32_t mask = 0;  // which events were Fresnel reflections (TraceOptions::fresnel)
  const GlassChoice glass =
      options_->glass_reflection ? GlassChoice::kSample : GlassChoice::kRefract;
  for (int events = 0;; ++events) {
    const std::optional<HitRecord> hit = world.scene().intersect(ray);
    if (rays) ++*rays;
    const std::optional<LightHit> lh = scene_->hit_light(ray, hit ? hit->t : kInf);
    if (lh) {
      if (events < 1) return std::nullopt;  // direct light
      // E = integral of L cos = pi E[L] for cosine-sampled directions.
      const glm::dvec3 e = std::numbers::pi * weight * lh->radiance;
      if (e == glm::dvec3(0.0)) return std::nullopt;
      return TracedChain{e, lh->light, events, mask, v0, ray.origin + lh->t * ray.dir, q};
    }
    if (!hit || events >= options_->max_events) return std::nullopt;
    const Material& m = world.material_of(*hit);
    if (!m.specular()) return std::nullopt;
    const std::optional<Scattered> s =
        scatter_specular(*hit, m, ray.dir, glass, rng, scene_->tnear(hit->p), Transport::kRadiance);
    if (!s) return std::nullopt;
    ray = s->ray;
    weight *= s->weight;
    q *= s->choice;
    if (s->fresnel_reflected && events < 32) mask |= 1u << events;
  }
}

}  // namespace speclink
