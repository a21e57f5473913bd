// Normal maps in scene files: the bundled mapped planes bend their shading normals, image maps
// (PNG 8 and 16 bit, OpenEXR) give the normals their texels encode, meshes take the map at
// their OBJ texture coordinates, and bad images are reported at the "file" key with the pixel.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <glm/geometric.hpp>

#include "io/texture_files.h"
#include "speclink/core/error.h"
#include "speclink/render/image.h"
#include "speclink/scene/scene_file.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::filesystem::path scenes_dir() { return test::data_dir() / "scenes"; }

bool log_mentions(const LoadedScene& s, const std::string& text) {
  for (const std::string& line : s.log)
    if (line.find(text) != std::string::npos) return true;
  return false;
}

// A mirror quad 2 x 2 at z = 0 (normal +z) with the given normal_map object.
std::string mapped_quad(const std::string& normal_map) {
  return R"({"materials": {"m": {"type": "mirror"}},
             "objects": [{"type": "quad", "material": "m", "corner": [-1, -1, 0],
                          "e1": [2, 0, 0], "e2": [0, 2, 0], "normal_map": )" +
         normal_map + "}]}";
}

glm::dvec3 normal_at(const LoadedScene& s, double x, double y) {
  const auto hit = s.world.scene().intersect(Ray{{x, y, 1.0}, {0.0, 0.0, -1.0}});
  EXPECT_TRUE(hit);
  return hit ? hit->ns : glm::dvec3(0.0);
}

TEST(SceneNormalMap, BundledPlanesBendTheirNormals) {
  for (const char* file : {"gaussian-mirror-plane.json", "fractal-mirror-plane.json",
                           "gaussian-glass-plane.json", "fractal-glass-plane.json"}) {
    SCOPED_TRACE(file);
    const LoadedScene s = load_scene(scenes_dir() / file);
    const std::string kind = file[0] == 'g' ? "gaussian" : "fractal";
    EXPECT_TRUE(log_mentions(s, kind + " normal map (")) << s.log[0];
    const WorldObject& plane = s.world.object(0);
    // Over a grid of the plane's points, the shading normals spread around the plane's.
    double tilt_sum = 0.0, tilt_max = 0.0;
    int n = 0;
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) {
        const glm::dvec3 p =
            plane.bounds.min + (plane.bounds.max - plane.bounds.min) *
                                   glm::dvec3((i + 0.5) / 40, (j + 0.5) / 40, (j + 0.5) / 40);
        const glm::dvec3 eye = s.world.camera()->eye;
        const auto hit = s.world.scene().intersect(Ray{eye, glm::normalize(p - eye)});
        if (!hit || hit->object_id != 0) continue;
        const double tilt = std::acos(std::min(1.0, glm::dot(hit->ns, hit->ng)));
        tilt_sum += tilt;
        tilt_max = std::max(tilt_max, tilt);
        ++n;
      }
    ASSERT_GT(n, 200);
    EXPECT_GT(tilt_sum / n, 0.02);  // radians
    EXPECT_LT(tilt_max, 1.2);
  }
}

TEST(SceneNormalMap, ImageMapsGiveTheirTexelsNormals) {
  const auto dir = test::scratch_dir();
  // A constant map: every texel the same tilted normal, so the B-spline blend is that normal.
  const glm::dvec3 n = glm::normalize(glm::dvec3(0.3, -0.2, 1.0));
  std::vector<double> xyz;
  for (int i = 0; i < 4 * 3; ++i) xyz.insert(xyz.end(), {n.x, n.y, n.z});
  test::write_normal_png(dir / "tilt8.png", 4, 3, 8, xyz);
  test::write_normal_png(dir / "tilt16.png", 4, 3, 16, xyz);
  Image exr(4, 3);
  for (glm::vec3& p : exr.pixels) p = glm::vec3((n + 1.0) * 0.5);
  write_exr(dir / "tilt.exr", exr);
  for (const auto& [file, tolerance] :
       {std::pair{"tilt8.png", 5e-3}, std::pair{"tilt16.png", 3e-5}, std::pair{"tilt.exr", 1e-6}}) {
    SCOPED_TRACE(file);
    const LoadedScene s = load_scene_string(
        mapped_quad(std::string(R"({"type": "image", "file": ")") + file + R"("})"), dir);
    EXPECT_LT(glm::length(normal_at(s, 0.3, -0.7) - n), tolerance);
    EXPECT_TRUE(log_mentions(s, std::string("image normal map (4 x 3) from ") + file));
    // flip_green turns +t's component over; strength scales the tangential part.
    const LoadedScene f = load_scene_string(
        mapped_quad(
            std::string(R"({"type": "image", "flip_green": true, "strength": 2, "file": ")") +
            file + R"("})"),
        dir);
    const glm::dvec3 expected = glm::normalize(glm::dvec3(2 * n.x, -2 * n.y, n.z));
    EXPECT_LT(glm::length(normal_at(f, -0.5, 0.1) - expected), 2 * tolerance);
  }
  std::filesystem::remove_all(dir);
}

TEST(SceneNormalMap, MeshesTakeTheMapAtTheirTextureCoordinates) {
  const std::string json = R"({"materials": {"m": {"type": "mirror"}},
      "objects": [{"type": "mesh", "material": "m", "file": "torus.obj",
                   "normal_map": {"type": "fractal", "octaves": 3, "amplitude": 0.02}},
                  {"type": "mesh", "material": "m", "file": "torus.obj",
                   "transform": {"translate": [0, 0, -3]}}]})";
  const LoadedScene s = load_scene_string(json, scenes_dir());
  EXPECT_TRUE(log_mentions(s, "fractal normal map (3 octaves"));
  EXPECT_TRUE(log_mentions(s, "normals from file"));
  // The same point of the mapped and the plain torus: the plain one's ns is the tube's
  // normal, the mapped one's leans away from it.
  double spread = 0.0;
  for (int k = 0; k < 50; ++k) {
    const double a = 0.13 * k;
    const glm::dvec3 o(0.7 * std::cos(a), 0.7 * std::sin(a), 5.0);
    const auto mapped = s.world.scene().intersect(Ray{o, {0, 0, -1}});
    // From z = -2, below the mapped torus (|z| <= 0.25) and above the plain one (z <= -2.75).
    const auto plain = s.world.scene().intersect(Ray{o + glm::dvec3(0, 0, -7.0), {0, 0, -1}});
    ASSERT_TRUE(mapped && plain);
    ASSERT_EQ(mapped->object_id, 0u);
    ASSERT_EQ(plain->object_id, 1u);
    EXPECT_GT(glm::dot(mapped->ns, plain->ns), 0.5);
    spread = std::max(spread, glm::length(mapped->ns - plain->ns));
  }
  EXPECT_GT(spread, 0.05);
}

TEST(SceneNormalMap, BadImagesNameTheFileAndPixel) {
  const auto dir = test::scratch_dir();
  std::vector<double> inward;
  for (int i = 0; i < 9; ++i) inward.insert(inward.end(), {0.0, 0.0, i == 5 ? -0.5 : 1.0});
  test::write_normal_png(dir / "inward.png", 3, 3, 8, inward);
  test::write_test_png(dir / "grey.png", 2, 2, 1, 8, {10, 20, 30, 40});
  std::ofstream(dir / "broken.png", std::ios::binary) << "\x89PNG\r\n\x1a\nnot really";
  struct Case {
    const char* file;
    const char* message;
  };
  for (const Case& c :
       {Case{"inward.png", "'inward.png': pixel (2, 1): colour (0.502, 0.502, 0.251) decodes"},
        Case{"grey.png", "'grey.png': expected an RGB normal map, got a PNG with 1 channel"},
        Case{"broken.png", "broken.png: not a readable PNG image"}}) {
    try {
      load_scene_string(mapped_quad(std::string(R"({"type": "image", "file": ")") + c.file + "\"}"),
                        dir, "s.json");
      ADD_FAILURE() << c.file;
    } catch (const FileError& e) {
      EXPECT_EQ(e.file(), "s.json");
      EXPECT_EQ(e.where(), "/objects/0/normal_map/file");
      EXPECT_NE(e.message().find(c.message), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace speclink
