#include "speclink/render/image.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfThreading.h>
#include <png.h>

#include "speclink/core/error.h"

namespace speclink {
namespace {

constexpr int kMaxSide = 16384;

Imf::FrameBuffer frame_buffer(float* base, int width, int min_x, int min_y) {
  // Slices address pixel (x, y) of the data window at base + 3 * ((y - min_y) * width + x -
  // min_x); OpenEXR wants the address of (0, 0).
  constexpr std::size_t xs = 3 * sizeof(float);
  const std::size_t ys = xs * std::size_t(width);
  char* origin = reinterpret_cast<char*>(base) - std::ptrdiff_t(min_x) * std::ptrdiff_t(xs) -
                 std::ptrdiff_t(min_y) * std::ptrdiff_t(ys);
  Imf::FrameBuffer fb;
  fb.insert("R", Imf::Slice(Imf::FLOAT, origin, xs, ys, 1, 1, 0.0));
  fb.insert("G", Imf::Slice(Imf::FLOAT, origin + sizeof(float), xs, ys, 1, 1, 0.0));
  fb.insert("B", Imf::Slice(Imf::FLOAT, origin + 2 * sizeof(float), xs, ys, 1, 1, 0.0));
  return fb;
}

}  // namespace

void write_exr(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != std::size_t(image.width) * std::size_t(image.height))
    throw Error(path.string() + ": cannot write an empty or inconsistent image");
  try {
    Imf::Header header(image.width, image.height);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const char* c : {"R", "G", "B"}) header.channels().insert(c, Imf::Channel(Imf::FLOAT));
    Imf::OutputFile file(path.c_str(), header, 1);
    // OpenEXR does not write through a const pointer's type; the data is only read.
    file.setFrameBuffer(frame_buffer(const_cast<float*>(&image.pixels[0].x), image.width, 0, 0));
    file.writePixels(image.height);
  } catch (const std::exception& e) {
    throw Error(path.string() + ": cannot write OpenEXR: " + e.what());
  }
}

Image read_exr(const std::filesystem::path& path) {
  try {
    Imf::InputFile file(path.c_str(), 1);
    const Imath::Box2i dw = file.header().dataWindow();
    const long w = long(dw.max.x) - dw.min.x + 1, h = long(dw.max.y) - dw.min.y + 1;
    if (w <= 0 || h <= 0 || w > kMaxSide || h > kMaxSide)
      throw FileError(path.string(), "header",
                      "data window " + std::to_string(w) + " x " + std::to_string(h) +
                          " is empty or larger than 16384 x 16384");
    const Imf::ChannelList& channels = file.header().channels();
    if (!channels.findChannel("R") && !channels.findChannel("G") && !channels.findChannel("B"))
      throw FileError(path.string(), "header", "no R, G or B channel");
    Image image(static_cast<int>(w), static_cast<int>(h));
    file.setFrameBuffer(frame_buffer(&image.pixels[0].x, int(w), dw.min.x, dw.min.y));
    file.readPixels(dw.min.y, dw.max.y);
    return image;
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& e) {
    throw FileError(path.string(), "", std::string("not a readable OpenEXR image: ") + e.what());
  }
}

double srgb_encode(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

void write_png(const std::filesystem::path& path, const Image& image, double exposure) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() != std::size_t(image.width) * std::size_t(image.height))
    throw Error(path.string() + ": cannot write an empty or inconsistent image");
  std::vector<unsigned char> rgb(image.pixels.size() * 3);
  for (std::size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double v = double(image.pixels[i][c]) * exposure;
      const double clamped = std::isfinite(v) ? std::clamp(v, 0.0, 1.0) : 0.0;
      rgb[3 * i + c] = static_cast<unsigned char>(std::lround(255.0 * srgb_encode(clamped)));
    }
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  png.width = png_uint_32(image.width);
  png.height = png_uint_32(image.height);
  png.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&png, path.c_str(), 0, rgb.data(), 0, nullptr)) {
    const std::string message = png.message;
    png_image_free(&png);
    throw Error(path.string() + ": cannot write PNG: " + message);
  }
}

}  // namespace speclink
