// The lights as the camera sees them through mirrors and glass (docs/method.md section 2.3):
// the paths eye -> specular chain -> light, with no diffuse vertex. A camera path finds such a
// chain only where its pixel sample lands on the light's image, which for a small light is a
// speck (the glass ball's image of its r = 0.1 light after four reflections inside it covers
// under 1 % of a pixel: one sample in a hundred lands there and is worth a hundred others).
// Solved from the eye, the chains land on the image wherever it is:
//   - families: before rendering, paths from the eye at random caster points (Fresnel choices
//     sampled, up to max_depth events) give the kinds of chain (events, Fresnel reflections)
//     by which paths leave the casters, and, for a light inside glass (an odd number of glass
//     crossings on two of three rays from it), those by which they travel inside the glass;
//     per light and kind a search from the eye to the light's
//     centre (a quad's also to four inner points), seeded by those paths' directions and random
//     seeds, finds the families, one per distinct solution in the image;
//   - samples: each area light gets light_image_samples x samples points, dealt to its families
//     in turn; one solve from the family's direction (its anchor nearest the point) to a point
//     y of the light (sample_point_toward from the casters' centre, pdf_A) gives a chain, which
//     counts where the family owns it (no family of its kind with a direction nearer the
//     chain's gives it too) and is splatted into the pixel its first direction falls in, weight
//       T L ppsr / (M_f p_w + N q ppsr),  p_w = pdf_A(y) |det J_perp| / cos_l,
//     the balance heuristic against the camera's N samples in that pixel (ppsr: the camera's pixels
//     per steradian in that direction, q: the probability of the camera path's Fresnel choices,
//     M_f the family's samples). A point light's chain is solved once per family:
//     T I ppsr / |det J_perp| (the camera never hits a point light);
//   - the camera side: a camera path that meets an area light after a chain from the eye
//     counts its emission times N q ppsr / (N q ppsr + M_f p_w) where a family, solved to the
//     camera's light point, gives the same chain (the nearest such family owns it), and fully
//     where none does (a chain no family finds stays the camera's alone): the sum keeps the
//     mean whichever chains the families miss.
// Samples are solved in fixed blocks (the light tracer's blocks follow its photons'), each from
// its own pattern, so the splats do not depend on the thread count.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/connect/solver.h"
#include "speclink/render/camera.h"
#include "speclink/render/light_tracer.h"
#include "speclink/render/render_options.h"
#include "speclink/render/render_scene.h"

namespace speclink {

class LightImages {
 public:
  static constexpr std::size_t kBlock = 256;  // samples per block
  // Finds the families (nothing without casters, or with light_image_samples 0). The scene,
  // camera and options must outlive this object.
  LightImages(const RenderScene& scene, const CameraModel& camera, const RenderOptions& options);

  std::size_t families() const;
  std::size_t samples(std::size_t li) const { return li < samples_.size() ? samples_[li] : 0; }
  double setup_seconds() const { return setup_seconds_; }

  // The blocks of kBlock samples, numbered over the lights in order.
  std::size_t blocks() const;
  // Block b's splats (in sample order) and its solves in stats (light_image_solves,
  // light_image_splats).
  void trace_block(std::size_t block, std::vector<LightSplat>& out, RenderStats& stats) const;

  // The camera samples per pixel that meet the lights (row-major; empty: options.samples in
  // every pixel): N of the balance heuristic on both sides, pixel by pixel, where the camera split
  // gives some pixels more (RenderJob sets it from the plan before anything is traced).
  void set_camera_samples(std::vector<std::uint32_t> per_pixel) {
    camera_samples_ = std::move(per_pixel);
  }

  // The camera side's MIS weight for a camera path from the eye in direction v0 that meets area
  // light li at s (normal nl) after `events` specular events, `mask` of them Fresnel
  // reflections (TraceOptions::fresnel): N q ppsr / (N q ppsr + M_f p_w), or 1 where no family
  // gives the chain.
  double camera_weight(std::size_t li, const glm::dvec3& v0, const glm::dvec3& s,
                       const glm::dvec3& nl, int events, std::uint32_t mask, SolveWorkspace& ws,
                       RenderStats& stats) const;

 private:
  // Where a family was found: the light point searched to and the chain's direction at the eye.
  struct Anchor {
    glm::dvec3 target, direction;
  };
  struct Family {
    std::size_t light;
    int events;
    std::uint32_t mask;
    glm::dvec3 direction;         // at the eye, to the first target it was found for
    std::vector<Anchor> anchors;  // a sample's solve starts at the one nearest its light point
    bool smooth = true;           // its chain touches no rough object (WorldObject::rough)
  };
  // The chain from the family's anchor nearest s (then, if that fails, its first) to the light
  // point s, if it converges to a chain of the family's kind that ends at the front of the
  // light (normal nl) and touches only casters and no other light. A function of s alone.
  bool solve(const Family& f, const glm::dvec3& s, const glm::dvec3& nl, SolveWorkspace& ws,
             RenderStats& stats, Connection& out) const;
  // The families of light li and kind (events, mask), nearest dir first.
  std::vector<std::size_t> by_nearness(std::size_t li, int events, std::uint32_t mask,
                                       const glm::dvec3& dir) const;
  // Whether family `index` owns chain c (solved by it to s): no family of its kind whose
  // direction is nearer c's gives c when solved to s. Every chain some family gives has one
  // owner, and only the owner's samples count it.
  bool owns(std::size_t index, const Connection& c, const glm::dvec3& s, const glm::dvec3& nl,
            SolveWorkspace& ws, RenderStats& stats) const;
  std::size_t family_samples(std::size_t index) const;  // M_f
  double camera_samples(std::uint32_t pixel) const;     // N there

  const RenderScene* scene_;
  const CameraModel* camera_;
  const RenderOptions* options_;
  glm::dvec3 centre_{0.0};  // the casters' centre: where light points are sampled towards
  std::vector<Family> families_;
  std::vector<std::vector<std::size_t>> of_light_;  // family indices per light
  std::vector<std::size_t> samples_;                // per light: 0 without families
  std::vector<std::size_t> first_block_;            // per light, and the total at the end
  std::vector<std::uint32_t> camera_samples_;       // per pixel (set_camera_samples)
  double setup_seconds_ = 0.0;
};

}  // namespace speclink
