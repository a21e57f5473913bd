// Texture images as stored, for data textures such as normal maps: PNG (8- or 16-bit, libpng)
// and OpenEXR (half or float, OpenEXR). Values are the file's own, with no colour management:
// a PNG's code value over its maximum (255 or 65535), whatever its gAMA, sRGB or iCCP chunks
// say; an EXR's R, G and B as stored. libpng and OpenEXR headers stay in texture.cpp.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>

namespace speclink {

struct TextureImage {
  int width = 0, height = 0;
  // Colour channels in the file: 1 (grey, copied to R, G and B) or 3 (RGB). Alpha is dropped.
  int channels = 0;
  int bits = 0;        // bits per channel: 8 or 16 (PNG; palettes and 1-4 bit grey read as 8),
                       // 16 (EXR half) or 32 (EXR float)
  std::string format;  // "PNG" or "OpenEXR"
  std::vector<glm::vec3> texels;  // row-major, the top row first

  const glm::vec3& at(int x, int y) const {
    return texels[std::size_t(y) * std::size_t(width) + std::size_t(x)];
  }
};

// The largest image read: kMaxTextureSide per side and kMaxTexturePixels in all (texels take
// 12 bytes each, so at most 192 MiB).
inline constexpr int kMaxTextureSide = 16384;
inline constexpr std::size_t kMaxTexturePixels = std::size_t{1} << 24;

// Reads a PNG or OpenEXR file, told apart by their signatures (the extension is not trusted).
// Throws FileError naming the file for a missing or unreadable file, another format, a
// truncated or corrupt image, an EXR without R, G and B channels, a non-finite EXR value
// ("pixel (x, y)") and an image above the limits (checked before any pixel is allocated).
TextureImage read_texture(const std::filesystem::path& path);

// The same from bytes in memory; `name` is used in error messages.
TextureImage read_texture_buffer(std::string_view bytes, std::string_view name);

}  // namespace speclink
