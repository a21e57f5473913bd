// Caustics by light tracing (docs/method.md, "Light tracing"): photons leave each light toward
// the casters, follow mirrors and glass (Fresnel choices sampled, at most max_events events,
// ending at any light they meet, as the camera-side techniques' chains do) to the first diffuse
// surface, and where the camera sees that point directly they add to its pixel
//   (albedo / pi) beta T |du/dA| / N,
// beta = L_e cos_y / (pdf_A(y) pdf(w_y)) the photon's weight at its light point y, T the
// chain's tints, |du/dA| the camera's pixels per unit area there (CameraModel::pixel_density)
// and N the light's photon count. This counts the caustic paths camera -> x -> specular chain ->
// light whose diffuse vertex x the camera sees directly; the integrator leaves exactly those to
// it. Photons are traced in fixed blocks, each with its own random stream, and their splats are
// added in block order: the film does not depend on the thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/render/camera.h"
#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"

namespace speclink {

class LightImages;

// Directions from a point toward the casters: a mixture over their bounding spheres, each
// chosen in proportion to the solid angle it subtends and sampled uniformly in its cone (the
// whole sphere of directions from inside one). Every direction that can meet a caster first
// has a density; the others are never drawn and carry no caustic.
class CasterDirections {
 public:
  explicit CasterDirections(const RenderScene& scene);

  bool empty() const { return spheres_.empty(); }
  // The centre of the casters' bounds (what a photon's light point faces).
  const glm::dvec3& centre() const { return centre_; }
  // A direction from y and its density over the sphere of directions, from u in [0, 1)^3.
  struct Sample {
    glm::dvec3 dir;
    double pdf;
  };
  Sample sample(const glm::dvec3& y, double u0, const glm::dvec2& u) const;
  double pdf(const glm::dvec3& y, const glm::dvec3& dir) const;

 private:
  struct Sphere {
    glm::dvec3 centre;
    double radius;
  };
  std::vector<Sphere> spheres_;
  glm::dvec3 centre_{0.0};
};

// The mean of a colour's channels: what the planner's variances are of.
inline double channel_mean(const glm::dvec3& c) { return (c.x + c.y + c.z) / 3.0; }

// The film light tracing adds to: per pixel the sum of the splats (row-major, top row first).
// With moments (the planner's pilot) also the sum of their squares and their number.
struct LightFilm {
  int width = 0, height = 0;
  std::vector<glm::dvec3> pixels;
  bool moments = false;
  std::vector<double> squares;        // sum of channel_mean(splat)^2
  std::vector<std::uint32_t> splats;  // splats per pixel
};

// One photon's contribution to a pixel of the film (row-major index).
struct LightSplat {
  std::uint32_t pixel;
  glm::dvec3 value;
};

// Adds splats to the film in their order (the order fixes the floating-point sums).
void add_splats(LightFilm& film, std::span<const LightSplat> splats);

// The plan's LightModes flags per light and tile of kTile x kTile pixels: which lights light
// tracing carries at the points the camera sees directly (kLightTraced; the camera-side
// techniques take the rest), and which get no connections (kPathsOnly). render/planner.h
// decides.
class LightCoverage {
 public:
  static constexpr int kTile = 8;
  LightCoverage() = default;
  // Nothing covered.
  LightCoverage(int width, int height, std::size_t lights);

  int tiles_x() const { return tiles_x_; }
  int tiles_y() const { return tiles_y_; }
  std::size_t lights() const { return lights_; }
  // Sets or clears LightModes::kLightTraced.
  void set(int tile_x, int tile_y, std::size_t li, bool traced);
  void set_all(std::size_t li, bool traced);
  // Sets or clears LightModes::kPathsOnly.
  void set_paths_only(int tile_x, int tile_y, std::size_t li, bool paths_only);
  // The flags of every light at pixel (px, py), as Integrator::radiance takes them.
  std::span<const std::uint8_t> at(int px, int py) const;
  // Whether light tracing carries light li at pixel (px, py).
  bool covers(std::size_t li, int px, int py) const;
  bool paths_only(std::size_t li, int px, int py) const;
  // Whether light li is traced in any tile.
  bool any(std::size_t li) const;

 private:
  int tiles_x_ = 0, tiles_y_ = 0;
  std::size_t lights_ = 0;
  std::vector<std::uint8_t> flags_;  // [(ty tiles_x + tx) lights + li]
};

class LightTracer {
 public:
  // photons[li]: the photons of light li; coverage: where their splats count (elsewhere a photon
  // landing is dropped: the camera-side techniques count those paths). A light without photons
  // covers nothing. images (optional, outliving the tracer): the lights' images
  // (render/light_images.h), whose blocks follow the photons' and add to the same film.
  LightTracer(const RenderScene& scene, const CameraModel& camera, const RenderOptions& options,
              std::vector<std::uint64_t> photons, LightCoverage coverage,
              const LightImages* images = nullptr);

  std::uint64_t photons(std::size_t li) const { return li < photons_.size() ? photons_[li] : 0; }
  const LightCoverage& coverage() const { return coverage_; }

  // Traces every light's photons and adds their splats to the film. blocks_done(n), if given, is
  // called from the worker threads after every n finished blocks of kBlock photons.
  static constexpr std::size_t kBlock = 4096;
  // The blocks of kBlock photons, numbered over the lights in order, then the light images'
  // blocks.
  std::size_t blocks() const;
  void trace(LightFilm& film, RenderStats& stats,
             const std::function<void(std::size_t)>& blocks_done = {}) const;
  // Traces blocks [begin, end) (in parallel) and hands each block's splats and stats to done in
  // block order, from one thread at a time. trace() is this over every block, adding to the
  // film; a film summed from the blocks in the same order is the same bit for bit.
  using BlockDone = std::function<void(std::size_t block, std::vector<LightSplat>&& splats,
                                       const RenderStats& stats)>;
  void trace_blocks(std::size_t begin, std::size_t end, const BlockDone& done) const;

  // The density of light tracing's photon at the light point y (normal n_y; any for a point
  // light) leaving in direction w_y: pdf_A(y) pdf(w_y) (pdf(w_y) alone for a point light).
  double emission_pdf(std::size_t li, const glm::dvec3& y, const glm::dvec3& n_y,
                      const glm::dvec3& w_y) const;

 private:
  void trace_block(std::size_t li, std::size_t block, std::vector<LightSplat>& out,
                   RenderStats& stats) const;

  static constexpr std::size_t kImages = ~std::size_t(0);  // trace_blocks: a light image block
  const RenderScene* scene_;
  const CameraModel* camera_;
  const RenderOptions* options_;
  const LightImages* images_;
  CasterDirections directions_;
  std::vector<std::uint64_t> photons_;
  LightCoverage coverage_;
};

}  // namespace speclink
