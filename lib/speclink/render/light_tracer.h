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
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "speclink/render/camera.h"
#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"

namespace speclink {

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

// The film light tracing adds to: per pixel the sum of the splats (row-major, top row first).
struct LightFilm {
  int width = 0, height = 0;
  std::vector<glm::dvec3> pixels;
};

class LightTracer {
 public:
  // photons[li]: the photons of light li (0: none, the camera-side techniques keep its caustics).
  LightTracer(const RenderScene& scene, const CameraModel& camera, const RenderOptions& options,
              std::vector<std::uint64_t> photons);

  std::uint64_t photons(std::size_t li) const { return li < photons_.size() ? photons_[li] : 0; }
  // Whether light tracing carries light li's caustics at the points the camera sees directly.
  bool covers(std::size_t li) const { return photons(li) > 0; }

  // Traces every light's photons and adds their splats to the film. blocks_done(n), if given, is
  // called from the worker threads after every n finished blocks of kBlock photons.
  static constexpr std::size_t kBlock = 4096;
  std::size_t blocks() const;
  void trace(LightFilm& film, RenderStats& stats,
             const std::function<void(std::size_t)>& blocks_done = {}) const;

  // The density of light tracing's photon at the light point y (normal n_y; any for a point
  // light) leaving in direction w_y: pdf_A(y) pdf(w_y) (pdf(w_y) alone for a point light).
  double emission_pdf(std::size_t li, const glm::dvec3& y, const glm::dvec3& n_y,
                      const glm::dvec3& w_y) const;

 private:
  struct Splat {
    std::uint32_t pixel;
    glm::dvec3 value;
  };
  void trace_block(std::size_t li, std::size_t block, std::vector<Splat>& out,
                   RenderStats& stats) const;

  const RenderScene* scene_;
  const CameraModel* camera_;
  const RenderOptions* options_;
  CasterDirections directions_;
  std::vector<std::uint64_t> photons_;
};

}  // namespace speclink
