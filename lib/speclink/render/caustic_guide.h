// The photon guide of the connection searches (docs/method.md, "The photon guide"): before
// rendering, photons from each light aimed at the casters follow their specular chains (split at
// glass into the reflected and the refracted branch) to the first diffuse surface; the grid
// cells where they land (dilated by one cell) are where connections of that kind of chain are
// searched, and the last specular vertices of the photons in a cell seed those searches. They
// meet point clouds on their splat disks (Scene::SplatShading::kDisks): a landing cell needs no
// smooth-surface hit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"

namespace speclink {

// A kind of caustic chain: its number of events, which of them reflect off glass
// (TraceOptions::fresnel, in connection order from the diffuse point), and with a guide the
// sorted cells where photons of that kind landed (dilated).
struct ChainKind {
  int events = 0;
  std::uint32_t fresnel = 0;
  std::vector<std::uint64_t> cells;
  // Up to photon_seeds photons per cell where they landed: the cell (sorted, repeated per
  // photon) and the photon's last specular vertex, which a search from the cell aims at.
  std::vector<std::uint64_t> photon_cells;
  std::vector<glm::dvec3> photon_vertices;
  std::size_t slot = 0;  // its place among all lights' kinds (light-major)
};

class CausticGuide {
 public:
  // Fresnel reflections are searched in chains of at most this many events.
  static constexpr int kMaxFresnel = 4;

  // The kinds of chain to search per light. Without connections (kPathTrace, kNone) or casters:
  // none. With options.guide_photons = 0: every event count 1 .. max_events, and with Fresnel
  // reflection (glass_reflection and a dielectric caster) every subset of its first kMaxFresnel
  // events that reflects, searched everywhere. Else the kinds the photons found, each where its
  // photons landed. Deterministic for any thread count.
  CausticGuide(const RenderScene& scene, const RenderOptions& options);

  // Whether connections search chains that reflect off glass.
  bool fresnel() const { return fresnel_; }
  bool guided() const { return guided_; }
  double cell_size() const { return cell_; }
  const std::vector<ChainKind>& kinds(std::size_t light) const { return kinds_[light]; }
  // The number of kinds over all lights (the slots of the per-row warm seeds).
  std::size_t chain_kinds() const { return chain_kinds_; }
  std::uint64_t landed() const { return landed_; }
  // The rays its photons cast.
  std::uint64_t rays() const { return rays_; }
  std::size_t cells() const;

  // Whether `kind` is searched at x (always without a guide).
  bool allows(const ChainKind& kind, const glm::dvec3& x) const;
  // The kind (events, Fresnel mask) of light li if it is searched at x, else nullptr.
  const ChainKind* searched_kind(std::size_t li, int events, std::uint32_t mask,
                                 const glm::dvec3& x) const;
  // Whether any kind of an area light the modes count is searched at x.
  bool area_light_cell(const glm::dvec3& x, const LightModes& modes = {}) const;
  // The last specular vertices of the photons of `kind` that landed in x's cell.
  std::span<const glm::dvec3> photons(const ChainKind& kind, const glm::dvec3& x) const;

 private:
  void trace_photons(const RenderScene& scene, const RenderOptions& options);
  std::uint64_t cell_key(const glm::dvec3& x) const;

  const std::vector<Light>* lights_;
  std::vector<std::vector<ChainKind>> kinds_;  // per light
  std::size_t chain_kinds_ = 0;
  bool fresnel_ = false;
  bool guided_ = false;
  double cell_ = 0.0;
  glm::dvec3 origin_{0.0};
  std::uint64_t landed_ = 0;
  std::uint64_t rays_ = 0;
};

}  // namespace speclink
