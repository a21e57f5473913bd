#include "speclink/connect/search.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <glm/geometric.hpp>

namespace speclink {

std::vector<std::uint32_t> default_casters(const World& world, const TraceOptions& trace) {
  std::vector<std::uint32_t> casters;
  for (std::uint32_t id = 0; id < world.object_count(); ++id) {
    if (!world.material(world.object(id).material_id).specular()) continue;
    if (!trace.allowed_objects.empty() &&
        (id >= trace.allowed_objects.size() || trace.allowed_objects[id] == 0))
      continue;
    casters.push_back(id);
  }
  return casters;
}

std::optional<glm::dvec3> sample_seed(const World& world, const glm::dvec3& x0,
                                      std::span<const std::uint32_t> casters, Rng& rng) {
  if (casters.empty()) return std::nullopt;
  const std::uint32_t id = casters[rng.below(std::uint32_t(casters.size()))];
  const double u1 = rng.uniform(), u2 = rng.uniform(), u3 = rng.uniform();
  const glm::dvec3 d = world.sample_point(id, u1, u2, u3) - x0;
  const double len = glm::length(d);
  if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
  return d / len;
}

std::uint32_t fresnel_mask(const Connection& c) {
  std::uint32_t mask = 0;
  for (std::size_t j = 0; j < c.vertices.size() && j < 32; ++j)
    if (c.vertices[j].event == SpecularEvent::kFresnelReflection) mask |= 1u << j;
  return mask;
}

bool has_kind(const Connection& c, std::size_t events, std::uint32_t fresnel) {
  return c.vertices.size() == events && fresnel_mask(c) == fresnel;
}

bool any_dielectric(const World& world, std::span<const std::uint32_t> objects) {
  for (const std::uint32_t id : objects)
    if (world.material(world.object(id).material_id).kind == Material::Kind::kDielectric)
      return true;
  return false;
}

bool same_path(const Connection& a, const Connection& b) {
  if (a.vertices.size() != b.vertices.size()) return false;
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    if (a.vertices[i].object_id != b.vertices[i].object_id ||
        a.vertices[i].event != b.vertices[i].event)
      return false;
  return true;
}

bool same_solution(const Connection& a, const Connection& b, double distinct_angle) {
  if (!same_path(a, b)) return false;
  // acos loses precision near 1; the half-angle chord is exact: |a - b| = 2 sin(angle / 2).
  const double angle = 2.0 * std::asin(std::min(1.0, 0.5 * glm::length(a.direction - b.direction)));
  return angle <= distinct_angle;
}

SearchResult find_connections(const SpecularTracer& tracer, const glm::dvec3& x0,
                              const glm::dvec3& target, const SearchOptions& options,
                              std::span<const glm::dvec3> extra_seeds) {
  const auto start = std::chrono::steady_clock::now();
  SearchResult result;
  const std::vector<std::uint32_t> casters =
      options.casters.empty() ? default_casters(tracer.world(), options.solve.trace)
                              : options.casters;
  Rng rng(options.rng_seed);
  SolveWorkspace ws;
  SolveOptions solve = options.solve;
  // The event count a converged chain must have, with solve.trace.fresnel as its Fresnel
  // reflections (0: any count and any reflections, kUpTo).
  std::size_t exact = 0;
  bool stop = false;  // options.until held, or the time limit passed
  SolveRecord record;
  if (options.record_iterates) solve.record = &record;
  const auto run = [&](const glm::dvec3& seed) {
    if (stop) return;
    if (options.time_limit > 0.0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
            options.time_limit) {
      stop = result.stats.timed_out = true;
      return;
    }
    Connection c = solve_connection(tracer, x0, target, seed, solve, ws);
    ++result.stats.seeds;
    result.stats.seeds_on_caster += c.seed_on_caster ? 1 : 0;
    result.stats.iterations += c.iterations;
    result.stats.evaluations += c.evaluations;
    result.stats.ray_casts += c.ray_casts;
    if (!c.converged() || (exact != 0 && !has_kind(c, exact, solve.trace.fresnel))) return;
    ++result.stats.converged;
    stop = options.until && options.until(c);
    for (Solution& s : result.solutions) {
      if (same_solution(s.connection, c, options.distinct_angle)) {
        ++s.found;
        if (c.residual < s.connection.residual) {
          s.connection = std::move(c);
          std::swap(s.record, record);
        }
        return;
      }
    }
    result.solutions.push_back({std::move(c), 1, {}});
    std::swap(result.solutions.back().record, record);
  };
  const auto pass = [&] {
    for (const glm::dvec3& seed : extra_seeds) run(seed);
    for (int i = 0; i < options.seeds && !stop; ++i) {
      if (const auto seed = sample_seed(tracer.world(), x0, casters, rng)) {
        run(*seed);
      } else {
        ++result.stats.seeds;
      }
    }
  };
  const int max_events = options.solve.trace.max_events;
  // kEach: Fresnel subsets are searched only if a caster is glass.
  const bool fresnel = options.fresnel && any_dielectric(tracer.world(), casters);
  switch (options.events) {
    case SearchOptions::Events::kEach:
      for (int k = std::max(options.solve.trace.min_events, 1); k <= max_events; ++k) {
        solve.trace.max_events = k;
        exact = std::size_t(k);
        // Subsets of the k events that reflect off glass (at most the first 16 events).
        const std::uint32_t masks = fresnel ? 1u << std::min(k, 16) : 1u;
        for (std::uint32_t mask = 0; mask < masks; ++mask) {
          solve.trace.fresnel = mask;
          pass();
        }
      }
      break;
    case SearchOptions::Events::kExact:
      exact = std::size_t(std::max(max_events, 0));
      if (exact != 0) pass();
      break;
    case SearchOptions::Events::kUpTo:
      pass();
      break;
  }
  result.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

InverseProbability estimate_inverse_probability(const SpecularTracer& tracer, const glm::dvec3& x0,
                                                const glm::dvec3& target,
                                                const Connection& solution,
                                                const SearchOptions& options, Rng& rng,
                                                int max_trials) {
  const std::vector<std::uint32_t> casters =
      options.casters.empty() ? default_casters(tracer.world(), options.solve.trace)
                              : options.casters;
  SolveWorkspace ws;
  InverseProbability out;
  // The pass that finds the solution (kEach: the one for its event count).
  SolveOptions solve = options.solve;
  if (options.events == SearchOptions::Events::kEach) {
    solve.trace.max_events = int(solution.vertices.size());
    solve.trace.fresnel = fresnel_mask(solution);
  }
  for (out.trials = 1; out.trials <= max_trials; ++out.trials) {
    const auto seed = sample_seed(tracer.world(), x0, casters, rng);
    if (!seed) continue;
    const Connection c = solve_connection(tracer, x0, target, *seed, solve, ws);
    if (c.converged() && same_solution(solution, c, options.distinct_angle)) return out;
  }
  out.trials = max_trials;
  out.capped = true;
  return out;
}

}  // namespace speclink
