// A render's work units (render/render_job.h) in the order to hand them out to workers (threads
// or processes, whichever asks next), and their results, arriving in any order, put together
// into the image render() makes, bit for bit.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/render/image.h"
#include "speclink/render/light_tracer.h"

namespace speclink {

struct WorkUnit {
  enum class Kind : std::uint8_t { kLight, kRows };
  Kind kind = Kind::kRows;
  std::uint32_t begin = 0, end = 0;  // light tracing's blocks, or image rows, [begin, end)
  bool operator==(const WorkUnit&) const = default;
};

// The units of a frame for `workers` workers: light tracing's blocks first, in chunks of about a
// quarter of a worker's share (at most kMaxLightChunk blocks), so that the film's chunks arrive
// early and nearly in order; then bands of whole rows, each the rows left over 2 x workers (at
// least min_rows and at most kMaxBandPixels pixels), so that the bands shrink toward the end and
// the last ones finish together.
constexpr std::size_t kMaxLightChunk = 64;
constexpr std::size_t kMaxBandPixels = std::size_t(1) << 22;
std::vector<WorkUnit> work_units(std::size_t light_blocks, int width, int height, int workers,
                                 int min_rows = 1);

// Puts the units' results together: light chunks are summed into the film in block order (a
// chunk that arrives early waits for those before it), rows are the camera pass's per-pixel
// means. Each unit's result is given once; a unit out of range, twice or of the wrong size is a
// std::invalid_argument, as is a splat outside the image.
class FrameAssembler {
 public:
  FrameAssembler(int width, int height, std::size_t light_blocks);

  // A light unit's splats, its blocks' in block order.
  void add_light(const WorkUnit& unit, std::vector<LightSplat> splats);
  // A row unit's means, (end - begin) x width values, row-major.
  void add_rows(const WorkUnit& unit, std::span<const glm::dvec3> means);

  bool light_done() const { return next_block_ == light_blocks_; }
  bool complete() const { return light_done() && rows_done_ == std::size_t(height_); }
  // The image: per pixel the camera mean plus the film (pixel_value). std::logic_error unless
  // complete().
  const Image& image() const;

 private:
  void compose(int y0, int y1, std::span<const glm::dvec3> means);

  int width_, height_;
  std::size_t light_blocks_, next_block_ = 0, rows_done_ = 0;
  LightFilm film_;
  std::map<std::size_t, std::pair<std::size_t, std::vector<LightSplat>>> early_light_;  // by begin
  std::map<int, std::vector<glm::dvec3>> early_rows_;  // rows held until the film is complete
  std::vector<std::uint8_t> row_seen_;
  Image image_;
};

}  // namespace speclink
