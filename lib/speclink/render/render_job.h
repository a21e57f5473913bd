// One render as work units that can run in any process, thread and order: light tracing's blocks
// of photons and of the light images' samples, and the camera pass's image rows. Building a job
// builds what every unit reads, the same in every process for the same world and options: the
// integrator with its caustic guide, the light images' families, the plan (render/planner.h:
// decided from counted rays, not time) and the light tracer. render() runs a job in one process;
// render/work_units.h hands its units out and puts their results together into the same image, bit
// for bit.
#pragma once

#include <chrono>
#include <cstddef>
#include <functional>
#include <span>

#include <glm/vec3.hpp>

#include "speclink/geometry/world.h"
#include "speclink/render/camera.h"
#include "speclink/render/integrator.h"
#include "speclink/render/light_images.h"
#include "speclink/render/light_tracer.h"
#include "speclink/render/planner.h"
#include "speclink/render/render_options.h"

namespace speclink {

class RenderJob {
 public:
  // The world must be committed and outlive the job. Throws std::invalid_argument for options
  // out of range (RenderOptions::validate).
  RenderJob(const World& world, const Camera& camera, const RenderOptions& options);
  RenderJob(const RenderJob&) = delete;
  RenderJob& operator=(const RenderJob&) = delete;

  const Camera& camera() const { return camera_; }
  const Integrator& integrator() const { return integrator_; }
  const RenderPlan& plan() const { return plan_; }
  const LightTracer& light_tracer() const { return light_tracer_; }
  const LightImages& light_images() const { return light_images_; }
  // What building the job measured: the guide's counts and seconds, the pilot's seconds.
  const RenderStats& setup_stats() const { return setup_; }

  // Light tracing's blocks of LightTracer::kBlock photons (LightTracer::trace_blocks).
  std::size_t light_blocks() const { return light_tracer_.blocks(); }
  void trace_light(std::size_t begin, std::size_t end, const LightTracer::BlockDone& done) const {
    light_tracer_.trace_blocks(begin, end, done);
  }

  // The camera pass over rows [y0, y1), in parallel over rows; each row starts with fresh warm
  // seeds for its connections, so a row is the same whichever rows are rendered with it. done(y,
  // means) gets each row's per-pixel mean of the camera samples (width values), from the worker
  // threads, once per row.
  using RowDone = std::function<void(int y, std::span<const glm::dvec3> means)>;
  void render_rows(int y0, int y1, RenderStats& stats, const RowDone& done) const;

 private:
  // Pixel (x, y)'s camera split: --camera-split, or the plan's for its tile, or its own where it
  // meets a rough mirror or glass or a light first and that is larger (RenderPlan::through); `own`
  // says which of the last two.
  int split_at(int x, int y, bool* own = nullptr) const;

  std::chrono::steady_clock::time_point start_;
  Camera camera_;
  Integrator integrator_;
  RenderStats setup_;
  CameraModel camera_model_;
  LightImages light_images_;
  RenderPlan plan_;
  LightTracer light_tracer_;
};

// A pixel of the image: the camera pass's mean plus light tracing's film there.
inline glm::vec3 pixel_value(const glm::dvec3& camera_mean, const glm::dvec3& light) {
  return glm::vec3(camera_mean + light);
}

}  // namespace speclink
