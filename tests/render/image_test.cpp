// OpenEXR round trip (float, bit-exact), the PNG beside it (sRGB, clamped, NaN -> 0), and
// unreadable or unwritable files reported with their names.
#include "speclink/render/image.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <png.h>

#include "speclink/core/error.h"

namespace speclink {
namespace {

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("speclink_image_test_" + std::to_string(::getpid()) + "_" + name);
}

Image gradient(int w, int h) {
  Image im(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) im.at(x, y) = {x / float(w), y / float(h), 1e-3f * float(x * y)};
  return im;
}

TEST(Image, ExrRoundTripIsExact) {
  const auto path = temp_path("a.exr");
  Image im = gradient(37, 21);
  im.at(3, 4) = {1e6f, 0.0f, 123.456f};  // beyond half's range: stored as float
  write_exr(path, im);
  const Image back = read_exr(path);
  ASSERT_EQ(back.width, 37);
  ASSERT_EQ(back.height, 21);
  EXPECT_EQ(back.pixels, im.pixels);
  std::filesystem::remove(path);
}

TEST(Image, PngIsSrgbEncodedAndClamped) {
  const auto path = temp_path("a.png");
  Image im(4, 1);
  im.at(0, 0) = {0.0f, 0.5f, 1.0f};
  im.at(1, 0) = {2.0f, -1.0f, std::numeric_limits<float>::quiet_NaN()};
  im.at(2, 0) = {0.0031308f, 0.214f, 0.0f};
  im.at(3, 0) = {0.25f, 0.25f, 0.25f};
  write_png(path, im, 2.0);
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  ASSERT_TRUE(png_image_begin_read_from_file(&png, path.c_str()));
  png.format = PNG_FORMAT_RGB;
  std::vector<unsigned char> rgb(PNG_IMAGE_SIZE(png));
  ASSERT_TRUE(png_image_finish_read(&png, nullptr, rgb.data(), 0, nullptr));
  ASSERT_EQ(png.width, 4u);
  const auto expect = [](double linear) {
    return int(std::lround(255.0 * srgb_encode(std::clamp(2.0 * linear, 0.0, 1.0))));
  };
  EXPECT_EQ(rgb[0], 0);
  EXPECT_EQ(rgb[1], 255);  // 0.5 x exposure 2
  EXPECT_EQ(rgb[2], 255);
  EXPECT_EQ(rgb[3], 255);  // clamped
  EXPECT_EQ(rgb[4], 0);    // negative
  EXPECT_EQ(rgb[5], 0);    // NaN
  EXPECT_EQ(rgb[6], expect(0.0031308));
  EXPECT_EQ(rgb[7], expect(0.214));
  EXPECT_EQ(rgb[9], expect(0.25));
  EXPECT_NEAR(srgb_encode(0.5), 0.7353569830524495, 1e-12);
  std::filesystem::remove(path);
}

TEST(Image, BadFilesNameThemselves) {
  const auto junk = temp_path("junk.exr");
  std::ofstream(junk) << "not an exr file at all";
  try {
    (void)read_exr(junk);
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find(junk.string()), std::string::npos) << e.what();
  }
  std::filesystem::remove(junk);
  EXPECT_THROW((void)read_exr(temp_path("missing.exr")), FileError);
  const auto nowhere = std::filesystem::path("/nonexistent-dir/x.exr");
  try {
    write_exr(nowhere, gradient(2, 2));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.exr"), std::string::npos);
  }
  EXPECT_THROW(write_png("/nonexistent-dir/x.png", gradient(2, 2)), Error);
  EXPECT_THROW(write_exr(temp_path("empty.exr"), Image{}), Error);
}

}  // namespace
}  // namespace speclink
