// Seeding, multi-start and the probability estimates of a connection (docs/method.md sections
// 1.5 and 1.6). A seed aims at a random point of a random specular caster (for a point cloud a
// random point of the cloud), the solver runs from it, and converged connections are merged into
// distinct solutions: same path signature (the sequence of objects and events) and directions
// within `distinct_angle`.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/connect/solver.h"
#include "speclink/core/rng.h"

namespace speclink {

struct SearchOptions {
  SolveOptions solve;
  int seeds = 16;                      // random seeds per search
  std::vector<std::uint32_t> casters;  // objects seeds aim at; empty: every specular object
                                       // the trace options allow
  double distinct_angle = 1e-4;        // radians
  std::uint64_t rng_seed = 1;
  // Which event counts are searched.
  //   kEach (default): one pass per count k = max(trace.min_events, 1) .. trace.max_events, each
  //     tracing through up to k events and keeping the chains of exactly k: a chain ends at the
  //     target even when a caster lies beyond it. `seeds` random seeds (and the extra seeds)
  //     per pass; solutions in order of k.
  //   kExact: one pass through up to trace.max_events, keeping chains of exactly that many.
  //   kUpTo: one pass through up to trace.max_events, any chain that converges. A chain that
  //     reaches the target with fewer events and then meets another caster is followed on to it
  //     (the residual is the last segment's) and missed.
  enum class Events : std::uint8_t { kEach, kExact, kUpTo };
  Events events = Events::kEach;
  // kEach: also the chains that reflect off glass where it could refract (Fresnel reflection):
  // per event count k, one pass per subset of the k events that reflect (TraceOptions::fresnel),
  // if a caster is a dielectric. Every pass keeps the chains whose Fresnel reflections are
  // exactly its subset (so none is counted twice). kExact and kUpTo take solve.trace.fresnel as
  // given, and keep exactly that subset.
  bool fresnel = false;
  // Stop at the first converged solution for which this is true, the search's other seeds not
  // run (for a caller that asks only whether the search finds a given chain: whether it does
  // is the same as with every seed run). Empty: run them all.
  std::function<bool(const Connection&)> until;
  // Seconds the search may take (> 0): past it no further seed starts (SearchStats::timed_out).
  // 0: no limit.
  double time_limit = 0.0;
  // Keep each solution's iterates (Solution::iterates, SolveOptions::record).
  bool record_iterates = false;
};

struct SearchStats {
  int seeds = 0;            // solves started (random and caller-given)
  int seeds_on_caster = 0;  // of those, seeds whose path had a specular vertex
  int converged = 0;        // of those, converged with the event count their pass searched
  long iterations = 0;      // summed over all solves (Connection::iterations)
  long evaluations = 0;     // summed over all solves (Connection::evaluations)
  long ray_casts = 0;
  double seconds = 0.0;
  bool timed_out = false;  // SearchOptions::time_limit passed with seeds not run
};

struct Solution {
  Connection connection;
  int found = 1;  // converged solves that landed on this solution
  // With SearchOptions::record_iterates: the iterates of the solve kept as `connection`.
  SolveRecord record;
};

struct SearchResult {
  std::vector<Solution> solutions;  // distinct, in order of first discovery
  SearchStats stats;
};

// The objects seeds aim at by default: specular ones, filtered by trace.allowed_objects.
std::vector<std::uint32_t> default_casters(const World& world, const TraceOptions& trace);

// A random seed direction from x0 towards a point of a random caster; nullopt if there is no
// caster or the point coincides with x0.
std::optional<glm::dvec3> sample_seed(const World& world, const glm::dvec3& x0,
                                      std::span<const std::uint32_t> casters, Rng& rng);

// The events of c that are Fresnel reflections, as a TraceOptions::fresnel mask.
std::uint32_t fresnel_mask(const Connection& c);
// Whether c has exactly `events` events, of which exactly the `fresnel` mask reflect off glass.
bool has_kind(const Connection& c, std::size_t events, std::uint32_t fresnel);
// Whether any of the objects is a dielectric (so Fresnel reflections can occur).
bool any_dielectric(const World& world, std::span<const std::uint32_t> objects);
// Whether two connections have the same path signature: objects and events, vertex by vertex.
bool same_path(const Connection& a, const Connection& b);
// Whether two converged connections are the same solution: the same path and directions within
// distinct_angle.
bool same_solution(const Connection& a, const Connection& b, double distinct_angle);

// Runs options.seeds random seeds plus every caller seed (directions from x0), keeps the
// distinct converged solutions (the biased M-seed estimate of section 6 adds each once); per
// event count for SearchOptions::Events::kEach.
SearchResult find_connections(const SpecularTracer& tracer, const glm::dvec3& x0,
                              const glm::dvec3& target, const SearchOptions& options,
                              std::span<const glm::dvec3> extra_seeds = {});

// The unbiased estimate of 1 / p(solution) of section 6: the number of independent random
// seed + solve trials until the same solution is found again (geometric, mean 1 / p). Stops at
// max_trials (then capped is set and the estimate is a lower bound).
struct InverseProbability {
  int trials = 0;
  bool capped = false;
};
InverseProbability estimate_inverse_probability(const SpecularTracer& tracer, const glm::dvec3& x0,
                                                const glm::dvec3& target,
                                                const Connection& solution,
                                                const SearchOptions& options, Rng& rng,
                                                int max_trials);

}  // namespace speclink
