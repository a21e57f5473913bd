// Caustics by specular connections (docs/method.md, "Connections in the renderer"): at a diffuse
// point x, for each light and kind of chain the guide searches there, find_connections to a point
// of the light and add each chain's T L cos(theta_0) / p_conn. The search is seeded by the
// previous pixel's solutions (warm seeds), the guide's photons in x's cell and random caster
// points; a chain that focuses light strongly gets focus_seeds more (ConnectEstimator::kBiased).
// kUnbiased weights each trial's solution by a Bernoulli estimate of 1 / p instead.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/connect/search.h"
#include "speclink/core/rng.h"
#include "speclink/render/caustic_guide.h"
#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"
#include "speclink/render/sampler.h"

namespace speclink {

class CausticSearch {
 public:
  // Per-row state: the last solutions per light and chain kind (ChainKind::slot).
  using Warm = std::vector<std::vector<glm::dvec3>>;

  // The scene and guide must outlive this object.
  CausticSearch(const RenderScene& scene, const CausticGuide& guide, const RenderOptions& options);

  // The caustic irradiance at x (unit normal n) from the connections to every light the modes
  // connect. mis_paths > 0: each area light's chain counts f / (p_conn + mis_paths p_pt), the
  // balance heuristic against that many path-traced directions at x; 0: f / p_conn. ps
  // (optional): the light points from this pixel sample's patterns instead of rng.
  glm::dvec3 irradiance(const glm::dvec3& x, const glm::dvec3& n, Rng& rng, Warm& warm,
                        RenderStats& stats, const PixelSample* ps, int mis_paths,
                        const LightModes& modes = {}) const;

  // p_conn: the density over directions at x with which the connections produce the specular
  // chain from x in direction v0 to the point s (normal nl) of light li; 0 where they cannot
  // (kind: the guide's searched_kind, nullptr if not searched at x; no seeds; a vertex off the
  // casters). chain (optional): the re-traced chain. Its ray casts count in stats.solver_rays.
  double pdf(std::size_t li, const ChainKind* kind, const glm::dvec3& x, const glm::dvec3& v0,
             const glm::dvec3& s, const glm::dvec3& nl, int events, std::uint32_t mask,
             SolveWorkspace& ws, RenderStats& stats, Connection* chain = nullptr) const;

  // Whether the kBiased search from x to s, starting from the warm seeds (Warm's slots), finds
  // `chain`, with fresh random seeds from rng; its solves count in stats->caustic_solves.
  bool finds(const ChainKind& kind, const glm::dvec3& x, const glm::dvec3& s,
             const Connection& chain, const Warm& warm, Rng& rng, RenderStats* stats) const;

 private:
  SearchOptions search_options(const ChainKind& kind) const;
  // kBiased's search of one kind from x to the light point s: the previous pixel's solutions
  // (warm_seeds), seeds at the photons that landed in x's cell (photon_seeds), the kind's
  // random seeds (warm_random_seeds of them with warm seeds), and where a chain found focuses,
  // focus_seeds more. `wanted`: stop once it is found (finds()).
  SearchResult biased_search(const ChainKind& kind, const glm::dvec3& x, const glm::dvec3& s,
                             std::span<const glm::dvec3> warm_seeds, Rng& rng, RenderStats* stats,
                             const Connection* wanted = nullptr,
                             bool* found_wanted = nullptr) const;
  // Whether a solution of r (a search from x0 to s) focuses by more than kFocusGain.
  bool focuses(const SearchResult& r, const glm::dvec3& x0, const glm::dvec3& s) const;

  const RenderScene* scene_;
  const CausticGuide* guide_;
  const RenderOptions* options_;
};

// Whether a light lies on a connection's chain from x0 before its end s (on the target light).
bool chain_meets_light(const RenderScene& scene, const Connection& c, const glm::dvec3& x0,
                       const glm::dvec3& s);

// T of a connection from x0: the product of the tints and Fresnel transmittances of its
// vertices and of each refraction's radiance scaling eta^2 (eta = n1 / n2 towards the light;
// over the chain (n_x0 / n_light)^2, 1 where both ends lie in one medium). choice (optional): the
// probability q that path tracing makes the same Fresnel choices (1 without glass_reflection, where
// it always refracts).
glm::dvec3 chain_throughput(const World& world, const Connection& c, const glm::dvec3& x0,
                            bool glass_reflection, double* choice = nullptr);

}  // namespace speclink
