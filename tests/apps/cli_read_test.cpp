// `speclink info` and `normals` on files shaped like real ones from the wild: what the user sees
// (columns, warnings, errors) and that the commands work on them.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "speclink/io/cloud_io.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::string data(const std::string& rel) { return quoted(test::data_dir() / rel); }

// A LAS 1.2 point format 3 tile (the common airborne layout), 10 x 10 points on a tilted
// plane in UTM coordinates.
std::string las_tile() {
  std::string b(227, '\0');
  auto put = [&b](std::size_t at, auto v) { std::memcpy(b.data() + at, &v, sizeof v); };
  std::memcpy(b.data(), "LASF", 4);
  put(24, std::uint8_t{1});
  put(25, std::uint8_t{2});
  put(94, std::uint16_t{227});
  put(96, std::uint32_t{227});
  put(104, std::uint8_t{3});
  put(105, std::uint16_t{34});
  put(107, std::uint32_t{100});
  for (int a = 0; a < 3; ++a) put(131 + 8 * a, 0.01);
  put(155, 500000.0);
  put(163, 4100000.0);
  put(179, 500000.09), put(187, 500000.0), put(195, 4100000.09), put(203, 4100000.0);
  put(211, 0.18), put(219, 0.0);
  for (std::int32_t i = 0; i < 10; ++i) {
    for (std::int32_t j = 0; j < 10; ++j) {
      std::string r(34, '\0');
      auto set = [&r](std::size_t at, auto v) { std::memcpy(r.data() + at, &v, sizeof v); };
      set(0, i), set(4, j), set(8, i + j);
      set(12, std::uint16_t(100 + i));
      set(15, std::uint8_t{2});  // ground
      set(28, std::uint16_t{65535}), set(30, std::uint16_t{0}), set(32, std::uint16_t{30000});
      b += r;
    }
  }
  return b;
}

class CliRead : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = test::scratch_dir(); }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string file(const std::string& name, const std::string& contents) {
    std::ofstream(dir_ / name, std::ios::binary) << contents;
    return quoted(dir_ / name);
  }
  std::filesystem::path dir_;
};

TEST_F(CliRead, JsonErrorIsOneObject) {
  const std::string bad = quoted(test::test_data_dir() / "bad" / "pcd_ascii_short_line.pcd");
  const CliRun one = run("info --json " + bad);
  EXPECT_EQ(one.exit_code, 1);
  const auto j = nlohmann::json::parse(one.out);  // the whole output, stderr included
  ASSERT_TRUE(j.is_object()) << one.out;
  EXPECT_NE(j["file"].get<std::string>().find("pcd_ascii_short_line.pcd"), std::string::npos);
  EXPECT_EQ(j["where"], "line 13");
  EXPECT_NE(j["error"].get<std::string>().find("2 values, expected 3"), std::string::npos);

  const CliRun two = run("info --json " + data("pcl/bun0.pcd") + " " + bad);
  EXPECT_EQ(two.exit_code, 1);
  const auto a = nlohmann::json::parse(two.out);
  ASSERT_TRUE(a.is_array());
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0]["points"], 397);
  EXPECT_TRUE(a[1].contains("error"));
}

TEST_F(CliRead, TextColumnsAreSaid) {
  const std::string rgb = file("scan.xyz", "0.1 0.2 0.3 255 128 0\n0.4 0.5 0.6 12 0 7\n");
  const CliRun r = run("info " + rgb);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(contains(r.out,
                       "columns     4-6 red green blue (colour: integers 0-255, not unit "
                       "vectors)"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "red:uchar")) << r.out;
  EXPECT_FALSE(contains(r.out, "nx:")) << r.out;

  const CliRun named = run("info --columns x,y,z,nx,ny,nz " + rgb);
  ASSERT_EQ(named.exit_code, 0) << named.out;
  EXPECT_TRUE(contains(named.out, "nx:float")) << named.out;
  EXPECT_TRUE(contains(named.out, "1-6 x y z nx ny nz (as given)")) << named.out;

  const CliRun json = run("info --json " + rgb);
  EXPECT_EQ(nlohmann::json::parse(json.out)["columns"][1],
            "4-6 red green blue (colour: integers 0-255, not unit vectors)");

  for (const char* bad : {"x,y", "x,y,z,nx", "x,y,z,a,a"}) {
    const CliRun u = run(std::string("info --columns ") + bad + " " + rgb);
    EXPECT_EQ(u.exit_code, 2) << bad;
    EXPECT_TRUE(contains(u.out, "--columns: ")) << u.out;
  }
  const CliRun ply = run("info --columns x,y,z " + data("pcl/bun0.pcd"));
  EXPECT_EQ(ply.exit_code, 1);
  EXPECT_TRUE(contains(ply.out, "this is not a text cloud")) << ply.out;
}

TEST_F(CliRead, PtsAndLas) {
  const CliRun pts =
      run("info " + file("scan.pts", "2\n1 2 3 -1500 10 20 30\n1 2 4 -1400 11 21 31\n"));
  ASSERT_EQ(pts.exit_code, 0) << pts.out;
  EXPECT_TRUE(contains(pts.out, "format      pts text")) << pts.out;
  EXPECT_TRUE(contains(pts.out, "intensity:short")) << pts.out;

  const std::string las = file("tile.las", las_tile());
  const CliRun info = run("info " + las);
  ASSERT_EQ(info.exit_code, 0) << info.out;
  EXPECT_TRUE(contains(info.out, "format      las LAS 1.2, point format 3")) << info.out;
  EXPECT_TRUE(contains(info.out, "100 (all finite)")) << info.out;
  EXPECT_TRUE(contains(info.out, "(500000, 4.1e+06, 0) .. (500000, 4.1e+06, 0.18)")) << info.out;
  EXPECT_FALSE(contains(info.out, "warning")) << info.out;

  const auto out = dir_ / "tile-normals.ply";
  const CliRun normals = run("normals " + las + " -o " + quoted(out) + " --k 8");
  ASSERT_EQ(normals.exit_code, 0) << normals.out;
  const PointCloud result = read_cloud(out);
  ASSERT_EQ(result.size(), 100u);
  EXPECT_EQ(result.positions[11], glm::dvec3(500000.01, 4100000.01, 0.02));
  ASSERT_NE(result.find_channel("classification"), nullptr);
  EXPECT_EQ(result.find_channel("blue")->values[5], 30000);
  // The plane z = x + y (in units of 0.01): normal (-1, -1, 1) / sqrt 3, either side.
  EXPECT_NEAR(std::abs(result.normals[55].z), 1 / std::sqrt(3.0), 1e-4);

  const CliRun laz = run("info " + file("tile.laz", las_tile()));
  EXPECT_EQ(laz.exit_code, 1);
  EXPECT_TRUE(contains(laz.out,
                       "tile.laz: LAZ (compressed LAS) is not read; convert it to LAS "
                       "first, e.g. `pdal translate in.laz out.las`"))
      << laz.out;
}

TEST_F(CliRead, WarningsReachTheUser) {
  std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 100\nproperty float x\n"
      "property float y\nproperty float z\nbye\nend_header\n";
  for (int i = 0; i < 100; ++i)
    ply += std::to_string(1000000 + i % 10) + " " + std::to_string(i / 10) + " 0.5\n";
  const std::string far = file("far.ply", ply);
  const CliRun info = run("info " + far);
  ASSERT_EQ(info.exit_code, 0) << info.out;
  EXPECT_TRUE(contains(info.out, "warning     " + (dir_ / "far.ply").string() +
                                     ": line 7: unknown header keyword 'bye', line skipped"))
      << info.out;
  EXPECT_TRUE(contains(info.out, "quantized to steps of 0.0625")) << info.out;

  const CliRun normals =
      run("normals " + far + " -o " + quoted(dir_ / "far-normals.ply") + " --k 8");
  ASSERT_EQ(normals.exit_code, 0) << normals.out;
  EXPECT_TRUE(contains(normals.out, "warning: " + (dir_ / "far.ply").string() + ": line 7"))
      << normals.out;
}

// The input's own normals and curvature do not reach the output without a word.
TEST_F(CliRead, NormalsSaysWhatOfTheInputItReplaces) {
  const auto out = dir_ / "bun0-normals.ply";
  const CliRun r = run("normals " + data("pcl/bun0.pcd") + " -o " + quoted(out) + " --k 8");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(contains(r.out,
                       "bun0.pcd's own normals, curvature replaced by the estimates (not "
                       "in " +
                           out.string() + ")"))
      << r.out;
  const CliRun plain =
      run("normals " + data("pcl/bunny.pcd") + " -o " + quoted(dir_ / "b.ply") + " --k 8");
  ASSERT_EQ(plain.exit_code, 0) << plain.out;
  EXPECT_FALSE(contains(plain.out, "replaced")) << plain.out;
}

TEST_F(CliRead, StrictSaysItExemptsOrganizedFrames) {
  const CliRun help = run("info --help");
  EXPECT_TRUE(contains(squeezed(help.out), "organized PCD frames are exempt")) << help.out;
  const CliRun r = run("info --strict " + data("pcl/table_scene_mug_stereo_textured.pcd"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(contains(r.out,
                       "strict      the 97,920 non-finite points are empty cells of the "
                       "grid, not rejected"))
      << r.out;
}

}  // namespace
}  // namespace speclink
