#include "speclink/render/light_images.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>

#include <glm/geometric.hpp>

#include "speclink/connect/search.h"
#include "speclink/core/finite.h"
#include "speclink/core/frame.h"
#include "speclink/core/parallel.h"
#include "speclink/core/rng.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/caustic_search.h"
#include "speclink/render/lights.h"
#include "speclink/render/sampler.h"
#include "speclink/render/specular.h"

namespace speclink {
namespace {

constexpr std::size_t kNone = ~std::size_t(0);
// Seeds of the search for the families per kind of chain at most.
constexpr int kFamilySeeds = 64, kMinFamilySeeds = 32;
// Paths from the eye that find the kinds of chain to search.
constexpr int kKindPaths = 4096;
// The later rounds of the family search: seeds on each ring (1, 2 and 4 pixels) around a family
// found in the round before, and the rounds at most.
constexpr int kRingSeeds = 8;
constexpr int kFamilyRounds = 4;
constexpr int kMaxRingSeeds = 100;  // per search: the rings of the first 4 families
// Samples per light at most (the patterns count in 32 bits).
constexpr std::size_t kMaxSamples = std::size_t(1) << 28;

// The points of light l the families are searched to: its centre (a chain to a small light's
// centre continues to every point of it), and for a quad four inner points besides.
std::vector<glm::dvec3> family_targets(const Light& l) {
  std::vector<glm::dvec3> t{l.centre()};
  if (l.kind == Light::Kind::kQuad)
    for (const double a : {0.25, 0.75})
      for (const double b : {0.25, 0.75}) t.push_back(l.position + a * l.e1 + b * l.e2);
  return t;
}

// A kind of chain (events, Fresnel reflections as TraceOptions::fresnel) by which paths from the
// eye leave the casters, and how many of kKindPaths paths did; or, inside_only, by which they
// only travel inside glass (a light there, found by inside_glass, ends such a chain).
struct LeavingKind {
  int events;
  std::uint32_t mask;
  int paths;
  std::vector<glm::dvec3> directions;  // the first kFamilySeeds paths' directions at the eye
  bool inside_only = false;
};

// The kinds, in order of first appearance: kKindPaths paths at random caster points, their
// Fresnel choices sampled as the camera's are, up to max_depth events; the leaving ones first,
// then those only seen inside glass.
std::vector<LeavingKind> leaving_kinds(const RenderScene& scene, const glm::dvec3& eye,
                                       const RenderOptions& options) {
  const World& world = scene.world();
  const int max_events = std::min(options.max_depth, 32);
  const GlassChoice glass = options.glass_reflection ? GlassChoice::kSample : GlassChoice::kRefract;
  Rng rng(Rng::mix(options.seed, 0x6c62272e07bb0142ull));
  std::vector<LeavingKind> kinds, inside;  // leaving the casters; travelling inside glass
  for (int i = 0; i < kKindPaths; ++i) {
    const std::optional<glm::dvec3> dir = sample_seed(world, eye, scene.casters(), rng);
    if (!dir) continue;
    Ray ray{eye, *dir, scene.tnear(eye), std::numeric_limits<double>::infinity()};
    std::uint32_t mask = 0;
    int depth = 0;  // glass surfaces entered and not left
    // Counts the path's kind; `leaves`: it leaves the casters after `events` (else it is inside
    // glass there).
    auto count = [&](int events, bool leaves) {
      std::vector<LeavingKind>& list = leaves ? kinds : inside;
      const auto known = std::find_if(list.begin(), list.end(), [&](const LeavingKind& k) {
        return k.events == events && k.mask == mask;
      });
      if (known == list.end()) {
        list.push_back({events, mask, 1, {*dir}, !leaves});
        return;
      }
      ++known->paths;
      if (known->directions.size() < std::size_t(kFamilySeeds)) known->directions.push_back(*dir);
    };
    for (int events = 0;; ++events) {
      const std::optional<HitRecord> hit = world.scene().intersect(ray);
      const bool on_caster =
          hit && world.material_of(*hit).specular() && scene.is_caster(hit->object_id);
      if (!on_caster) {
        if (events > 0) count(events, true);
        break;
      }
      if (events == max_events) break;
      const Material& m = world.material_of(*hit);
      const std::optional<Scattered> sc =
          scatter_specular(*hit, m, ray.dir, glass, rng, scene.tnear(hit->p), Transport::kRadiance);
      if (!sc) break;
      if (sc->fresnel_reflected) mask |= std::uint32_t(1) << events;
      const double before = glm::dot(ray.dir, hit->ng), after = glm::dot(sc->ray.dir, hit->ng);
      if (m.kind == Material::Kind::kDielectric && (before < 0.0) == (after < 0.0))
        depth += before < 0.0 ? 1 : -1;  // refracted: into the glass or out of it
      ray = sc->ray;
      if (depth > 0) count(events + 1, false);
    }
  }
  // Then the kinds seen only inside glass (searched for the lights there alone).
  for (LeavingKind& k : inside)
    if (std::none_of(kinds.begin(), kinds.end(), [&](const LeavingKind& l) {
          return l.events == k.events && l.mask == k.mask;
        }))
      kinds.push_back(std::move(k));
  return kinds;
}

// Whether p lies inside glass: an odd number of crossings of dielectric surfaces along at least
// two of three rays from it (scans with holes can let one ray out).
bool inside_glass(const RenderScene& scene, const glm::dvec3& p) {
  const World& world = scene.world();
  static constexpr glm::dvec3 kDirections[3] = {
      {0.267, 0.535, 0.802}, {-0.802, 0.267, -0.535}, {0.535, -0.802, -0.267}};
  int odd = 0;
  for (const glm::dvec3& d : kDirections) {
    Ray ray{p, glm::normalize(d), 0.0, std::numeric_limits<double>::infinity()};
    int crossings = 0;
    for (int hits = 0; hits < 256; ++hits) {
      const std::optional<HitRecord> h = world.scene().intersect(ray);
      if (!h) break;
      if (world.material_of(*h).kind == Material::Kind::kDielectric) ++crossings;
      ray.origin = h->p;
      ray.tnear = scene.tnear(h->p);
    }
    odd += crossings % 2;
  }
  return odd >= 2;
}

// The samples g < m with g % n == k: the k-th of n families' share of a light's m samples.
std::size_t dealt(std::size_t m, std::size_t n, std::size_t k) { return (m - k + n - 1) / n; }

}  // namespace

LightImages::LightImages(const RenderScene& scene, const CameraModel& camera,
                         const RenderOptions& options)
    : scene_(&scene), camera_(&camera), options_(&options) {
  const auto start = std::chrono::steady_clock::now();
  const World& world = scene.world();
  const std::vector<Light>& lights = world.lights();
  of_light_.resize(lights.size());
  samples_.assign(lights.size(), 0);
  first_block_.assign(lights.size() + 1, 0);
  if (!scene.casters().empty() && options.light_image_samples > 0) {
    centre_ = CasterDirections(scene).centre();
    const glm::dvec3& eye = camera.eye();
    const std::vector<LeavingKind> kinds = leaving_kinds(scene, eye, options);
    SearchOptions so;
    so.solve = options.solve;
    so.events = SearchOptions::Events::kExact;
    so.casters = scene.casters();
    // Seeded by the paths that left by the kind (they have its events and Fresnel choices; a
    // rare kind can still show the light: the glass ball's image after four reflections inside
    // it, 0.3 % of the paths), and random seeds up to kMinFamilySeeds in all; then rounds of
    // rings (below). One search per light, kind and target, in parallel; their solutions merged
    // in that order.
    struct Job {
      std::size_t light, kind;
      glm::dvec3 target;
      std::uint64_t stream;
    };
    std::vector<Job> jobs;
    for (std::size_t li = 0; li < lights.size(); ++li) {
      std::uint64_t stream = 0;
      const bool inside = inside_glass(scene, lights[li].centre());
      for (std::size_t k = 0; k < kinds.size(); ++k) {
        if (kinds[k].inside_only && !inside) continue;
        for (const glm::dvec3& target : family_targets(lights[li]))
          jobs.push_back({li, k, target, stream++});
      }
    }
    SolveWorkspace ws;
    // Round 0: the kinds' own paths and random seeds. Each later round: rings around the
    // smooth families (no rough object in the chain) the round before found, as seeds for the
    // kinds of one more event (where a chain grazes a smooth mirror, the next order's image lies
    // a pixel or two beside it, small, and few random paths take that kind there: on the mirror
    // torus one such image held most of a 64 spp render's squared error), until a round finds
    // none. Rough surfaces' glints are many and tiny; their pixels take the camera split.
    // Each job's seeds, made before its round runs (the searches run in parallel with the
    // merge, which adds families): round 0 the kind's paths, later rounds the rings.
    std::vector<std::vector<glm::dvec3>> job_seeds(jobs.size());
    for (std::size_t j = 0; j < jobs.size(); ++j) job_seeds[j] = kinds[jobs[j].kind].directions;
    const double pixel = 1.0 / camera.focal();
    std::vector<std::size_t> from(lights.size(), 0);  // the families the last round found
    for (int round = 0; round < kFamilyRounds; ++round) {
      if (round > 0) {
        bool any = false;
        for (std::size_t j = 0; j < jobs.size(); ++j) {
          const Job& job = jobs[j];
          const LeavingKind& kind = kinds[job.kind];
          std::vector<glm::dvec3>& seeds = job_seeds[j];
          seeds.clear();
          const std::vector<std::size_t>& fams = of_light_[job.light];
          for (std::size_t q = from[job.light]; q < fams.size(); ++q) {
            const Family& f = families_[fams[q]];
            if (!f.smooth || kind.events != f.events + 1) continue;
            if (seeds.size() + 1 + 3 * kRingSeeds > std::size_t(kMaxRingSeeds)) break;
            glm::dvec3 b1, b2;
            orthonormal_basis(f.direction, b1, b2);
            seeds.push_back(f.direction);
            for (const double rho : {1.0, 2.0, 4.0})
              for (int k = 0; k < kRingSeeds; ++k) {
                const double phi = 2.0 * std::numbers::pi * (k + 0.5 * (rho == 2.0)) / kRingSeeds;
                seeds.push_back(glm::normalize(
                    f.direction + rho * pixel * (std::cos(phi) * b1 + std::sin(phi) * b2)));
              }
          }
          any = any || !seeds.empty();
        }
        if (!any) break;
      }
      for (std::size_t li = 0; li < lights.size(); ++li) from[li] = of_light_[li].size();
      parallel_ordered(
          jobs.size(),
          [&](std::size_t j) {
            DenormalsZeroScope denormals;
            const Job& job = jobs[j];
            const LeavingKind& kind = kinds[job.kind];
            const std::vector<glm::dvec3>& seeds = job_seeds[j];
            if (round > 0 && seeds.empty()) return SearchResult{};
            SearchOptions o = so;
            o.solve.trace.max_events = kind.events;
            o.solve.trace.fresnel = kind.mask;
            o.rng_seed =
                Rng::mix(Rng::mix(options.seed ^ 0x1e3779b97f4a7c15ull, job.light), job.stream);
            o.seeds = round == 0 ? std::max(0, kMinFamilySeeds - int(seeds.size())) : 0;
            return find_connections(scene.tracer(), eye, job.target, o, seeds);
          },
          [&](std::size_t j, SearchResult&& r) {
            DenormalsZeroScope denormals;
            const std::size_t li = jobs[j].light;
            const glm::dvec3& target = jobs[j].target;
            SolveOptions solve = so.solve;
            solve.trace.max_events = kinds[jobs[j].kind].events;
            solve.trace.fresnel = kinds[jobs[j].kind].mask;
            for (const Solution& sol : r.solutions) {
              const Connection& c = sol.connection;
              bool casters_only = !c.vertices.empty();
              for (const PathVertex& v : c.vertices)
                casters_only = casters_only && scene.is_caster(v.object_id);
              if (!casters_only || !camera.raster(eye + c.direction)) continue;
              const int events = int(c.vertices.size());
              const std::uint32_t mask = fresnel_mask(c);
              // A family found before (for another point of the light) that leads to this
              // solution from its own direction is the same family.
              Family* known = nullptr;
              for (const std::size_t i : of_light_[li]) {
                Family& f = families_[i];
                if (known || f.events != events || f.mask != mask) continue;
                for (const Anchor& a : f.anchors) {
                  const Connection again =
                      solve_connection(scene.tracer(), eye, target, a.direction, solve, ws);
                  if (again.converged() && same_solution(again, c, so.distinct_angle)) {
                    known = &f;
                    break;
                  }
                }
              }
              if (known) {
                if (known->anchors.back().target != target)
                  known->anchors.push_back({target, c.direction});
                continue;
              }
              of_light_[li].push_back(families_.size());
              bool smooth = true;
              for (const PathVertex& v : c.vertices)
                smooth = smooth && !world.object(v.object_id).rough();
              families_.push_back({li, events, mask, c.direction, {{target, c.direction}}, smooth});
            }
          });
    }
    for (std::size_t li = 0; li < lights.size(); ++li) {
      const Light& l = lights[li];
      const std::size_t f = of_light_[li].size();
      samples_[li] =
          f == 0 ? 0
          : is_delta(l)
              ? f
              : std::max(f, std::min(kMaxSamples, std::size_t(options.light_image_samples) *
                                                      std::size_t(options.samples)));
    }
  }
  for (std::size_t li = 0; li < lights.size(); ++li)
    first_block_[li + 1] = first_block_[li] + (samples_[li] + kBlock - 1) / kBlock;
  setup_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::size_t LightImages::families() const { return families_.size(); }

std::size_t LightImages::blocks() const { return first_block_.back(); }

std::vector<std::size_t> LightImages::by_nearness(std::size_t li, int events, std::uint32_t mask,
                                                  const glm::dvec3& dir) const {
  std::vector<std::pair<double, std::size_t>> order;
  for (const std::size_t i : of_light_[li]) {
    const Family& f = families_[i];
    if (f.events == events && f.mask == mask) order.emplace_back(-glm::dot(f.direction, dir), i);
  }
  std::sort(order.begin(), order.end());
  std::vector<std::size_t> out;
  for (const auto& [d, i] : order) out.push_back(i);
  return out;
}

bool LightImages::owns(std::size_t index, const Connection& c, const glm::dvec3& s,
                       const glm::dvec3& nl, SolveWorkspace& ws, RenderStats& stats) const {
  const Family& f = families_[index];
  Connection other;
  for (const std::size_t g : by_nearness(f.light, f.events, f.mask, c.direction)) {
    if (g == index) return true;
    if (solve(families_[g], s, nl, ws, stats, other) &&
        same_solution(other, c, SearchOptions{}.distinct_angle))
      return false;
  }
  return false;
}

std::size_t LightImages::family_samples(std::size_t index) const {
  const Family& f = families_[index];
  const std::vector<std::size_t>& fams = of_light_[f.light];
  const std::size_t k = std::size_t(std::find(fams.begin(), fams.end(), index) - fams.begin());
  return dealt(samples_[f.light], fams.size(), k);
}

bool LightImages::solve(const Family& f, const glm::dvec3& s, const glm::dvec3& nl,
                        SolveWorkspace& ws, RenderStats& stats, Connection& out) const {
  SolveOptions so = options_->solve;
  so.trace.max_events = f.events;
  so.trace.fresnel = f.mask;
  const glm::dvec3& eye = camera_->eye();
  const Anchor* near = &f.anchors.front();
  for (const Anchor& a : f.anchors)
    if (glm::length(a.target - s) < glm::length(near->target - s)) near = &a;
  for (const Anchor* a : {near, &f.anchors.front()}) {
    out = solve_connection(scene_->tracer(), eye, s, a->direction, so, ws);
    ++stats.light_image_solves;
    stats.solver_rays += std::uint64_t(out.ray_casts);
    if (out.converged() && has_kind(out, std::size_t(f.events), f.mask)) break;
    if (a == &f.anchors.front()) return false;
  }
  for (const PathVertex& v : out.vertices)
    if (!scene_->is_caster(v.object_id)) return false;
  const Light& l = scene_->world().lights()[f.light];
  if (!is_delta(l) && !(-glm::dot(out.final_dir, nl) > 0.0)) return false;
  const double det = std::abs(out.jacobian_det);
  if (!(det > 0.0) || !std::isfinite(det)) return false;
  return !(scene_->area_lights() && chain_meets_light(*scene_, out, eye, s));
}

void LightImages::trace_block(std::size_t block, std::vector<LightSplat>& out,
                              RenderStats& stats) const {
  if (block >= blocks()) return;
  const std::size_t li =
      std::size_t(std::upper_bound(first_block_.begin(), first_block_.end(), block) -
                  first_block_.begin()) -
      1;
  const Light& l = scene_->world().lights()[li];
  const std::vector<std::size_t>& fams = of_light_[li];
  const std::size_t n = fams.size(), m = samples_[li];
  const std::size_t begin = (block - first_block_[li]) * kBlock, end = std::min(m, begin + kBlock);
  const glm::dvec3& eye = camera_->eye();
  SolveWorkspace ws;
  Connection c;
  for (std::size_t g = begin; g < end; ++g) {
    const std::size_t index = fams[g % n];
    const std::uint32_t j = std::uint32_t(g / n);
    const std::size_t mf = dealt(m, n, g % n);
    LightPoint lp{l.centre()};
    if (!is_delta(l)) {
      const PixelSample ps{j, std::uint32_t(mf),
                           Rng::mix(options_->seed ^ 0x2545f4914f6cdd1dull, std::uint64_t(index))};
      lp = sample_point_toward(l, centre_, ps.point(0));
    }
    if (!solve(families_[index], lp.p, lp.n, ws, stats, c) ||
        !owns(index, c, lp.p, lp.n, ws, stats))
      continue;
    const std::optional<glm::dvec2> px = camera_->raster(eye + c.direction);
    if (!px) continue;
    double q = 1.0;
    const glm::dvec3 t = chain_throughput(scene_->world(), c, eye, options_->glass_reflection, &q);
    const double ppsr = camera_->pixel_density(eye + c.direction, 1.0);
    const double det = std::abs(c.jacobian_det);
    double weight = ppsr / det;  // point light: T I ppsr / det
    const std::uint32_t pixel = camera_->pixel_index(*px);
    if (!is_delta(l)) {
      const double cos_l = -glm::dot(c.final_dir, lp.n);
      const double p_w = det / (lp.inverse_pdf * cos_l);
      weight = ppsr / (double(mf) * p_w + camera_samples(pixel) * q * ppsr);
    }
    const glm::dvec3 value = t * l.emission * weight;
    if (!finite(value)) continue;
    out.push_back({pixel, value});
    ++stats.light_image_splats;
  }
}

double LightImages::camera_weight(std::size_t li, const glm::dvec3& v0, const glm::dvec3& s,
                                  const glm::dvec3& nl, int events, std::uint32_t mask,
                                  SolveWorkspace& ws, RenderStats& stats) const {
  if (li >= samples_.size() || samples_[li] == 0) return 1.0;
  // The camera's chain, re-traced as a connection (its first trace ends at s).
  SolveOptions so = options_->solve;
  so.trace.max_events = events;
  so.trace.fresnel = mask;
  so.coarse_until = 0.0;
  so.max_iterations = 2;
  const glm::dvec3& eye = camera_->eye();
  const Connection mine = solve_connection(scene_->tracer(), eye, s, v0, so, ws);
  stats.solver_rays += std::uint64_t(mine.ray_casts);
  if (!mine.converged() || !has_kind(mine, std::size_t(events), mask)) return 1.0;
  // Its owner: the nearest family whose solve to s gives it (none: the camera's alone).
  std::size_t index = kNone;
  Connection theirs;
  for (const std::size_t g : by_nearness(li, events, mask, mine.direction))
    if (solve(families_[g], s, nl, ws, stats, theirs) &&
        same_solution(mine, theirs, SearchOptions{}.distinct_angle)) {
      index = g;
      break;
    }
  if (index == kNone) return 1.0;
  double q = 1.0;
  chain_throughput(scene_->world(), mine, eye, options_->glass_reflection, &q);
  const double cos_l = -glm::dot(mine.final_dir, nl);
  const double det = std::abs(mine.jacobian_det);
  if (!(cos_l > 0.0) || !(det > 0.0) || !std::isfinite(det)) return 1.0;
  const Light& l = scene_->world().lights()[li];
  const double p_w = point_toward_pdf(l, centre_, nl) * det / cos_l;
  double n = double(options_->samples);
  if (!camera_samples_.empty())
    if (const std::optional<glm::dvec2> px = camera_->raster(eye + v0))
      n = camera_samples(camera_->pixel_index(*px));
  const double camera = n * q * camera_->pixel_density(eye + v0, 1.0);
  return camera / (camera + double(family_samples(index)) * p_w);
}

double LightImages::camera_samples(std::uint32_t pixel) const {
  return pixel < camera_samples_.size() ? double(camera_samples_[pixel])
                                        : double(options_->samples);
}

}  // namespace speclink
