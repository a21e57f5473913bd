// Texture images: PNG 8/16-bit RGB and grey read with their stored values (no colour
// management), OpenEXR R, G, B, and broken, foreign or oversized files refused with the file's
// name before any pixel is allocated.
#include "speclink/io/texture.h"

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <zlib.h>

#include "io/texture_files.h"
#include "speclink/core/error.h"
#include "speclink/render/image.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void spit(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary) << bytes;
}

// The FileError's message when reading `path` (fails the test if it reads).
std::string read_error(const std::filesystem::path& path) {
  try {
    read_texture(path);
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path.string());
    return e.what();
  }
  ADD_FAILURE() << path << " was read";
  return {};
}

TEST(Texture, Png8And16BitKeepTheirStoredValues) {
  const auto dir = test::scratch_dir();
  std::vector<std::uint16_t> rgb8, rgb16, grey;
  for (int i = 0; i < 5 * 3 * 3; ++i) rgb8.push_back(std::uint16_t((i * 37) % 256));
  for (int i = 0; i < 5 * 3 * 3; ++i) rgb16.push_back(std::uint16_t((i * 7919) % 65536));
  for (int i = 0; i < 5 * 3; ++i) grey.push_back(std::uint16_t(i * 17));
  test::write_test_png(dir / "a.png", 5, 3, 3, 8, rgb8);
  test::write_test_png(dir / "b.png", 5, 3, 3, 16, rgb16);
  test::write_test_png(dir / "c.png", 5, 3, 1, 8, grey);
  const TextureImage a = read_texture(dir / "a.png");
  EXPECT_EQ(a.width, 5);
  EXPECT_EQ(a.height, 3);
  EXPECT_EQ(a.channels, 3);
  EXPECT_EQ(a.bits, 8);
  EXPECT_EQ(a.format, "PNG");
  const TextureImage b = read_texture(dir / "b.png");
  EXPECT_EQ(b.bits, 16);
  const TextureImage c = read_texture(dir / "c.png");
  EXPECT_EQ(c.channels, 1);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 5; ++x)
      for (int k = 0; k < 3; ++k) {
        const std::size_t i = std::size_t((y * 5 + x) * 3 + k);
        EXPECT_EQ(a.at(x, y)[k], float(rgb8[i]) / 255.0f);
        EXPECT_EQ(b.at(x, y)[k], float(rgb16[i]) / 65535.0f);
        EXPECT_EQ(c.at(x, y)[k], float(grey[std::size_t(y * 5 + x)]) / 255.0f);
      }
  std::filesystem::remove_all(dir);
}

TEST(Texture, ExrChannelsAsStored) {
  const auto dir = test::scratch_dir();
  Image im(4, 2);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 4; ++x) im.at(x, y) = {0.1f * x, -0.25f * y, 1.5f};
  write_exr(dir / "n.exr", im);
  const TextureImage t = read_texture(dir / "n.exr");
  EXPECT_EQ(t.format, "OpenEXR");
  EXPECT_EQ(t.channels, 3);
  EXPECT_EQ(t.bits, 32);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(t.at(x, y), im.at(x, y));
  im.at(2, 1).y = std::numeric_limits<float>::infinity();
  write_exr(dir / "inf.exr", im);
  try {
    read_texture(dir / "inf.exr");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.where(), "pixel (2, 1)");
    EXPECT_NE(e.message().find("non-finite"), std::string::npos) << e.what();
  }
  // Truncated: OpenEXR's own message, under the file's name.
  const std::string bytes = slurp(dir / "n.exr");
  spit(dir / "short.exr", bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(read_error(dir / "short.exr").find("not a readable OpenEXR image"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// A PNG of the given header with one IDAT of zero rows' worth of data (valid CRCs), to test the
// size checks, which come before any pixel data is decoded or allocated.
std::string png_with_header(std::uint32_t w, std::uint32_t h) {
  const auto be32 = [](std::uint32_t v) {
    return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
  };
  const auto chunk = [&](const std::string& type, const std::string& data) {
    const std::string body = type + data;
    const auto crc =
        std::uint32_t(crc32(0, reinterpret_cast<const Bytef*>(body.data()), uInt(body.size())));
    return be32(std::uint32_t(data.size())) + body + be32(crc);
  };
  std::string ihdr = be32(w) + be32(h) + std::string{8, 2, 0, 0, 0};  // 8-bit RGB
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", "") +
         chunk("IEND", "");
}

TEST(Texture, BadFilesAreRefusedWithTheirNames) {
  const auto dir = test::scratch_dir();
  test::write_test_png(dir / "ok.png", 16, 16, 3, 8, std::vector<std::uint16_t>(16 * 16 * 3, 90));
  const std::string ok = slurp(dir / "ok.png");
  spit(dir / "truncated.png", ok.substr(0, ok.size() - 30));
  std::string flipped = ok;
  flipped[ok.size() - 20] = char(flipped[ok.size() - 20] ^ 0x5a);  // inside IDAT or its CRC
  spit(dir / "corrupt.png", flipped);
  spit(dir / "text.png", "P3\n2 2\n255\n0 0 0 0 0 0 0 0 0 0 0 0\n");
  spit(dir / "empty.png", "");
  spit(dir / "wide.png", png_with_header(20000, 4));    // above 16384 per side
  spit(dir / "huge.png", png_with_header(8000, 8000));  // 64 M pixels, above 16.7 M
  EXPECT_NE(read_error(dir / "truncated.png").find("not a readable PNG image"), std::string::npos);
  EXPECT_NE(read_error(dir / "corrupt.png").find("not a readable PNG image"), std::string::npos);
  EXPECT_NE(read_error(dir / "text.png").find("not a PNG or OpenEXR image"), std::string::npos);
  EXPECT_NE(read_error(dir / "empty.png").find("not a PNG or OpenEXR image"), std::string::npos);
  EXPECT_NE(read_error(dir / "wide.png").find("not a readable PNG image"), std::string::npos);
  EXPECT_NE(read_error(dir / "huge.png").find("8000 x 8000 pixels, larger than"),
            std::string::npos);
  EXPECT_NE(read_error(dir / "none.png").find("no such file"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace speclink
