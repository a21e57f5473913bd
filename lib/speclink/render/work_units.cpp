#include "speclink/render/work_units.h"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "speclink/render/render_job.h"

namespace speclink {

std::vector<WorkUnit> work_units(std::size_t light_blocks, int width, int height, int workers,
                                 int min_rows) {
  const std::size_t w = std::size_t(std::max(1, workers));
  std::vector<WorkUnit> units;
  const std::size_t chunk =
      std::clamp<std::size_t>((light_blocks + 4 * w - 1) / (4 * w), 1, kMaxLightChunk);
  for (std::size_t b = 0; b < light_blocks; b += chunk)
    units.push_back({WorkUnit::Kind::kLight, std::uint32_t(b),
                     std::uint32_t(std::min(light_blocks, b + chunk))});
  const std::size_t most =
      std::max<std::size_t>(1, kMaxBandPixels / std::size_t(std::max(1, width)));
  const std::size_t least = std::min(most, std::size_t(std::max(1, min_rows)));
  for (std::size_t y = 0, rows = std::size_t(std::max(0, height)); y < rows;) {
    const std::size_t share = (rows - y + 2 * w - 1) / (2 * w);
    const std::size_t band = std::min({rows - y, most, std::max(least, share)});
    units.push_back({WorkUnit::Kind::kRows, std::uint32_t(y), std::uint32_t(y + band)});
    y += band;
  }
  return units;
}

FrameAssembler::FrameAssembler(int width, int height, std::size_t light_blocks)
    : width_(width),
      height_(height),
      light_blocks_(light_blocks),
      row_seen_(std::size_t(std::max(0, height)), 0),
      image_(width, height) {
  film_.width = width;
  film_.height = height;
  film_.pixels.assign(std::size_t(width) * std::size_t(height), glm::dvec3(0.0));
}

void FrameAssembler::add_light(const WorkUnit& unit, std::vector<LightSplat> splats) {
  if (unit.kind != WorkUnit::Kind::kLight || unit.begin >= unit.end || unit.end > light_blocks_ ||
      unit.begin < next_block_ || early_light_.count(unit.begin))
    throw std::invalid_argument("light blocks [" + std::to_string(unit.begin) + ", " +
                                std::to_string(unit.end) + ") out of range or given twice");
  const std::size_t pixels = film_.pixels.size();
  for (const LightSplat& s : splats)
    if (s.pixel >= pixels)
      throw std::invalid_argument("a splat at pixel " + std::to_string(s.pixel) +
                                  " outside the image");
  early_light_.emplace(unit.begin, std::make_pair(std::size_t(unit.end), std::move(splats)));
  // Sum every chunk that is next in block order.
  for (auto it = early_light_.begin(); it != early_light_.end() && it->first == next_block_;
       it = early_light_.erase(it)) {
    add_splats(film_, it->second.second);
    next_block_ = it->second.first;
  }
  if (light_done())
    for (auto it = early_rows_.begin(); it != early_rows_.end(); it = early_rows_.erase(it)) {
      const int rows = int(it->second.size() / std::size_t(width_));
      compose(it->first, it->first + rows, it->second);
    }
}

void FrameAssembler::add_rows(const WorkUnit& unit, std::span<const glm::dvec3> means) {
  if (unit.kind != WorkUnit::Kind::kRows || unit.begin >= unit.end ||
      unit.end > std::uint32_t(height_) ||
      means.size() != std::size_t(unit.end - unit.begin) * std::size_t(width_))
    throw std::invalid_argument("rows [" + std::to_string(unit.begin) + ", " +
                                std::to_string(unit.end) + ") out of range or of the wrong size");
  for (std::uint32_t y = unit.begin; y < unit.end; ++y)
    if (row_seen_[y]) throw std::invalid_argument("row " + std::to_string(y) + " given twice");
  for (std::uint32_t y = unit.begin; y < unit.end; ++y) row_seen_[y] = 1;
  rows_done_ += unit.end - unit.begin;
  if (light_done())
    compose(int(unit.begin), int(unit.end), means);
  else
    early_rows_.emplace(int(unit.begin), std::vector<glm::dvec3>(means.begin(), means.end()));
}

void FrameAssembler::compose(int y0, int y1, std::span<const glm::dvec3> means) {
  const std::size_t w = std::size_t(width_);
  for (int y = y0; y < y1; ++y)
    for (std::size_t x = 0; x < w; ++x) {
      const std::size_t pixel = std::size_t(y) * w + x;
      image_.at(int(x), y) = pixel_value(means[std::size_t(y - y0) * w + x], film_.pixels[pixel]);
    }
}

const Image& FrameAssembler::image() const {
  if (!complete()) throw std::logic_error("FrameAssembler::image: units are missing");
  return image_;
}

}  // namespace speclink
