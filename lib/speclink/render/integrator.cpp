#include "speclink/render/integrator.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>

#include <glm/geometric.hpp>

#include "speclink/core/finite.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/light_images.h"
#include "speclink/render/lights.h"
#include "speclink/render/planner.h"
#include "speclink/render/render_job.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;

// The options as the techniques read them: validated, the solver's trace limited to max_events.
RenderOptions prepared(const RenderOptions& options) {
  options.validate();
  RenderOptions p = options;
  p.solve.trace.max_events = options.max_events;
  return p;
}

}  // namespace

Integrator::Integrator(const World& world, const RenderOptions& options)
    : options_(prepared(options)),
      environment_(options_.environment.get()),
      scene_(world, options_.solve.trace),
      guide_(scene_, options_),
      search_(scene_, guide_, options_),
      path_tracer_(scene_, options_) {}

glm::dvec3 Integrator::direct_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                         const PixelSample* ps, RenderStats* stats) const {
  glm::dvec3 e(0.0);
  const std::vector<Light>& lights = scene_.world().lights();
  for (std::size_t li = 0; li < lights.size(); ++li) {
    const Light& l = lights[li];
    const glm::dvec2 u = is_delta(l) ? glm::dvec2(0.0)
                         : ps        ? ps->point(direct_dimension(li))
                                     : uniform2(rng);
    const std::optional<DirectSample> s = sample_direct(l, x, n, u);
    if (!s) continue;
    if (stats) ++stats->rays;
    if (scene_.visible(x, s->point)) e += s->irradiance;
  }
  return e;
}

glm::dvec3 Integrator::environment_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                              bool caustics, const PixelSample* ps,
                                              RenderStats* stats) const {
  if (!environment_) return glm::dvec3(0.0);
  const Environment& env = *environment_;
  const World& world = scene_.world();
  caustics = caustics && !scene_.casters().empty();
  const int paths = caustics ? options_.environment_paths : 1;
  // A ray from x that leaves the scene: no geometry and no light (a sphere or quad light blocks
  // the sky behind it) in its way.
  const auto escapes = [&](const glm::dvec3& d) {
    const Ray ray{x, d, scene_.tnear(x), kInf};
    if (stats) ++stats->rays;
    return !world.scene().occluded(ray) && !scene_.hit_light(ray, kInf);
  };
  // The balance heuristic over one environment sample and `paths` cosine samples: each
  // technique's sample of L cos counts f / (p_env + paths p_cos).
  glm::dvec3 e(0.0);
  const glm::dvec2 u = ps ? ps->point(direct_dimension(world.lights().size())) : uniform2(rng);
  if (const std::optional<Environment::Sample> s = env.sample(u)) {
    const double cos_x = glm::dot(s->dir, n);
    if (cos_x > 0.0 && s->radiance != glm::dvec3(0.0) && escapes(s->dir))
      e += s->radiance * (cos_x / (s->pdf + paths * cos_x / kPi));
  }
  const GlassChoice glass =
      options_.glass_reflection ? GlassChoice::kSample : GlassChoice::kRefract;
  const std::uint32_t count = std::uint32_t(paths);
  for (std::uint32_t i = 0; i < count; ++i) {
    const PixelSample sub{ps ? ps->index * count + i : 0, ps ? ps->count * count : 1,
                          ps ? ps->pixel_seed : 0};
    const glm::dvec3 v0 =
        cosine_direction(n, ps ? sub.point(kEnvironmentPathDimension) : uniform2(rng));
    const double cos_x = glm::dot(v0, n);
    if (!(cos_x > 0.0)) continue;
    Ray ray{x, v0, scene_.tnear(x), kInf};
    glm::dvec3 weight(1.0);
    for (int events = 0;; ++events) {
      const std::optional<HitRecord> hit = world.scene().intersect(ray);
      if (stats) ++stats->rays;
      if (scene_.hit_light(ray, hit ? hit->t : kInf)) break;
      if (!hit) {
        const glm::dvec3 l = env.radiance(ray.dir);
        // Directly: weighted against the environment sample. After a specular event: no other
        // technique carries it, and the cosine density's estimate pi L / paths counts alone.
        e += events == 0 ? l * (cos_x / (env.pdf(v0) + paths * cos_x / kPi))
                         : weight * l * (kPi / paths);
        break;
      }
      if (!caustics || events >= options_.max_events) break;
      const Material& m = world.material_of(*hit);
      if (!m.specular()) break;
      const std::optional<Scattered> sc = scatter_specular(
          *hit, m, ray.dir, glass, rng, scene_.tnear(hit->p), Transport::kRadiance);
      if (!sc) break;
      ray = sc->ray;
      weight *= sc->weight;
    }
  }
  return e;
}

glm::dvec3 Integrator::caustic_irradiance_connect(const glm::dvec3& x, const glm::dvec3& n,
                                                  Rng& rng, Warm& warm, RenderStats& stats,
                                                  const PixelSample* ps) const {
  return search_.irradiance(x, n, rng, warm, stats, ps, 0);
}

glm::dvec3 Integrator::caustic_irradiance_path_traced(const glm::dvec3& x, const glm::dvec3& n,
                                                      Rng& rng, const PixelSample* ps) const {
  const std::optional<TracedChain> c = path_tracer_.trace(x, n, rng, ps);
  return c ? c->irradiance : glm::dvec3(0.0);
}

glm::dvec3 Integrator::mis_path(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                const PixelSample* ps, RenderStats& stats, SolveWorkspace& ws,
                                const Warm* warm, const LightModes& modes) const {
  const std::optional<TracedChain> c = path_tracer_.trace(x, n, rng, ps, &stats.rays);
  if (!c || !modes.counted(c->light)) return glm::dvec3(0.0);
  glm::dvec3 e = c->irradiance;
  const Light& l = scene_.world().lights()[c->light];
  const glm::dvec3 nl = light_normal(l, c->s);
  const double p_pt = c->choice * glm::dot(c->v0, n) / kPi;
  if (!(p_pt > 0.0)) return glm::dvec3(0.0);  // grazing: a set of measure zero
  // A kind of chain the guide expects nowhere near x is what kConnect loses there: MIS loses it
  // alike (counted with full weight it is a rare, bright speck).
  const ChainKind* kind = guide_.searched_kind(c->light, c->events, c->fresnel, x);
  if (guide_.guided() && !kind) return glm::dvec3(0.0);
  Connection chain;
  const double p_conn = modes.connected(c->light)
                            ? search_.pdf(c->light, kind, x, c->v0, c->s, nl, c->events, c->fresnel,
                                          ws, stats, &chain)
                            : 0.0;
  // The balance heuristic assumes that the connections find every chain they can trace.
  // kBiased's seeds can miss one (its basin small: detailed geometry such as raw scans has many
  // solutions, each with a tiny basin), and then the chain's light would be lost to both
  // techniques. So the connections' search at x runs again, to this chain's s with the warm
  // seeds they had: if it misses the chain, the path counts it alone (1 / n), which keeps the
  // sum's mean: P f p_conn / (p_conn + n p_pt) from the connections plus
  // n p_pt (P f / (p_conn + n p_pt) + (1 - P) f / (n p_pt)) from the paths is f, whatever the
  // chance P that the search finds the chain.
  if (p_conn > 0.0 && warm && !search_.finds(*kind, x, c->s, chain, *warm, rng, &stats)) {
    e /= double(options_.mis_paths);
    ++stats.caustic_missed;
  } else {
    e *= p_pt / (options_.mis_paths * p_pt + p_conn);
  }
  if (e != glm::dvec3(0.0)) ++stats.caustic_traced;
  return e;
}

glm::dvec3 Integrator::caustic_irradiance_mis(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                              Warm& warm, RenderStats& stats, const PixelSample* ps,
                                              const LightModes& modes) const {
  // Where the guide skips every search of the area lights, no caustic of theirs was seen: the
  // paths are skipped too (what kConnect alone loses there, MIS loses alike).
  const bool paths_here = scene_.area_lights() && guide_.area_light_cell(x, modes);
  // The warm seeds the connections start from at x: a path-traced chain's search runs again
  // with them (a copy only where paths are traced and warm seeds are kept).
  const bool again =
      paths_here && options_.estimator == ConnectEstimator::kBiased && options_.mis_search_again;
  Warm before;
  if (again && options_.reuse_solutions) before = warm;
  glm::dvec3 e = search_.irradiance(x, n, rng, warm, stats, ps, options_.mis_paths, modes);
  if (!paths_here) return e;
  if (again && before.size() != warm.size()) before.assign(warm.size(), {});
  SolveWorkspace ws;
  // mis_paths directions, each weighted 1 / mis_paths; with a pixel sample they are points of
  // one pattern of (samples x mis_paths) points.
  const std::uint32_t paths = std::uint32_t(options_.mis_paths);
  for (std::uint32_t i = 0; i < paths; ++i) {
    const PixelSample sub{ps ? ps->index * paths + i : 0, ps ? ps->count * paths : 1,
                          ps ? ps->pixel_seed : 0};
    e += mis_path(x, n, rng, ps ? &sub : nullptr, stats, ws, again ? &before : nullptr, modes);
  }
  return e;
}

glm::dvec3 Integrator::caustic_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                          Warm& warm, RenderStats& stats, const PixelSample* ps,
                                          const LightModes& modes) const {
  switch (options_.caustics) {
    case CausticMethod::kConnect:
      return search_.irradiance(x, n, rng, warm, stats, ps, 0, modes);
    case CausticMethod::kMis:
      return caustic_irradiance_mis(x, n, rng, warm, stats, ps, modes);
    case CausticMethod::kPathTrace: {
      const std::optional<TracedChain> c = path_tracer_.trace(x, n, rng, ps, &stats.rays);
      if (!c || !modes.counted(c->light)) return glm::dvec3(0.0);
      ++stats.caustic_traced;
      return c->irradiance;
    }
    case CausticMethod::kNone:
      break;
  }
  return glm::dvec3(0.0);
}

std::optional<Integrator::FirstVertex> Integrator::first_vertex(const Ray& camera, Rng& rng) const {
  const World& world = scene_.world();
  const GlassChoice glass =
      options_.glass_reflection ? GlassChoice::kSample : GlassChoice::kRefract;
  Ray ray = camera;
  glm::dvec3 weight(1.0);
  for (int specular = 0;; ++specular) {
    const std::optional<HitRecord> hit = world.scene().intersect(ray);
    if (!hit || scene_.hit_light(ray, hit->t)) return std::nullopt;
    const Material& m = world.material_of(*hit);
    if (!m.specular()) {
      glm::dvec3 n = glm::dot(hit->ns, hit->ng) >= 0.0 ? hit->ns : -hit->ns;
      if (glm::dot(ray.dir, hit->ng) > 0.0) n = -n;
      return FirstVertex{hit->p, n, m.albedo, weight, specular == 0};
    }
    if (specular >= options_.max_depth) return std::nullopt;
    const std::optional<Scattered> s =
        scatter_specular(*hit, m, ray.dir, glass, rng, scene_.tnear(hit->p), Transport::kRadiance);
    if (!s) return std::nullopt;
    ray = s->ray;
    weight *= s->weight;
  }
}

std::optional<Integrator::DirectView> Integrator::direct_view(const Ray& ray) const {
  const World& world = scene_.world();
  const std::optional<HitRecord> hit = world.scene().intersect(ray);
  if (!hit || scene_.hit_light(ray, hit->t)) return std::nullopt;
  const Material& m = world.material_of(*hit);
  if (m.specular()) return std::nullopt;
  glm::dvec3 n = glm::dot(hit->ns, hit->ng) >= 0.0 ? hit->ns : -hit->ns;
  if (glm::dot(ray.dir, hit->ng) > 0.0) n = -n;
  return DirectView{hit->p, n, m.albedo};
}

Integrator::FirstMet Integrator::first_met(const Ray& ray) const {
  const World& world = scene_.world();
  const std::optional<HitRecord> hit = world.scene().intersect(ray);
  if (scene_.area_lights() && scene_.hit_light(ray, hit ? hit->t : kInf)) return FirstMet::kLight;
  if (hit && world.material_of(*hit).specular() && world.object(hit->object_id).rough())
    return FirstMet::kRoughSpecular;
  return FirstMet::kOther;
}

glm::dvec3 Integrator::radiance(const Ray& camera, Rng& rng, Warm& warm, RenderStats& stats,
                                const PixelSample* ps, std::span<const std::uint8_t> modes,
                                FirstVertexTerms first, const LightImages* images,
                                glm::dvec3* split) const {
  if (split) *split = glm::dvec3(0.0);
  const World& world = scene_.world();
  glm::dvec3 l(0.0), weight(1.0);
  Ray ray = camera;
  bool after_diffuse = false;
  int specular = 0, diffuse = 0;
  std::uint32_t fresnel = 0;  // the events from the eye that reflected off glass
  const GlassChoice glass =
      options_.glass_reflection ? GlassChoice::kSample : GlassChoice::kRefract;
  for (;;) {
    const std::optional<HitRecord> hit = world.scene().intersect(ray);
    ++stats.rays;
    const std::optional<LightHit> lh = scene_.hit_light(ray, hit ? hit->t : kInf);
    if (lh) {
      if (!after_diffuse) {
        double w = 1.0;  // the light images' share of a chain from the eye (MIS)
        if (images && specular > 0 && lh->radiance != glm::dvec3(0.0)) {
          const glm::dvec3 s = ray.origin + lh->t * ray.dir;
          SolveWorkspace ws;
          w = images->camera_weight(lh->light, camera.dir, s,
                                    light_normal(world.lights()[lh->light], s), specular, fresnel,
                                    ws, stats);
        }
        l += weight * lh->radiance * w;
      }
      break;
    }
    if (!hit) {
      if (environment_ && !after_diffuse) l += weight * environment_->radiance(ray.dir);
      break;
    }
    const Material& m = world.material_of(*hit);
    if (m.specular()) {
      if (++specular > options_.max_depth) break;
      const std::optional<Scattered> s = scatter_specular(
          *hit, m, ray.dir, glass, rng, scene_.tnear(hit->p), Transport::kRadiance);
      if (!s) break;
      if (s->fresnel_reflected && !after_diffuse && specular <= 32)
        fresnel |= std::uint32_t(1) << (specular - 1);
      ray = s->ray;
      weight *= s->weight;
      continue;
    }
    // Diffuse, two-sided: gather on the side the ray came from.
    ++stats.diffuse_vertices;
    glm::dvec3 n = glm::dot(hit->ns, hit->ng) >= 0.0 ? hit->ns : -hit->ns;
    if (glm::dot(ray.dir, hit->ng) > 0.0) n = -n;
    // The pixel's patterns serve its first diffuse vertex; the later ones draw from rng.
    const PixelSample* here = diffuse == 0 ? ps : nullptr;
    // The plan's modes at the first diffuse vertex (seen directly by the camera: the light-traced
    // lights' caustics are light tracing's).
    const LightModes here_modes = diffuse == 0 ? LightModes{modes, specular == 0} : LightModes{};
    glm::dvec3 e = direct_irradiance(hit->p, n, rng, here, &stats);
    const bool caustics_here = diffuse > 0 || first == FirstVertexTerms::kAll;
    glm::dvec3 rest(0.0);  // the environment and the caustics (split)
    if (environment_ && (diffuse > 0 || first != FirstVertexTerms::kDirect)) {
      const glm::dvec3 env = environment_irradiance(
          hit->p, n, rng, caustics_here && options_.caustics != CausticMethod::kNone, here, &stats);
      e += env;
      rest += env;
    }
    if (caustics_here) {
      const glm::dvec3 c = caustic_irradiance(hit->p, n, rng, warm, stats, here, here_modes);
      e += c;
      rest += c;
    }
    l += weight * m.albedo * e / kPi;
    if (split && diffuse == 0) *split = weight * m.albedo * rest / kPi;
    if (++diffuse > options_.diffuse_bounces) break;
    // Cosine sampling: the weight albedo / pi * cos / pdf is the albedo.
    weight *= m.albedo;
    after_diffuse = true;
    specular = 0;
    ray = Ray{hit->p, cosine_direction(n, rng), scene_.tnear(hit->p), kInf};
  }
  return l;
}

Image render(const World& world, const Camera& camera, const RenderOptions& options,
             RenderStats* stats, const RenderProgress& progress, RenderPlan* plan_out) {
  const auto seconds_since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  };
  const auto start = std::chrono::steady_clock::now();
  const RenderJob job(world, camera, options);
  Image image(camera.width, camera.height);
  RenderStats total = job.setup_stats();
  LightFilm film;
  const auto light_start = std::chrono::steady_clock::now();
  {
    const std::size_t blocks = job.light_blocks();
    job.light_tracer().trace(film, total, [&](std::size_t) {
      if (progress) progress(RenderPhase::kLightPaths, blocks);
    });
  }
  total.light_seconds = seconds_since(light_start);
  const std::size_t width = std::size_t(camera.width);
  job.render_rows(0, camera.height, total, [&](int y, std::span<const glm::dvec3> means) {
    for (std::size_t x = 0; x < width; ++x)
      image.at(int(x), y) = pixel_value(means[x], film.pixels[std::size_t(y) * width + x]);
    if (progress) progress(RenderPhase::kRows, std::size_t(camera.height));
  });
  total.seconds = seconds_since(start);
  if (stats) *stats = total;
  if (plan_out) *plan_out = job.plan();
  return image;
}

}  // namespace speclink
