// Scene cloud objects read from text files and files with reader warnings: x y z r g b colour is
// never taken for normals ("source": "auto" estimates them), "columns" names a text file's
// columns, and the reader's warnings reach the scene's log.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "speclink/core/error.h"
#include "speclink/scene/scene_file.h"
#include "test_paths.h"

namespace speclink {
namespace {

bool log_mentions(const LoadedScene& s, const std::string& text) {
  for (const std::string& line : s.log)
    if (line.find(text) != std::string::npos) return true;
  return false;
}

std::string cloud_scene(const std::string& file, const std::string& extra = "") {
  return R"({"materials": {"m": {"type": "mirror"}},
             "objects": [{"type": "cloud", "material": "m", "file": ")" +
         file + "\"" + extra + "}]}";
}

// 600 points of a unit sphere (a Fibonacci spiral), as x y z r g b text.
void write_rgb_sphere(const std::filesystem::path& path) {
  std::ofstream out(path);
  const int n = 600;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n, r = std::sqrt(1.0 - z * z);
    const double phi = i * 2.39996322972865332;
    out << r * std::cos(phi) << " " << r * std::sin(phi) << " " << z << " " << (i * 7) % 256 << " "
        << (i * 13) % 256 << " " << (i * 31) % 256 << "\n";
  }
}

TEST(SceneTextCloud, ColourColumnsAreNotNormals) {
  const auto dir = test::scratch_dir();
  write_rgb_sphere(dir / "ball.xyz");
  const LoadedScene s = load_scene_string(cloud_scene("ball.xyz"), dir);
  EXPECT_TRUE(log_mentions(s, "normals estimated")) << s.log[0];
  EXPECT_FALSE(log_mentions(s, "normals from file")) << s.log[0];

  // Named explicitly, the colour skipped.
  const LoadedScene named = load_scene_string(
      cloud_scene("ball.xyz", R"(, "columns": ["x", "y", "z", "_", "_", "_"])"), dir);
  EXPECT_TRUE(log_mentions(named, "normals estimated")) << named.log[0];
  std::filesystem::remove_all(dir);
}

TEST(SceneTextCloud, ColumnsAreChecked) {
  const auto dir = test::scratch_dir();
  write_rgb_sphere(dir / "ball.xyz");
  const std::pair<std::string, std::string> cases[] = {
      {R"(, "columns": ["x", "y"])", "expected column names: expected the column z once"},
      {R"(, "columns": "x,y,z")", "expected an array"},
      {R"(, "columns": ["x", "y", "z", "nx", "_", "_"])", "nx, ny and nz go together"},
  };
  for (const auto& [extra, message] : cases) {
    try {
      load_scene_string(cloud_scene("ball.xyz", extra), dir);
      ADD_FAILURE() << extra << " was accepted";
    } catch (const FileError& e) {
      EXPECT_EQ(e.where(), "/objects/0/columns") << e.what();
      EXPECT_NE(e.message().find(message), std::string::npos) << e.what();
    }
  }
  // Given for a file that is not text: the reader's error, at the object's file.
  std::ofstream(dir / "ball.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                     "property float y\nproperty float z\nend_header\n"
                                     "0 0 0\n1 0 0\n0 1 0\n";
  try {
    load_scene_string(cloud_scene("ball.ply", R"(, "columns": ["x", "y", "z"])"), dir);
    ADD_FAILURE() << "columns for a PLY file were accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("this is not a text cloud"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(SceneTextCloud, ReaderWarningsReachTheLog) {
  const auto dir = test::scratch_dir();
  {
    std::ofstream out(dir / "ball.ply");
    out << "ply\nformat ascii 1.0\nelement vertex 600\nproperty float x\nproperty float y\n"
           "property float z\nbye\nend_header\n";
    for (int i = 0; i < 600; ++i) {
      const double z = 1.0 - 2.0 * (i + 0.5) / 600, r = std::sqrt(1.0 - z * z);
      out << r * std::cos(i * 2.39996) << " " << r * std::sin(i * 2.39996) << " " << z << "\n";
    }
  }
  const LoadedScene s = load_scene_string(cloud_scene("ball.ply"), dir);
  EXPECT_TRUE(log_mentions(s, "; warning: " + (dir / "ball.ply").string() +
                                  ": line 7: unknown header keyword 'bye', line skipped"))
      << s.log[0];
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace speclink
