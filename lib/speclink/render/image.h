// A linear-RGB float image and its files: OpenEXR (float R, G, B; what a renderer's output is
// measured in) and an 8-bit sRGB PNG beside it to look at. OpenEXR and libpng headers stay in
// image.cpp.
#pragma once

#include <cstddef>
#include <filesystem>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

struct Image {
  int width = 0, height = 0;
  std::vector<glm::vec3> pixels;  // row-major, the top row first; linear RGB radiance

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(std::size_t(w) * std::size_t(h)) {}
  glm::vec3& at(int x, int y) { return pixels[std::size_t(y) * std::size_t(width) + x]; }
  const glm::vec3& at(int x, int y) const {
    return pixels[std::size_t(y) * std::size_t(width) + x];
  }
};

// Writes float R, G, B channels (ZIP compression). Throws speclink::Error naming the file.
void write_exr(const std::filesystem::path& path, const Image& image);
// Reads the R, G, B channels of an OpenEXR file (missing channels read as 0). Throws
// speclink::FileError naming the file for anything OpenEXR cannot read or a non-RGB file, and
// for images above 16384 x 16384.
Image read_exr(const std::filesystem::path& path);

// Writes 8-bit sRGB: each channel times `exposure`, clamped to [0, 1] (non-finite values
// become 0), then the sRGB transfer curve. Throws speclink::Error naming the file.
void write_png(const std::filesystem::path& path, const Image& image, double exposure = 1.0);

// The sRGB transfer curve of a linear value in [0, 1].
double srgb_encode(double linear);

}  // namespace speclink
