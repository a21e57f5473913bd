#include "speclink/render/caustic_search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <glm/geometric.hpp>

#include "speclink/core/finite.h"
#include "speclink/render/lights.h"
#include "speclink/render/sampling.h"
#include "speclink/render/specular.h"

namespace speclink {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = std::numbers::pi;
// A chain focuses when |det J_perp| is below its length squared (free space) by this factor.
constexpr double kFocusGain = 10.0;

// Appends the solutions of a later pass that r lacks (r's are kept even where the later pass,
// re-seeded at them, would not find them again), and counts its solves.
void add_new_solutions(SearchResult& r, SearchResult&& more, double distinct_angle) {
  for (Solution& sol : more.solutions) {
    bool have = false;
    for (const Solution& old : r.solutions)
      have = have || same_solution(sol.connection, old.connection, distinct_angle);
    if (!have) r.solutions.push_back(std::move(sol));
  }
  r.stats.seeds += more.stats.seeds;
}

}  // namespace

glm::dvec3 chain_throughput(const World& world, const Connection& c, const glm::dvec3& x0,
                            bool glass_reflection, double* choice) {
  glm::dvec3 t(1.0);
  double q = 1.0;  // path tracing chooses F or 1 - F at glass with glass_reflection
  glm::dvec3 prev = x0;
  for (const PathVertex& v : c.vertices) {
    const Material& m = world.material(v.material_id);
    const glm::dvec3 d = glm::normalize(v.p - prev);
    prev = v.p;
    switch (v.event) {
      case SpecularEvent::kReflect:
        t *= m.albedo;
        break;
      case SpecularEvent::kTotalInternalReflection:
        break;
      case SpecularEvent::kRefractIn:
      case SpecularEvent::kRefractOut: {
        // eta = n1 / n2 from x0's side to the light's: the radiance reaching x0 is the light's
        // scaled by eta^2 (Transport::kRadiance), with the chain's Fresnel transmittance.
        const double eta = v.event == SpecularEvent::kRefractIn ? 1.0 / m.ior : m.ior;
        const double f = fresnel_dielectric(std::abs(glm::dot(d, v.n)), eta);
        t *= m.albedo * ((1.0 - f) * eta * eta);
        q *= 1.0 - f;
        break;
      }
      case SpecularEvent::kFresnelReflection: {  // untinted; from outside when d.n < 0
        const double eta = glm::dot(d, v.n) < 0.0 ? 1.0 / m.ior : m.ior;
        const double f = fresnel_dielectric(std::abs(glm::dot(d, v.n)), eta);
        t *= f;
        q *= f;
        break;
      }
    }
  }
  if (choice) *choice = glass_reflection ? q : 1.0;
  return t;
}

CausticSearch::CausticSearch(const RenderScene& scene, const CausticGuide& guide,
                             const RenderOptions& options)
    : scene_(&scene), guide_(&guide), options_(&options) {}

bool CausticSearch::focuses(const SearchResult& r, const glm::dvec3& x0,
                            const glm::dvec3& s) const {
  for (const Solution& sol : r.solutions) {
    const Connection& c = sol.connection;
    double length = 0.0;
    glm::dvec3 from = x0;
    for (const PathVertex& v : c.vertices) {
      length += glm::length(v.p - from);
      from = v.p;
    }
    length += glm::length(s - from);
    if (std::abs(c.jacobian_det) * kFocusGain < length * length) return true;
  }
  return false;
}

bool chain_meets_light(const RenderScene& scene, const Connection& c, const glm::dvec3& x0,
                       const glm::dvec3& s) {
  glm::dvec3 from = x0;
  for (std::size_t i = 0; i <= c.vertices.size(); ++i) {
    const glm::dvec3 to = i < c.vertices.size() ? c.vertices[i].p : s;
    const glm::dvec3 d = to - from;
    const double len = glm::length(d);
    if (len > 0.0) {
      const Ray ray{from, d / len, scene.tnear(from), kInf};
      // Up to just before the segment's end: s itself is on the target light.
      if (scene.hit_light(ray, len * (1.0 - 1e-9))) return true;
    }
    from = to;
  }
  return false;
}

double CausticSearch::pdf(std::size_t li, const ChainKind* kind, const glm::dvec3& x,
                          const glm::dvec3& v0, const glm::dvec3& s, const glm::dvec3& nl,
                          int events, std::uint32_t mask, SolveWorkspace& ws, RenderStats& stats,
                          Connection* chain) const {
  if (!kind) return 0.0;
  if ((mask ? options_->fresnel_seeds : options_->connect_seeds) == 0) return 0.0;
  // The chain from v0 ends at s: the solver's first trace converges, and gives its Jacobian.
  SolveOptions so = options_->solve;
  so.trace.max_events = events;
  so.trace.fresnel = mask;
  so.coarse_until = 0.0;
  so.max_iterations = 2;
  Connection c = solve_connection(scene_->tracer(), x, s, v0, so, ws);
  stats.solver_rays += std::uint64_t(c.ray_casts);
  if (!c.converged() || !has_kind(c, std::size_t(events), mask)) return 0.0;
  if (chain) *chain = c;
  for (const PathVertex& v : c.vertices)
    if (!scene_->is_caster(v.object_id)) return 0.0;
  const double cos_l = -glm::dot(c.final_dir, nl);
  const double det = std::abs(c.jacobian_det);
  if (!(cos_l > 0.0) || !(det > 0.0) || !std::isfinite(det)) return 0.0;
  return point_toward_pdf(scene_->world().lights()[li], x, nl) * det / cos_l;
}

SearchOptions CausticSearch::search_options(const ChainKind& kind) const {
  SearchOptions so;
  so.solve = options_->solve;
  // Up to `events` events, keeping the chains of exactly that many: a chain of fewer is the
  // business of its own search. (Fewer-event paths still have a residual, on their last
  // segment, so seeds that start with too few events can gain one; with min_events = events
  // they would fail at once.)
  so.solve.trace.max_events = kind.events;
  so.solve.trace.fresnel = kind.fresnel;
  so.events = SearchOptions::Events::kExact;
  so.casters = scene_->casters();
  so.seeds = kind.fresnel ? options_->fresnel_seeds : options_->connect_seeds;
  return so;
}

SearchResult CausticSearch::biased_search(const ChainKind& kind, const glm::dvec3& x,
                                          const glm::dvec3& target,
                                          std::span<const glm::dvec3> warm_seeds, Rng& rng,
                                          RenderStats* stats, const Connection* wanted,
                                          bool* found_wanted) const {
  SearchOptions so = search_options(kind);
  // Asked only whether it finds `wanted`: stop when it does (the answer is the same as with
  // every seed run, since the focus pass below keeps what the first pass found).
  bool found = false;
  if (found_wanted) *found_wanted = false;
  if (wanted)
    so.until = [&found, wanted, angle = so.distinct_angle](const Connection& c) {
      return found = found || same_solution(c, *wanted, angle);
    };
  const int seeds = so.seeds;
  so.seeds = warm_seeds.empty() ? seeds : std::min(seeds, options_->warm_random_seeds);
  so.rng_seed = rng.next_u64();
  // The photons that landed in x's cell: their last specular vertices.
  std::span<const glm::dvec3> photons;
  if (seeds > 0) photons = guide_->photons(kind, x);
  // The previous pixel's solutions, or else the photons, with the random seeds.
  std::span<const glm::dvec3> extra = warm_seeds;
  std::vector<glm::dvec3> with_photons;
  if (warm_seeds.empty() && !photons.empty()) {
    for (const glm::dvec3& v : photons) with_photons.push_back(v - x);
    if (stats) stats->caustic_photon_seeds += photons.size();
    extra = with_photons;
  }
  SearchResult r = find_connections(scene_->tracer(), x, target, so, extra);
  if (stats) {
    stats->caustic_solves += std::uint64_t(r.stats.seeds);
    stats->solver_rays += std::uint64_t(r.stats.ray_casts);
  }
  // With warm seeds, then the photons that left the caster away from every solution found.
  if (!found && !warm_seeds.empty() && !photons.empty()) {
    const double skip = options_->photon_skip * guide_->cell_size();
    std::vector<std::pair<double, std::size_t>> far;  // distance to the nearest solution
    for (std::size_t i = 0; i < photons.size(); ++i) {
      double nearest = kInf;  // so that an infinite photon_skip skips every photon
      for (const Solution& sol : r.solutions)
        nearest = std::min(nearest, glm::length(sol.connection.vertices.front().p - photons[i]));
      if (nearest > skip) far.emplace_back(nearest, i);
    }
    // Farthest first, until one finds a solution found before: the photons nearer the known
    // solutions would find them too (on a smooth caster, all of them).
    std::sort(far.begin(), far.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    for (const auto& [distance, i] : far) with_photons.push_back(photons[i] - x);
    if (!with_photons.empty()) {
      SearchOptions po = so;
      po.seeds = 0;
      // The first pass's stop (the wanted chain), or a solution it found.
      po.until = [&, angle = so.distinct_angle](const Connection& c) {
        bool known = so.until && so.until(c);
        for (const Solution& old : r.solutions)
          known = known || same_solution(c, old.connection, angle);
        return known;
      };
      SearchResult more = find_connections(scene_->tracer(), x, target, po, with_photons);
      if (stats) {
        stats->caustic_solves += std::uint64_t(more.stats.seeds);
        stats->caustic_photon_seeds += std::uint64_t(more.stats.seeds);
        stats->solver_rays += std::uint64_t(more.stats.ray_casts);
      }
      add_new_solutions(r, std::move(more), so.distinct_angle);
    }
  }
  // A chain that focuses strongly (|det J| far below its length squared: near a fold or a
  // focus) has twins with small basins nearby, which the seeds often miss: look again with
  // focus_seeds more, seeded also by what was found (the photon seeds that converged among it).
  // The first pass's solutions are kept even where re-seeding at them would not find them again.
  if (!found && options_->focus_seeds > 0 && focuses(r, x, target)) {
    std::vector<glm::dvec3> again(warm_seeds.begin(), warm_seeds.end());
    for (const Solution& sol : r.solutions) again.push_back(sol.connection.direction);
    so.seeds = options_->focus_seeds;
    so.rng_seed = rng.next_u64();
    SearchResult more = find_connections(scene_->tracer(), x, target, so, again);
    if (stats) {
      stats->caustic_solves += std::uint64_t(more.stats.seeds);
      stats->solver_rays += std::uint64_t(more.stats.ray_casts);
      ++stats->caustic_focus;
    }
    add_new_solutions(r, std::move(more), so.distinct_angle);
  }
  if (found_wanted) *found_wanted = found;
  return r;
}

bool CausticSearch::finds(const ChainKind& kind, const glm::dvec3& x, const glm::dvec3& s,
                          const Connection& chain, const Warm& warm, Rng& rng,
                          RenderStats* stats) const {
  const std::span<const glm::dvec3> warm_seeds = kind.slot < warm.size()
                                                     ? std::span<const glm::dvec3>(warm[kind.slot])
                                                     : std::span<const glm::dvec3>();
  bool found = false;
  RenderStats own;
  biased_search(kind, x, s, warm_seeds, rng, &own, &chain, &found);
  if (stats) {
    stats->caustic_solves += own.caustic_solves;
    stats->solver_rays += own.solver_rays;
  }
  return found;
}

glm::dvec3 CausticSearch::irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng_in,
                                     Warm& warm, RenderStats& stats, const PixelSample* ps,
                                     int mis_paths, const LightModes& modes) const {
  glm::dvec3 e(0.0);
  const World& world = scene_->world();
  const std::vector<Light>& lights = world.lights();
  if (scene_->casters().empty() || lights.empty()) return e;
  if (warm.size() != guide_->chain_kinds()) warm.assign(guide_->chain_kinds(), {});
  SolveWorkspace ws;
  // Each search draws from its own stream, so skipping one (the guide) changes no other.
  const std::uint64_t stream = rng_in.next_u64();
  // One search per light and chain kind (number of events, and which reflect off glass): a
  // chain ends at the light, whatever lies beyond it. (A single search for up to max_events
  // events would follow a chain that passes the light on to the next caster behind it and miss
  // it.)
  std::size_t slot = 0;
  for (std::size_t li = 0; li < lights.size(); ++li)
    for (const ChainKind& kind : guide_->kinds(li)) {
      const Light& l = lights[li];
      const int events = kind.events;
      const std::size_t search = slot++;
      std::vector<glm::dvec3>& warm_seeds = warm[search];
      // Seeded by what the search is, not by its place in the list (which the guide changes).
      Rng rng(Rng::mix(Rng::mix(stream, li), std::uint64_t(events) << 32 | kind.fresnel));
      if (!modes.connected(li)) {
        warm_seeds.clear();
        continue;
      }
      if (!guide_->allows(kind, x)) {
        ++stats.caustic_skipped;
        warm_seeds.clear();
        continue;
      }
      // The target: the point light, or a point s of an area light sampled per area, weight
      // 1 / pdf for the chains that arrive at its front (so a chain that reaches only part of
      // the light is found where it exists). The previous pixel's solutions, found for another
      // point of the light, are still good seeds. With a pixel sample the point is its
      // pattern's (stratified over the pixel's samples; the sphere mixture's choice is the first
      // coordinate's).
      const glm::dvec2 u = is_delta(l) ? glm::dvec2(0.0)
                           : ps        ? ps->point(caustic_dimension(search))
                                       : uniform2(rng);
      const LightPoint lp = sample_point_toward(l, x, u);
      const glm::dvec3& target = lp.p;
      const SearchOptions so = search_options(kind);
      // The chains found, each with its weight: 1 for the biased M-seed estimate (each distinct
      // solution once); for the unbiased one, 1 / p(solution) by Bernoulli trials over the
      // number of random seeds.
      struct Found {
        Connection connection;
        double weight;
      };
      std::vector<Found> found;
      const int seeds = so.seeds;
      if (options_->estimator == ConnectEstimator::kBiased) {
        const SearchResult r = biased_search(kind, x, target, warm_seeds, rng, &stats);
        if (options_->reuse_solutions) warm_seeds.clear();
        for (const Solution& sol : r.solutions) {
          if (options_->reuse_solutions) warm_seeds.push_back(sol.connection.direction);
          found.push_back({sol.connection, 1.0});
        }
      } else {
        for (int t = 0; t < seeds; ++t) {
          const std::optional<glm::dvec3> seed = sample_seed(world, x, scene_->casters(), rng);
          if (!seed) continue;
          Connection c = solve_connection(scene_->tracer(), x, target, *seed, so.solve, ws);
          ++stats.caustic_solves;
          stats.solver_rays += std::uint64_t(c.ray_casts);
          if (!c.converged() || !has_kind(c, std::size_t(events), kind.fresnel)) continue;
          const InverseProbability ip = estimate_inverse_probability(scene_->tracer(), x, target, c,
                                                                     so, rng, options_->max_trials);
          stats.caustic_solves += std::uint64_t(ip.trials);
          stats.solver_rays += std::uint64_t(ip.trials) * std::uint64_t(c.ray_casts);
          stats.caustic_capped += ip.capped ? 1 : 0;
          found.push_back({std::move(c), double(ip.trials) / seeds});
        }
      }
      ++stats.caustic_searches;
      for (const Found& f : found) {
        const Connection* c = &f.connection;
        const double cos0 = glm::dot(c->direction, n);
        const double det = std::abs(c->jacobian_det);
        if (!(cos0 > 0.0) || !(det > 0.0) || !std::isfinite(det)) continue;
        if (scene_->area_lights() && chain_meets_light(*scene_, *c, x, target)) continue;
        double q = 1.0;
        const glm::dvec3 t = chain_throughput(world, *c, x, options_->glass_reflection, &q);
        double weight = f.weight * cos0;  // point light: intensity = emission, E = T I cos0 / det
        if (is_delta(l)) {
          weight /= det;
        } else {
          const double cos_l = -glm::dot(c->final_dir, lp.n);
          if (!(cos_l > 0.0)) continue;  // arrives at the light's back
          // f / p_conn = T L cos0 cos_l / (pdf_A det); with MIS f / (p_conn + n p_pt), finite
          // where det goes to zero.
          const double p_conn = det / (lp.inverse_pdf * cos_l);
          weight /= mis_paths > 0 ? p_conn + mis_paths * q * cos0 / kPi : p_conn;
        }
        const glm::dvec3 add = t * l.emission * weight;
        if (!finite(add)) continue;
        e += add;
        ++stats.caustic_paths;
      }
    }
  return e;
}

}  // namespace speclink
