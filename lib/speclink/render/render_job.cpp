#include "speclink/render/render_job.h"

#include <mutex>
#include <vector>

#include "speclink/core/finite.h"
#include "speclink/core/parallel.h"
#include "speclink/geometry/denormals.h"
#include "speclink/render/sampling.h"

namespace speclink {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

RenderStats guide_stats(const Integrator& integrator, std::chrono::steady_clock::time_point start) {
  RenderStats s;
  s.guide_landed = integrator.guide_landed();
  s.guide_cells = integrator.guide_cells();
  s.chain_kinds = integrator.chain_kinds();
  s.guide_seconds = seconds_since(start);
  return s;
}

}  // namespace

RenderJob::RenderJob(const World& world, const Camera& camera, const RenderOptions& options)
    : start_(std::chrono::steady_clock::now()),
      camera_(camera),
      integrator_(world, options),
      setup_(guide_stats(integrator_, start_)),
      camera_model_(camera_),
      light_images_(integrator_.scene(), camera_model_, integrator_.options()),
      // The plan (a pilot with light_paths auto), then light tracing: where it carries a light's
      // caustics decides what the camera paths count.
      plan_(plan_render(integrator_, camera_model_, integrator_.options())),
      light_tracer_(integrator_.scene(), camera_model_, integrator_.options(), plan_.photons,
                    plan_.coverage, &light_images_) {
  // The light images weigh each pixel's chains against the camera samples that pixel takes.
  if (light_images_.families() > 0) {
    const std::size_t w = std::size_t(camera_.width), h = std::size_t(camera_.height);
    std::vector<std::uint32_t> n(w * h);
    bool split = false;
    for (std::size_t y = 0; y < h; ++y)
      for (std::size_t x = 0; x < w; ++x) {
        const int k = split_at(int(x), int(y));
        split = split || k > 1;
        n[y * w + x] = std::uint32_t(options.samples) * std::uint32_t(k);
      }
    if (split) light_images_.set_camera_samples(std::move(n));
  }
  setup_.pilot_seconds = plan_.pilot_seconds;
  setup_.light_image_families = light_images_.families();
  setup_.light_image_seconds = light_images_.setup_seconds();
}

int RenderJob::split_at(int x, int y, bool* own) const {
  const RenderOptions& options = integrator_.options();
  if (options.camera_split != RenderOptions::kAutoSplit) return options.camera_split;
  const int tile = plan_.split_at(x, y);
  // A pixel that meets a rough mirror or glass or a light first (the plan's probes at four fixed
  // points of it, and its pilot's samples: the choice depends on none of the render's, so each
  // pixel's mean stays unbiased) takes its own split where it is larger.
  const std::size_t pixel = std::size_t(y) * std::size_t(camera_.width) + std::size_t(x);
  if (plan_.through.empty() || plan_.through[pixel] <= tile) return tile;
  if (own) *own = true;
  return plan_.through[pixel];
}

void RenderJob::render_rows(int y0, int y1, RenderStats& stats, const RowDone& done) const {
  const RenderOptions& options = integrator_.options();
  const LightCoverage& coverage = light_tracer_.coverage();
  const int width = camera_.width;
  if (y1 <= y0) return;
  std::mutex mutex;
  parallel_for(std::size_t(y1 - y0), 1, [&](std::size_t begin, std::size_t end) {
    DenormalsZeroScope denormals;
    RenderStats local;
    std::vector<glm::dvec3> means(static_cast<std::size_t>(width));
    for (std::size_t row = begin; row < end; ++row) {
      const std::size_t y = std::size_t(y0) + row;
      Integrator::Warm warm;        // per row: the result does not depend on the rows around it
      Integrator::Warm extra_warm;  // the camera split's extra samples' (below)
      for (int x = 0; x < width; ++x) {
        const std::uint64_t pixel = std::uint64_t(y) * std::uint64_t(width) + std::uint64_t(x);
        const std::span<const std::uint8_t> modes = coverage.at(x, int(y));
        bool own = false;
        const int split = split_at(x, int(y), &own);
        local.through_split_pixels += own;
        // The samples' direct light and the extra samples' together, the samples' caustics and
        // environment light (what the extra ones leave out) over the samples alone. Without a
        // split rest stays 0 and base is the samples' sum.
        glm::dvec3 base(0.0), rest(0.0);
        for (int s = 0; s < options.samples; ++s) {
          Rng rng(Rng::mix(options.seed, pixel * std::uint64_t(options.samples) + s));
          const PixelSample ps{std::uint32_t(s), std::uint32_t(options.samples),
                               Rng::mix(options.seed ^ 0x5851f42d4c957f2dull, pixel)};
          const glm::dvec2 jitter = options.stratified ? ps.point(kJitterDimension) : uniform2(rng);
          const Ray ray = camera_ray(camera_, x + jitter.x, double(y) + jitter.y);
          glm::dvec3 part(0.0);
          const glm::dvec3 l = integrator_.radiance(
              ray, rng, warm, local, options.stratified ? &ps : nullptr, modes,
              Integrator::FirstVertexTerms::kAll, &light_images_, split > 1 ? &part : nullptr);
          if (finite(l)) {
            base += l - part;
            rest += part;
          }
          ++local.camera_samples;
        }
        // The extra samples (docs/method.md section 2.5, step 5): a stratified set of their own,
        // with an RNG stream per pixel and warm seeds of their own (they search connections only
        // past a diffuse bounce), so the samples above are as without them.
        const std::uint32_t extra = std::uint32_t(options.samples) * std::uint32_t(split - 1);
        const std::uint64_t stream = Rng::mix(options.seed ^ 0x1f83d9abfb41bd6bull, pixel);
        for (std::uint32_t s = 0; s < extra; ++s) {
          Rng rng(Rng::mix(stream, s));
          const PixelSample ps{s, extra, Rng::mix(options.seed ^ 0x9b05688c2b3e6c1full, pixel)};
          const glm::dvec2 jitter = options.stratified ? ps.point(kJitterDimension) : uniform2(rng);
          const Ray ray = camera_ray(camera_, x + jitter.x, double(y) + jitter.y);
          const glm::dvec3 l =
              integrator_.radiance(ray, rng, extra_warm, local, options.stratified ? &ps : nullptr,
                                   modes, Integrator::FirstVertexTerms::kDirect, &light_images_);
          if (finite(l)) base += l;
          ++local.split_samples;
        }
        means[std::size_t(x)] =
            base / (double(options.samples) * split) + rest / double(options.samples);
      }
      done(int(y), means);
    }
    const std::lock_guard<std::mutex> lock(mutex);
    stats.add(local);
  });
}

}  // namespace speclink
