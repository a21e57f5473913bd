// The renderer (METHOD.md section 6): camera paths through mirrors and glass to the first
// diffuse vertex, where the radiance is albedo / pi times the irradiance from
//   - direct light: one sample per light with a shadow ray (point, sphere and quad lights);
//   - caustics (light reaching the vertex through a chain of specular events), by one of
//     - kConnect: specular connections to a point of each light (find_connections with M
//       seeds plus the previous pixel's solutions, and seeds at the guide's photons that
//       landed near x (photon_seeds, photon_skip); the biased M-seed estimate adds each
//       distinct solution once), E += T I cos(theta_0) / |det J_perp|; one search per
//       number of events 1 .. max_events, each for chains of exactly that many that end at
//       the light (what lies beyond the light does not matter), where the guide's photons of
//       that many events landed;
//     - kPathTrace: one cosine-sampled direction followed through the specular chain until it
//       hits a light (point lights can never be hit: their caustics are black);
//     - kMis (the default): both, for area lights weighted by the balance heuristic over the
//       directions at x, with mis_paths path-traced directions per diffuse vertex. A
//       chain's densities there are p_conn = pdf_A(s) |det J_perp| / cos_l for a connection to
//       the light point s and p_pt = q cos(theta_0) / pi for path tracing (q: the probability
//       of its Fresnel choices at glass), and each technique's sample counts
//       f / (p_conn + mis_paths p_pt). Where |det J| goes to zero (the caustic's folds, whose
//       connection estimates are heavy-tailed) path tracing takes over; where the light is small
//       connections do. A chain the connections cannot find at x (no seeds for its kind, or
//       the solver cannot re-trace it) has p_conn = 0. The heuristic assumes they find every
//       chain they can trace, but kBiased's seeds miss chains with small basins (most of the
//       glass bunny's: render_bench --bunny), so for each path-traced chain their search at x
//       runs again (biased_search, to the chain's light point, from the warm seeds they had):
//       if it misses the chain, the path counts it alone (mis_search_again), which keeps the
//       mean whatever the chance of finding it. A path-traced chain of a kind the guide
//       does not search at x counts nothing, as in kConnect (where the guide skips every
//       search of the area lights, no path is traced). Point lights: kConnect's estimate. Both
//       techniques end a chain at the first light it meets (a connection through another
//       light, or through its own before s, counts nothing), and both drop a chain whose
//       scattered direction leaves on the wrong side of the geometric normal (grazing events on
//       smooth mesh normals and splat clouds' blended normals; PathEnd::kDegenerate);
//     - kNone.
//   - optionally diffuse interreflection (diffuse_bounces).
// Each light path is counted by exactly one technique: emission hit by a camera path counts
// only before its first diffuse vertex; after it, direct light and caustics come from the
// estimators at the diffuse vertices.
//
// Materials: diffuse (albedo / pi, two-sided), mirror (albedo tint), dielectric (Fresnel; the
// albedo tints each refraction, reflection is untinted). With `glass_reflection` (default)
// camera paths sample the Fresnel reflection with probability F, and connections also search
// the chains in which events reflect off glass (weight F; every subset of the first kMaxFresnel
// events of a chain, where the guide's photons, split at glass, landed). `glass_reflection =
// false` makes glass only refract (weight 1 - F) everywhere.
#pragma once

#include <cstdint>
#include <functional>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/connect/search.h"
#include "speclink/connect/tracer.h"
#include "speclink/core/rng.h"
#include "speclink/geometry/world.h"
#include "speclink/render/image.h"
#include "speclink/render/sampler.h"

namespace speclink {

enum class CausticMethod : std::uint8_t { kConnect, kPathTrace, kMis, kNone };
std::string_view to_string(CausticMethod method);

// How kConnect weighs what it finds (METHOD.md section 6).
enum class ConnectEstimator : std::uint8_t {
  // connect_seeds random seeds (plus warm ones), each distinct solution added once: low
  // variance, biased low when a solution's basin is small enough for M seeds to miss it.
  kBiased,
  // connect_seeds independent seed + solve trials, each converged one weighted by 1 / p from
  // Bernoulli trials (re-seeding until it is found again, at most max_trials; a capped estimate
  // is counted in RenderStats::caustic_capped and is a lower bound). No warm seeds.
  kUnbiased,
};
std::string_view to_string(ConnectEstimator estimator);

struct RenderOptions {
  int samples = 16;         // per pixel, jittered
  int max_depth = 8;        // specular bounces of a camera path before its diffuse vertex
  int diffuse_bounces = 0;  // indirect diffuse bounces (0: direct light and caustics only)
  CausticMethod caustics = CausticMethod::kMis;
  int max_events = 2;     // specular events of a caustic chain (both methods)
  int connect_seeds = 8;  // random seeds per caustic search and light
  // Seed each search also with the solutions of the previous pixel in the row (they converge in
  // a few steps, and a solution found once is rarely missed next door); a search that has them
  // runs only warm_random_seeds random seeds besides, to find solutions that appear.
  bool reuse_solutions = true;
  int warm_random_seeds = 4;
  // Random seeds per search of a chain kind that reflects off glass (glass_reflection): those
  // carry the Fresnel factor F (a few % at normal incidence) and doubled the searches of a
  // glass scene; warm searches run min(fresnel_seeds, warm_random_seeds).
  int fresnel_seeds = 2;
  // kBiased: where a chain found focuses light by more than 10x (|det J_perp| below a tenth of
  // its length squared: near a fold or a focus, where solutions come in pairs and the basin of
  // one is often small), the search runs again with this many more random seeds. 0: off.
  int focus_seeds = 32;
  // kBiased, with a guide: each search also aims seeds at the last specular vertex of up to
  // this many guide photons that landed in x's cell after a chain of the search's kind.
  // A photon that landed there followed a chain that exists (the guide aims photons at random
  // caster points, as the seeds do, but from the light), so it points at solutions where
  // random seeds from x miss them: chains through detailed geometry (the raw bunny scans) have
  // many solutions with tiny basins. A search with warm seeds (the previous pixel's solutions)
  // runs them after those, and only the photons that left the caster farther than photon_skip
  // guide cells from the first vertex of every solution found: on a smooth caster the others
  // would find the same solution again (all of them cost the glass ball 2x the solves), on
  // a detailed one the solutions lie close together and the previous pixel's are a few of
  // many. On the floor of the raw-scan bunnies under a small light (render_bench --bunny)
  // kConnect finds 3-15 % of path tracing's caustic with random seeds alone and about a third
  // with these; a smaller photon_skip finds more at more cost (docs/benchmarks.md). 0: off.
  // photon_skip infinite: photons only in searches without warm seeds (as in session 13).
  int photon_seeds = 32;
  double photon_skip = 1.0;
  ConnectEstimator estimator = ConnectEstimator::kBiased;
  // kMis: path-traced directions per diffuse vertex, for the area lights' chains (a path costs
  // a few ray casts, a connection search a few hundred). render_bench: 64 reaches 16's error in
  // 0.6-0.85x the time; where the guide skips the area lights' searches no path is traced.
  int mis_paths = 64;
  // kMis with kBiased: a path-traced chain that the connections could trace runs their search
  // at x again (to its light point, from their warm seeds); if that misses the chain, the path
  // counts it alone. Without it, chains whose basins the seeds miss are lost to both
  // techniques (on the glass bunny's floor, 88 % of the caustic; docs/benchmarks.md).
  bool mis_search_again = true;
  int max_trials = 256;          // kUnbiased: cap of the Bernoulli trials per solution
  bool glass_reflection = true;  // Fresnel reflection at dielectrics (sampled and connected)
  // kConnect and kMis: before rendering, trace this many photons per light through the casters and
  // search for connections only at diffuse points within one cell of where one landed (cells
  // of the scene diagonal / guide_resolution). Most diffuse points receive no caustic, and a
  // search that finds nothing costs every seed its whole budget. 0: search everywhere.
  int guide_photons = 200000;
  int guide_resolution = 256;
  // Stratified samples (render/sampler.h): a pixel's samples take their jitter, each light's
  // direct sample and each caustic search's light point from patterns that cover the square
  // evenly across the pixel (one correlated multi-jittered pattern per pixel and use), at the
  // first diffuse vertex. false: independent random points everywhere.
  bool stratified = true;
  std::uint64_t seed = 1;
  // The connection solver; trace.max_events is set from max_events. Coarse iterations on the
  // splat clouds' disks while |r| > 10 % of the scene (SolveOptions::coarse_until). Without the
  // model step: the renderer's solves mostly start next to a solution (the previous pixel's) or
  // in a basin without one, where it saves no trace and costs its model solves (measured in
  // docs/benchmarks.md, "Session 15": 1.08-1.2x the render time).
  SolveOptions solve = [] {
    SolveOptions o;
    o.coarse_until = 0.1;
    o.model_step = false;
    return o;
  }();
};

struct RenderStats {
  std::uint64_t camera_samples = 0;
  std::uint64_t diffuse_vertices = 0;
  std::uint64_t caustic_searches = 0;  // connection searches (per diffuse vertex, light, events)
  std::uint64_t caustic_solves = 0;    // solver runs in them
  std::uint64_t caustic_paths = 0;     // distinct solutions that contributed
  std::uint64_t caustic_skipped = 0;   // searches the guide skipped (no photon landed near)
  std::uint64_t caustic_capped = 0;    // kUnbiased: 1 / p estimates that hit max_trials
  std::uint64_t caustic_traced = 0;    // path-traced caustic chains that reached a light
  std::uint64_t caustic_focus = 0;     // searches run again for a focusing chain (focus_seeds)
  std::uint64_t caustic_photon_seeds = 0;  // solves seeded by the guide's photons (photon_seeds)
  // kMis with kBiased: path-traced chains the connections' search, run again, did not find
  // (counted by path tracing alone)
  std::uint64_t caustic_missed = 0;
  std::uint64_t guide_landed = 0;  // render(): the guide's photons that landed
  std::uint64_t guide_cells = 0;   // render(): the cells they marked, after dilation
  std::uint64_t chain_kinds = 0;   // render(): kinds searched (events, Fresnel subsets)
  double guide_seconds = 0.0;      // render(): time to build the guide
  double seconds = 0.0;
  void add(const RenderStats& o);
};

// Fresnel reflectance of a dielectric interface for unpolarized light: cos_i > 0 the incident
// cosine, eta = n_incident / n_transmitted. 1 under total internal reflection.
double fresnel_dielectric(double cos_i, double eta);

class Integrator {
 public:
  // The world must be committed and outlive the integrator. Throws std::invalid_argument for
  // options out of range (samples < 1, negative depths, max_events < 1, connect_seeds < 0).
  Integrator(const World& world, const RenderOptions& options);

  // Per-row state of the kConnect estimator: the last solutions per light and event count.
  using Warm = std::vector<std::vector<glm::dvec3>>;

  // Irradiance at x (unit normal n, the side light is gathered from), each a one-sample
  // estimate for the light sampling (exact for point lights). ps (optional): take the light
  // points from this pixel sample's patterns instead of rng.
  glm::dvec3 direct_irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                               const PixelSample* ps = nullptr) const;
  glm::dvec3 caustic_irradiance_connect(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                        Warm& warm, RenderStats& stats,
                                        const PixelSample* ps = nullptr) const;
  glm::dvec3 caustic_irradiance_path_traced(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                                            const PixelSample* ps = nullptr) const;
  // Both, weighted by the balance heuristic (kMis; the searches and guide of kConnect).
  glm::dvec3 caustic_irradiance_mis(const glm::dvec3& x, const glm::dvec3& n, Rng& rng, Warm& warm,
                                    RenderStats& stats, const PixelSample* ps = nullptr) const;

  // Radiance along a camera ray (one sample); ps (optional) at its first diffuse vertex.
  glm::dvec3 radiance(const Ray& ray, Rng& rng, Warm& warm, RenderStats& stats,
                      const PixelSample* ps = nullptr) const;
  // The pattern dimensions of a pixel sample: the camera jitter, the path-traced caustic's
  // first direction, light li's direct sample, and the light point of caustic search `slot`
  // (light-major over the chain kinds).
  static constexpr std::uint32_t kJitterDimension = 0, kPathDimension = 0xffffffffu;
  static std::uint32_t direct_dimension(std::size_t li) { return 1 + 2 * std::uint32_t(li); }
  static std::uint32_t caustic_dimension(std::size_t slot) { return 2 + 2 * std::uint32_t(slot); }

  // The primary ray through image position (px, py) in pixels (0..width, 0..height, y down).
  static Ray camera_ray(const Camera& camera, double px, double py);

  const RenderOptions& options() const { return options_; }
  // The caustic guide: photons that landed on a diffuse surface after a specular chain, and
  // the cells marked (after dilation), summed over the lights.
  std::uint64_t guide_landed() const { return guide_landed_; }
  std::size_t guide_cells() const;
  // The chain kinds searched per light: (events, Fresnel mask) pairs whose photons landed
  // somewhere (with a guide), else every one.
  std::size_t chain_kinds() const { return chain_kinds_; }

 private:
  struct LightHit {
    double t;
    glm::dvec3 radiance;
    std::size_t light;
  };
  std::optional<LightHit> hit_light(const Ray& ray, double tmax) const;
  bool visible(const glm::dvec3& from, const glm::dvec3& to) const;
  // Scatters `ray` at a specular hit in place (false: the path ends); weight *= the BSDF weight.
  // sample_reflection: choose Fresnel reflection at glass with probability F (else always
  // refract, weight 1 - F).
  // fresnel_reflected (optional): set to whether it chose a Fresnel reflection (not TIR).
  // force_reflection: reflect at glass (weight unchanged), for the guide's photons.
  // choice (optional): *= the probability of the Fresnel choice made (F or 1 - F when sampled).
  bool scatter_specular(const HitRecord& hit, const Material& m, Ray& ray, glm::dvec3& weight,
                        Rng& rng, bool sample_reflection, bool* fresnel_reflected = nullptr,
                        bool force_reflection = false, double* choice = nullptr) const;
  // A kind of caustic chain: its number of events, which of them reflect off glass
  // (TraceOptions::fresnel, in connection order from the diffuse point), and with a guide the
  // sorted cells where photons of that kind landed (dilated).
  struct ChainKind {
    int events;
    std::uint32_t fresnel;
    std::vector<std::uint64_t> cells;
    // Up to photon_seeds photons per cell where they landed: the cell (sorted, repeated per
    // photon) and the photon's last specular vertex, which a search from the cell aims at.
    std::vector<std::uint64_t> photon_cells;
    std::vector<glm::dvec3> photon_vertices;
    std::size_t slot;  // its place in Warm (light-major over the kinds)
  };
  // Fresnel reflections are searched in chains of at most this many events.
  static constexpr int kMaxFresnel = 4;
  void build_kinds();
  void build_guide();
  bool kind_allows(const ChainKind& kind, const glm::dvec3& x) const;
  // The kind (events, Fresnel mask) of light li if it is searched at x, else nullptr.
  const ChainKind* searched_kind(std::size_t li, int events, std::uint32_t mask,
                                 const glm::dvec3& x) const;
  std::uint64_t cell_key(const glm::dvec3& x) const;
  // T of a connection: the product of the tints and Fresnel transmittances of its vertices.
  // choice (optional): the probability q that path tracing makes the same Fresnel choices.
  glm::dvec3 chain_throughput(const Connection& c, const glm::dvec3& x0,
                              double* choice = nullptr) const;
  // The search of one kind of chain (its events, its Fresnel mask and casters, its seeds).
  SearchOptions search_options(const ChainKind& kind) const;
  // kBiased's search of one kind from x to the light point s: the previous pixel's solutions
  // (warm_seeds), seeds at the photons that landed in x's cell (photon_seeds), the kind's
  // random seeds (warm_random_seeds of them with warm seeds), and where a chain found focuses,
  // focus_seeds more. kMis runs it again for a path-traced chain (`wanted`), with the warm seeds
  // the connections had at x, to learn whether they could have found it: it stops once found.
  SearchResult biased_search(const ChainKind& kind, const glm::dvec3& x, const glm::dvec3& s,
                             std::span<const glm::dvec3> warm_seeds, Rng& rng, RenderStats* stats,
                             const Connection* wanted = nullptr,
                             bool* found_wanted = nullptr) const;
  glm::dvec3 connect_impl(const glm::dvec3& x, const glm::dvec3& n, Rng& rng, Warm& warm,
                          RenderStats& stats, const PixelSample* ps, bool mis) const;
  // Whether biased_search from x to s, starting from the warm seeds (Warm's slots), finds
  // `chain` (same_solution), with fresh random seeds from rng.
  // Its solves count in stats->caustic_solves.
  bool search_finds(const ChainKind& kind, const glm::dvec3& x, const glm::dvec3& s,
                    const Connection& chain, const Warm& warm, Rng& rng, RenderStats* stats) const;
  // ws: for kMis's re-traces (nullptr unless mis). warm (kMis with kBiased): the warm seeds
  // the connections had at x, to search again for a path-traced chain.
  glm::dvec3 path_traced_impl(const glm::dvec3& x, const glm::dvec3& n, Rng& rng,
                              const PixelSample* ps, bool mis, RenderStats* stats,
                              SolveWorkspace* ws, const Warm* warm = nullptr) const;
  // Whether a light lies on a connection's chain from x0 before its end s (on the target light).
  bool chain_meets_light(const Connection& c, const glm::dvec3& x0, const glm::dvec3& s) const;
  // Whether a solution of r (a search from x0 to s) focuses by more than kFocusGain.
  bool focuses(const SearchResult& r, const glm::dvec3& x0, const glm::dvec3& s) const;
  // The density over the light's area with which the connections pick the point s (normal nl)
  // of area light l, seen from x.
  static double light_point_pdf(const Light& l, const glm::dvec3& x, const glm::dvec3& nl);
  // p_conn of kMis: the density over directions at x with which the connections produce the
  // specular chain from x in direction v0 to the point s (normal nl) of light li; 0 where they
  // cannot (kind: searched_kind's, nullptr if not searched at x; no seeds; a vertex off the
  // casters).
  double connection_pdf(std::size_t li, const ChainKind* kind, const glm::dvec3& x,
                        const glm::dvec3& v0, const glm::dvec3& s, const glm::dvec3& nl, int events,
                        std::uint32_t mask, SolveWorkspace& ws, Connection* chain = nullptr) const;

  const World* world_;
  RenderOptions options_;
  SpecularTracer tracer_;
  std::vector<std::uint32_t> casters_;
  double scale_;
  // Per light, the chain kinds to search; fresnel_: glass_reflection and a dielectric caster.
  std::vector<std::vector<ChainKind>> kinds_;
  std::size_t chain_kinds_ = 0;
  bool fresnel_ = false;
  bool area_lights_ = false;  // a sphere or quad light: kMis also path-traces
  bool guided_ = false;
  double guide_cell_ = 0.0;
  glm::dvec3 guide_origin_{0.0};
  std::uint64_t guide_landed_ = 0;
};

// Renders the world through `camera` with TBB over rows (deterministic for a seed, any thread
// count). row_done is called once per finished row, from the worker threads.
Image render(const World& world, const Camera& camera, const RenderOptions& options,
             RenderStats* stats = nullptr, const std::function<void()>& row_done = {});

}  // namespace speclink
