// Writes small PNG files for the texture and normal-map tests (libpng's simplified writer:
// 8-bit values as given, 16-bit ones with PNG_FORMAT_FLAG_LINEAR, also as given).
#pragma once

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <png.h>

namespace speclink::test {

// samples: width x height x channels (1 or 3), row-major from the top; each below 2^bits.
inline void write_test_png(const std::filesystem::path& path, int width, int height, int channels,
                           int bits, const std::vector<std::uint16_t>& samples) {
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = png_uint_32(width);
  png.height = png_uint_32(height);
  png.format = (channels == 1 ? PNG_FORMAT_GRAY : PNG_FORMAT_RGB) |
               (bits == 16 ? PNG_FORMAT_FLAG_LINEAR : 0u);
  bool ok = false;
  if (bits == 16) {
    ok = png_image_write_to_file(&png, path.c_str(), 0, samples.data(), 0, nullptr) != 0;
  } else {
    const std::vector<std::uint8_t> bytes(samples.begin(), samples.end());
    ok = png_image_write_to_file(&png, path.c_str(), 0, bytes.data(), 0, nullptr) != 0;
  }
  if (!ok) throw std::runtime_error("write_test_png: " + std::string(png.message));
}

// An RGB normal map encoding each normal n as (n + 1) / 2, `bits` 8 or 16.
inline void write_normal_png(const std::filesystem::path& path, int width, int height, int bits,
                             const std::vector<double>& normals_xyz) {
  const double top = bits == 16 ? 65535.0 : 255.0;
  std::vector<std::uint16_t> samples;
  for (double c : normals_xyz) samples.push_back(std::uint16_t(std::lround((c + 1.0) * 0.5 * top)));
  write_test_png(path, width, height, 3, bits, samples);
}

}  // namespace speclink::test
