#include "speclink/io/texture.h"

#include <cmath>
#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIO.h>
#include <ImfInputFile.h>
#include <png.h>

#include "speclink/core/error.h"
#include "speclink/core/format.h"
#include "speclink/io/file_bytes.h"

namespace speclink {
namespace {

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
constexpr unsigned char kExrMagic[4] = {0x76, 0x2f, 0x31, 0x01};

bool starts_with(std::string_view bytes, const unsigned char* magic, std::size_t n) {
  return bytes.size() >= n && std::memcmp(bytes.data(), magic, n) == 0;
}

std::string too_large(long long w, long long h) {
  return strf("%lld x %lld pixels, larger than the %d per side and %zu in all a texture may have",
              w, h, kMaxTextureSide, kMaxTexturePixels);
}

// --- PNG (libpng's low-level API: no gamma or colour conversion, unlike png_image)

// Everything the decoder fills lives here, outside the function that calls setjmp, so that a
// longjmp out of libpng skips no destructor and leaves no indeterminate local.
struct PngDecode {
  std::string_view bytes;
  std::size_t pos = 0;
  std::string error;
  png_uint_32 width = 0, height = 0;
  int bits = 0, channels = 0;
  std::vector<unsigned char> pixels;
  std::vector<png_bytep> rows;
};

void png_read_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* d = static_cast<PngDecode*>(png_get_io_ptr(png));
  if (n > d->bytes.size() - d->pos) png_error(png, "truncated file (the data ends early)");
  std::memcpy(out, d->bytes.data() + d->pos, n);
  d->pos += n;
}

void png_fail(png_structp png, png_const_charp message) {
  static_cast<PngDecode*>(png_get_error_ptr(png))->error = message ? message : "libpng error";
  png_longjmp(png, 1);
}

void png_ignore_warning(png_structp, png_const_charp) {}

// The error of a decode, set outside decode_png's frame: no std::string lives in the function
// that calls setjmp (its locals would be indeterminate after the longjmp).
[[gnu::noinline]] void fail_decode(PngDecode& d, const char* error) { d.error = error; }
[[gnu::noinline]] void fail_too_large(PngDecode& d) { d.error = too_large(d.width, d.height); }

bool decode_png(PngDecode& d) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &d, png_fail, png_ignore_warning);
  if (!png) {
    fail_decode(d, "cannot create a PNG reader");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    fail_decode(d, "cannot create a PNG reader");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, &d, png_read_memory);
  png_set_user_limits(png, kMaxTextureSide, kMaxTextureSide);
  png_set_chunk_malloc_max(png, png_alloc_size_t{8} << 20);
  png_read_info(png, info);
  int bit_depth = 0, colour = 0;
  png_get_IHDR(png, info, &d.width, &d.height, &bit_depth, &colour, nullptr, nullptr, nullptr);
  if (std::size_t(d.width) * std::size_t(d.height) > kMaxTexturePixels) {
    fail_too_large(d);
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_expand(png);  // palette -> RGB, grey below 8 bits -> 8, tRNS -> alpha
  png_set_strip_alpha(png);
  if (bit_depth == 16) png_set_swap(png);  // PNG stores 16-bit samples big-endian
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  d.bits = png_get_bit_depth(png, info);
  d.channels = png_get_channels(png, info);
  const std::size_t row_bytes = png_get_rowbytes(png, info);
  try {
    d.pixels.resize(row_bytes * d.height);
    d.rows.resize(d.height);
  } catch (const std::bad_alloc&) {
    fail_decode(d, "out of memory");
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  for (png_uint_32 y = 0; y < d.height; ++y) d.rows[y] = d.pixels.data() + y * row_bytes;
  png_read_image(png, d.rows.data());
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

TextureImage read_png(std::string_view bytes, const std::string& name) {
  PngDecode d;
  d.bytes = bytes;
  if (!decode_png(d)) throw FileError(name, "", "not a readable PNG image: " + d.error);
  if ((d.channels != 1 && d.channels != 3) || (d.bits != 8 && d.bits != 16))
    throw FileError(name, "",
                    strf("unexpected PNG layout (%d channels of %d bits)", d.channels, d.bits));
  TextureImage image;
  image.width = int(d.width);
  image.height = int(d.height);
  image.channels = d.channels;
  image.bits = d.bits;
  image.format = "PNG";
  image.texels.resize(std::size_t(d.width) * d.height);
  const float top = d.bits == 16 ? 65535.0f : 255.0f;  // value / top, correctly rounded
  const std::size_t samples = image.texels.size() * std::size_t(d.channels);
  for (std::size_t s = 0; s < samples; ++s) {
    std::uint32_t v = 0;
    if (d.bits == 16) {
      std::uint16_t w = 0;
      std::memcpy(&w, d.pixels.data() + 2 * s, 2);
      v = w;
    } else {
      v = d.pixels[s];
    }
    const float value = float(v) / top;
    glm::vec3& t = image.texels[s / std::size_t(d.channels)];
    if (d.channels == 1)
      t = glm::vec3(value);
    else
      t[int(s % 3)] = value;
  }
  return image;
}

// --- OpenEXR

class MemoryStream : public Imf::IStream {
 public:
  MemoryStream(std::string_view bytes, const std::string& name)
      : Imf::IStream(name.c_str()), bytes_(bytes) {}
  bool read(char c[], int n) override {
    if (n < 0 || std::size_t(n) > bytes_.size() - pos_)
      throw std::runtime_error("truncated file (the data ends early)");
    std::memcpy(c, bytes_.data() + pos_, std::size_t(n));
    pos_ += std::size_t(n);
    return pos_ < bytes_.size();
  }
  std::uint64_t tellg() override { return pos_; }
  void seekg(std::uint64_t pos) override {
    if (pos > bytes_.size()) throw std::runtime_error("seek past the end of the file");
    pos_ = std::size_t(pos);
  }

 private:
  std::string_view bytes_;
  std::size_t pos_ = 0;
};

TextureImage read_exr_texture(std::string_view bytes, const std::string& name) {
  // OpenEXR checks these in the header, before it allocates its line-offset tables. The limit is
  // process-wide; render/image.h's read_exr allows the same 16384 per side.
  static std::once_flag limits;
  std::call_once(limits, [] {
    Imf::Header::setMaxImageSize(kMaxTextureSide, kMaxTextureSide);
    Imf::Header::setMaxTileSize(kMaxTextureSide, kMaxTextureSide);
  });
  TextureImage image;
  image.format = "OpenEXR";
  try {
    MemoryStream stream(bytes, name);
    Imf::InputFile file(stream, 1);
    const Imath::Box2i dw = file.header().dataWindow();
    const long long w = (long long)dw.max.x - dw.min.x + 1, h = (long long)dw.max.y - dw.min.y + 1;
    if (w <= 0 || h <= 0) throw FileError(name, "header", "empty data window");
    if (w > kMaxTextureSide || h > kMaxTextureSide ||
        std::size_t(w) * std::size_t(h) > kMaxTexturePixels)
      throw FileError(name, "header", too_large(w, h));
    const Imf::ChannelList& list = file.header().channels();
    const bool rgb = list.findChannel("R") && list.findChannel("G") && list.findChannel("B");
    const bool grey = !rgb && list.findChannel("Y");
    if (!rgb && !grey) {
      std::string found;
      for (auto it = list.begin(); it != list.end(); ++it)
        found += (found.empty() ? "" : ", ") + std::string(it.name());
      throw FileError(name, "header",
                      "expected R, G and B channels (or Y), got " +
                          (found.empty() ? std::string("none") : found));
    }
    const Imf::PixelType type = list.findChannel(rgb ? "R" : "Y")->type;
    image.width = int(w);
    image.height = int(h);
    image.channels = rgb ? 3 : 1;
    image.bits = type == Imf::HALF ? 16 : 32;
    image.texels.assign(std::size_t(w) * std::size_t(h), glm::vec3(0.0f));
    constexpr std::size_t xs = sizeof(glm::vec3);
    const std::size_t ys = xs * std::size_t(w);
    char* origin = reinterpret_cast<char*>(image.texels.data()) -
                   std::ptrdiff_t(dw.min.x) * std::ptrdiff_t(xs) -
                   std::ptrdiff_t(dw.min.y) * std::ptrdiff_t(ys);
    Imf::FrameBuffer fb;
    if (rgb) {
      fb.insert("R", Imf::Slice(Imf::FLOAT, origin, xs, ys));
      fb.insert("G", Imf::Slice(Imf::FLOAT, origin + sizeof(float), xs, ys));
      fb.insert("B", Imf::Slice(Imf::FLOAT, origin + 2 * sizeof(float), xs, ys));
    } else {
      fb.insert("Y", Imf::Slice(Imf::FLOAT, origin, xs, ys));
    }
    file.setFrameBuffer(fb);
    file.readPixels(dw.min.y, dw.max.y);
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& e) {
    throw FileError(name, "", std::string("not a readable OpenEXR image: ") + e.what());
  }
  for (std::size_t i = 0; i < image.texels.size(); ++i) {
    glm::vec3& t = image.texels[i];
    if (image.channels == 1) t = glm::vec3(t.x);
    if (!std::isfinite(t.x) || !std::isfinite(t.y) || !std::isfinite(t.z))
      throw FileError(
          name,
          strf("pixel (%zu, %zu)", i % std::size_t(image.width), i / std::size_t(image.width)),
          strf("non-finite value (%g, %g, %g)", t.x, t.y, t.z));
  }
  return image;
}

}  // namespace

TextureImage read_texture_buffer(std::string_view bytes, std::string_view name_view) {
  const std::string name(name_view);
  if (starts_with(bytes, kPngSignature, sizeof kPngSignature)) return read_png(bytes, name);
  if (starts_with(bytes, kExrMagic, sizeof kExrMagic)) return read_exr_texture(bytes, name);
  throw FileError(name, "", "not a PNG or OpenEXR image (unknown signature)");
}

TextureImage read_texture(const std::filesystem::path& path) {
  const FileBytes bytes(path);
  return read_texture_buffer(bytes.view(), path.string());
}

}  // namespace speclink
