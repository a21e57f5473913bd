// `speclink normals` round trip on real scans: what it writes, in what order, oriented how.
#include <sys/stat.h>

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <glm/geometric.hpp>

#include "cli_run.h"
#include "cloud/wild_clouds.h"
#include "speclink/cloud/reference_surface.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

TEST(CliNormals, StanfordScanRoundTripOrientedTowardsScanner) {
  const auto in = test::data_dir() / "stanford-bunny" / "scans" / "bun000.ply";
  const auto out = test::scratch_dir() / "bun000-normals.ply";
  const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) + " --k 16");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("40,256 points"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("orient auto: sensor (every scan has one; "), std::string::npos) << r.out;

  const PointCloud input = read_cloud(in), result = read_cloud(out);
  ASSERT_EQ(result.size(), input.size());
  ASSERT_TRUE(result.has_normals());
  for (const char* name : {"curvature", "k1", "k2", "valid", "status"})
    ASSERT_NE(result.find_channel(name), nullptr) << name;
  const Channel& valid = *result.find_channel("valid");
  const Channel& status = *result.find_channel("status");
  std::size_t towards = 0, ok = 0;
  for (std::size_t i = 0; i < result.size(); ++i) {
    ASSERT_EQ(result.positions[i], input.positions[i]) << i;  // input order, exact
    // What an estimate lacks is NaN: the normal without one, curvatures unless status 0.
    ASSERT_EQ(std::isfinite(result.find_channel("k1")->values[i]), status.values[i] == 0) << i;
    ASSERT_EQ(std::isfinite(result.normals[i].x), valid.values[i] == 1) << i;
    if (!valid.values[i]) continue;
    ++ok;
    const glm::vec3 n = result.normals[i];
    ASSERT_NEAR(std::sqrt(n.x * n.x + n.y * n.y + n.z * n.z), 1.0f, 1e-5f);
    towards += n.z >= 0;  // the Cyberware scanner looks along -z from +z
  }
  EXPECT_GT(ok, input.size() * 99 / 100);
  EXPECT_EQ(towards, ok);
}

TEST(CliNormals, OrganizedKinectFrameDropsNanAndOrientsToSensor) {
  const auto in = test::data_dir() / "pcl" / "table_scene_mug_stereo_textured.pcd";
  const auto out = test::scratch_dir() / "table.ply";
  const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) + " --k 16 --method pca");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("97,920 non-finite dropped"), std::string::npos) << r.out;
  const PointCloud result = read_cloud(out);
  EXPECT_EQ(result.size(), 640u * 480u - 97920u);
  // Sensor at the origin: every valid normal faces it.
  const Channel& valid = *result.find_channel("valid");
  std::size_t facing = 0, ok = 0;
  for (std::size_t i = 0; i < result.size(); ++i) {
    if (!valid.values[i]) continue;
    ++ok;
    facing += glm::dot(glm::dvec3(result.normals[i]), -result.positions[i]) >= 0;
  }
  EXPECT_EQ(facing, ok);
}

// Share of valid normals facing away from the cloud's centroid.
double outward_share(const PointCloud& c) {
  glm::dvec3 centre(0.0);
  for (const glm::dvec3& p : c.positions) centre += p;
  centre /= double(c.size());
  const Channel& valid = *c.find_channel("valid");
  std::size_t out = 0, ok = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!valid.values[i]) continue;
    ++ok;
    out += glm::dot(glm::dvec3(c.normals[i]), c.positions[i] - centre) > 0;
  }
  return ok ? double(out) / double(ok) : 0.0;
}

// PCL's bun0.pcd (the whole bunny, merged and resampled) carries PCL's default VIEWPOINT
// 0 0 0 1 0 0 0, below the bunny: taken for a sensor it turned 391 of the 397 normals inward.
// It is no sensor, and bun0.pcd is no camera's view from the origin (points on both sides of it:
// the bunny is in its own coordinates), so the default orientation is outward.
TEST(CliNormals, DefaultViewpointOfAMergedCloudIsNotASensor) {
  const auto in = test::data_dir() / "pcl" / "bun0.pcd";
  const auto out = test::scratch_dir() / "bun0-normals.ply";
  const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) + " --force");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("orient auto: outward (not a camera's view from the origin: 50 points "
                       "behind it; "),
            std::string::npos)
      << r.out;
  // Outward judged by the reconstruction the bunny was sampled from: the share of normals on the
  // side of its interpolated vertex normal (0.99 with the defaults; inverted normals would give
  // about 0.01). The direction from the centroid is no judge of outward here: the
  // reconstruction's own normals point away from the centroid at only 79 % of these points (the
  // concave parts, under the ears), the defaults' at 88 %, smoother normals at up to 99.7 %; it
  // only tells the sensor's mistake (1.5 %) apart.
  const PointCloud estimated = read_cloud(out);
  EXPECT_GT(outward_share(estimated), 0.5);
  std::vector<glm::uvec3> triangles;
  PointCloud mesh =
      read_ply(test::data_dir() / "stanford-bunny" / "reconstruction" / "bun_zipper.ply", {},
               nullptr, &triangles);
  const ReferenceSurface zipper(std::move(mesh.positions), std::move(triangles), 0.005);
  std::size_t near = 0, agree = 0;
  for (std::size_t i = 0; i < estimated.size(); ++i) {
    const auto c = zipper.closest(estimated.positions[i]);
    if (!c) continue;
    ++near;
    agree += glm::dot(glm::dvec3(estimated.normals[i]), c->normal) > 0.0;
  }
  EXPECT_GT(near, 390u);
  EXPECT_GE(double(agree) / double(near), 0.97);
  // Asking for the sensor of a cloud without one is an error naming the file.
  const CliRun sensor =
      run("normals " + quoted(in) + " -o " + quoted(out) + " --force --orient sensor");
  EXPECT_EQ(sensor.exit_code, 2);
  EXPECT_NE(sensor.out.find("bun0.pcd has no sensor pose"), std::string::npos) << sensor.out;
}

// The default (k auto) says where it found a depth camera's quantized depth; a fixed k says
// nothing of it.
TEST(CliNormals, DefaultSaysWhereItFoundDepthLevels) {
  const auto in = test::data_dir() / "pcl" / "table_scene_mug_stereo_textured.pcd";
  const auto out = test::scratch_dir() / "table.ply";
  const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("; depth levels at "), std::string::npos) << r.out;
  const CliRun fixed = run("normals " + quoted(in) + " -o " + quoted(out) + " --k 16 --force");
  ASSERT_EQ(fixed.exit_code, 0) << fixed.out;
  EXPECT_EQ(fixed.out.find("depth levels"), std::string::npos) << fixed.out;
}

// A camera-frame cloud without a sensor (a depth frame as a driver writes it): the default
// orientation says it took it for a view from the origin and faces the camera.
TEST(CliNormals, CameraFrameCloudFacesTheCamera) {
  const auto dir = test::scratch_dir();
  write_ply(dir / "frame.ply", test::depth_frame(160, 120, 2));
  const CliRun r = run("normals " + quoted(dir / "frame.ply") + " -o " +
                       quoted(dir / "frame-n.ply") + " --force");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("orient auto: viewpoint (a camera's view from the origin, "),
            std::string::npos)
      << r.out;
  const PointCloud out = read_cloud(dir / "frame-n.ply");
  const Channel& valid = *out.find_channel("valid");
  std::size_t facing = 0, ok = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (!valid.values[i]) continue;
    ++ok;
    facing += glm::dot(glm::dvec3(out.normals[i]), -out.positions[i]) > 0.0;
  }
  EXPECT_GT(ok, out.size() * 99 / 100);
  EXPECT_EQ(facing, ok);
}

// --orient outward reaches the library's kOutward (tested there, cloud/orientation.h): on two
// spheres, unoriented normals face out about half the time, outward ones all of them.
TEST(CliNormals, OrientOutwardFacesEachPieceOut) {
  const auto dir = test::scratch_dir();
  PointCloud two = sample_surface(Surface::sphere(1.0), 4000, 0.0, Density::kUniform, 3);
  const std::size_t n = two.size();
  for (std::size_t i = 0; i < n; ++i)
    two.positions.push_back(two.positions[i] + glm::dvec3(5, 0, 0));
  const auto in = dir / "two-spheres.ply";
  const auto out = dir / "two-spheres-normals.ply";
  write_ply(in, two);
  const CliRun none = run("normals " + quoted(in) + " -o " + quoted(out) +
                          " --force --k 16 "
                          "--orient none");
  ASSERT_EQ(none.exit_code, 0) << none.out;
  const double unoriented = outward_share(read_cloud(out));
  EXPECT_GT(unoriented, 0.3);
  EXPECT_LT(unoriented, 0.7);
  const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) +
                       " --force --k 16 "
                       "--orient outward");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("orient outward"), std::string::npos) << r.out;
  const PointCloud result = read_cloud(out);
  const Channel& valid = *result.find_channel("valid");
  std::size_t facing = 0, ok = 0;
  for (std::size_t i = 0; i < result.size(); ++i) {
    if (!valid.values[i]) continue;
    ++ok;
    const glm::dvec3 centre = i < n ? glm::dvec3(0.0) : glm::dvec3(5, 0, 0);
    facing += glm::dot(glm::dvec3(result.normals[i]), result.positions[i] - centre) > 0;
  }
  EXPECT_GT(ok, result.size() * 99 / 100);
  EXPECT_EQ(facing, ok);
  const CliRun bad = run("normals " + quoted(in) + " -o " + quoted(out) + " --orient inward");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.out.find("expected auto, sensor, viewpoint, mst, outward or none"),
            std::string::npos)
      << bad.out;
}

// Every point written 5 times: with k 16 the copies count as one neighbour, so the output is the
// output of the cloud without repeats, and rows without an estimate would be NaN, not zeros.
TEST(CliNormals, RepeatedPointsCountAsOneNeighbour) {
  const auto dir = test::scratch_dir();
  const PointCloud once = sample_surface(Surface::torus(), 3000, 0.001, Density::kUniform, 4);
  PointCloud five;
  for (int r = 0; r < 5; ++r)
    five.positions.insert(five.positions.end(), once.positions.begin(), once.positions.end());
  five.position_type = once.position_type;
  // Plus a point written twice far away: nothing else within the radius.
  five.positions.push_back({50, 50, 50});
  five.positions.push_back({50, 50, 50});
  write_ply(dir / "once.ply", once);
  write_ply(dir / "five.ply", five);
  for (const char* name : {"once", "five"}) {
    const CliRun r = run("normals " + quoted(dir / (std::string(name) + ".ply")) + " -o " +
                         quoted(dir / (std::string(name) + "-n.ply")) +
                         " --force --k 16 --radius 1 --orient none");
    ASSERT_EQ(r.exit_code, 0) << r.out;
    if (std::string(name) == "five") {
      EXPECT_NE(r.out.find("12,001 points repeat a position (5 at "), std::string::npos) << r.out;
    }
  }
  const PointCloud a = read_cloud(dir / "once-n.ply"), b = read_cloud(dir / "five-n.ply");
  ASSERT_EQ(b.size(), five.size());
  const Channel& status = *b.find_channel("status");
  for (std::size_t i = 0; i + 2 < b.size(); ++i) {
    const std::size_t j = i % once.size();
    ASSERT_EQ(b.normals[i], a.normals[j]) << i;
    ASSERT_EQ(b.find_channel("k1")->values[i], a.find_channel("k1")->values[j]) << i;
    ASSERT_EQ(status.values[i], 0) << i;
  }
  for (std::size_t i = b.size() - 2; i < b.size(); ++i) {
    EXPECT_EQ(status.values[i], 2);  // coincident: two copies, nothing else within the radius
    EXPECT_TRUE(std::isnan(b.normals[i].x));
    EXPECT_TRUE(std::isnan(b.find_channel("curvature")->values[i]));
    EXPECT_TRUE(std::isnan(b.find_channel("k2")->values[i]));
  }
}

TEST(CliNormals, RefusesToOverwriteAndRejectsBadOptions) {
  const auto dir = test::scratch_dir();
  const auto in = test::data_dir() / "pcl" / "bun0.pcd";
  const auto out = dir / "o.ply";
  ASSERT_EQ(run("normals " + quoted(in) + " -o " + quoted(out)).exit_code, 0);
  const auto size = std::filesystem::file_size(out);
  const CliRun again = run("normals " + quoted(in) + " -o " + quoted(out) + " --k 8");
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.out.find("--force"), std::string::npos) << again.out;
  EXPECT_EQ(std::filesystem::file_size(out), size);
  EXPECT_EQ(run("normals " + quoted(in) + " -o " + quoted(in) + " --force").exit_code, 2);
  // A .ply input named as the output is refused as the input, not for its extension.
  const auto ply = dir / "in.ply";
  std::filesystem::copy_file(out, ply);
  const CliRun self = run("normals " + quoted(ply) + " -o " + quoted(ply) + " --force");
  EXPECT_EQ(self.exit_code, 2);
  EXPECT_NE(self.out.find("is the input file"), std::string::npos) << self.out;
  EXPECT_EQ(std::filesystem::file_size(ply), size);
  EXPECT_EQ(run("normals " + quoted(in) + " -o " + quoted(out) + " --k 2").exit_code, 2);
  EXPECT_EQ(run("normals " + quoted(in) + " -o " + quoted(out) + " --method magic").exit_code, 2);
  EXPECT_EQ(run("normals " + quoted(in) + " -o " + quoted(out) + " --orient up").exit_code, 2);
  EXPECT_EQ(run("normals " + quoted(in)).exit_code, 2);
  // Options whose value would be taken otherwise than meant: each a usage error saying why.
  for (const auto& [extra, message] : std::vector<std::pair<std::string, std::string>>{
           {" -o " + quoted(dir / "n.pcd"), "does not end in .ply (normals writes PLY)"},
           {" -o " + quoted(out) + " --force --radius 0", "expected a distance > 0"},
           {" -o " + quoted(out) + " --force --orient viewpoint", "needs --viewpoint x,y,z"},
           {" -o " + quoted(out) + " --force --orient mst --viewpoint 0,0,1",
            "--viewpoint goes with --orient viewpoint"}}) {
    SCOPED_TRACE(extra);
    const CliRun r = run("normals " + quoted(in) + extra);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.out.find(message), std::string::npos) << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "n.pcd"));
  // A pipe (or a device) is not overwritten, even with --force.
  const auto fifo = dir / "pipe.ply";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const CliRun to_fifo = run("normals " + quoted(in) + " -o " + quoted(fifo) + " --force");
  EXPECT_EQ(to_fifo.exit_code, 1);
  EXPECT_NE(to_fifo.out.find("is not a regular file"), std::string::npos) << to_fifo.out;
  EXPECT_TRUE(std::filesystem::is_fifo(fifo));
  EXPECT_EQ(std::filesystem::file_size(out), size);
  const CliRun missing =
      run("normals " + quoted(dir / "nope.ply") + " -o " + quoted(dir / "x.ply"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.out.find("nope.ply: no such file"), std::string::npos) << missing.out;
}

TEST(CliNormals, FillHolesAppendsFlaggedPointsWhereTheScanHasNone) {
  // A unit sphere without its top cap (z > 0.6), as ascii PLY with an extra property.
  const PointCloud sphere = sample_surface(Surface::sphere(1.0), 8000, 0.0, Density::kUniform, 3);
  PointCloud cut;
  Channel tag{"intensity", ScalarType::kFloat32, {}};
  for (const glm::dvec3& p : sphere.positions) {
    if (p.z > 0.6) continue;
    cut.positions.push_back(p);
    tag.values.push_back(7.0);
  }
  cut.channels.push_back(tag);
  const auto in = test::scratch_dir() / "cut-sphere.ply";
  const auto out = test::scratch_dir() / "cut-sphere-filled.ply";
  std::filesystem::remove(out);
  write_ply(in, cut, PlyEncoding::kAscii);
  const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) + " --k 16 --fill-holes");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find(" points filling holes (Poisson depth "), std::string::npos) << r.out;
  const PointCloud result = read_cloud(out);
  ASSERT_GT(result.size(), cut.size() + 500);
  const Channel* filled = result.find_channel("filled");
  const Channel* intensity = result.find_channel("intensity");
  ASSERT_NE(filled, nullptr);
  ASSERT_NE(intensity, nullptr);
  for (std::size_t i = 0; i < result.size(); ++i) {
    const bool added = i >= cut.size();
    ASSERT_EQ(filled->values[i], added ? 1.0 : 0.0) << i;
    ASSERT_EQ(intensity->values[i], added ? 0.0 : 7.0) << i;
    if (!added) {
      ASSERT_NEAR(result.positions[i].z, cut.positions[i].z, 1e-6) << i;
      continue;
    }
    // In the cap, facing out like the rest (MST orientation, outward on balance here).
    ASSERT_GT(result.positions[i].z, 0.5) << i;
    ASSERT_GT(
        std::abs(glm::dot(glm::dvec3(result.normals[i]), glm::normalize(result.positions[i]))), 0.8)
        << i;
  }
  // Hole filling needs an orientation.
  EXPECT_EQ(
      run("normals " + quoted(in) + " -o " + quoted(out) + " --force --orient none --fill-holes")
          .exit_code,
      2);
}

TEST(CliNormals, ViewpointOptionOrientsTowardsThePoint) {
  const auto in = test::data_dir() / "pcl" / "bun0.pcd";
  const auto out = test::scratch_dir() / "v.ply";
  ASSERT_EQ(run("normals " + quoted(in) + " -o " + quoted(out) + " --viewpoint 0,0,-5").exit_code,
            0);
  const PointCloud result = read_cloud(out);
  const Channel& valid = *result.find_channel("valid");
  for (std::size_t i = 0; i < result.size(); ++i) {
    if (!valid.values[i]) continue;
    EXPECT_GE(glm::dot(glm::dvec3(result.normals[i]), glm::dvec3(0, 0, -5) - result.positions[i]),
              0.0);
  }
}

TEST(CliNormals, OutputThatIsADirectoryIsRefusedBeforeTheWork) {
  const auto dir = test::scratch_dir();
  const auto out = dir / "existing_dir.ply";
  std::filesystem::create_directories(out);
  const CliRun r = run("normals " + quoted(test::data_dir() / "pcl" / "bun0.pcd") + " -o " +
                       quoted(out) + " --force");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find(out.string() + " is a directory"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find(" points ("), std::string::npos) << r.out;  // nothing was computed
  const CliRun no_dir = run("normals " + quoted(test::data_dir() / "pcl" / "bun0.pcd") + " -o " +
                            quoted(dir / "nope" / "o.ply"));
  EXPECT_EQ(no_dir.exit_code, 1);
  EXPECT_NE(no_dir.out.find("does not exist"), std::string::npos) << no_dir.out;
}

TEST(CliNormals, IntegerOptionsAreStrict) {
  const auto in = test::data_dir() / "pcl" / "bun0.pcd";
  const auto out = test::scratch_dir() / "o.ply";
  for (const char* args : {"--threads abc", "--threads 99999999999", "--threads -1",
                           "--threads 2.5", "--k 16x", "--k 1e2"}) {
    SCOPED_TRACE(args);
    const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) + " " + args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.out.find("is not an integer in ["), std::string::npos) << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(out));
}

// The help's promise: results do not depend on --threads, hole filling included.
TEST(CliNormals, FillHolesDoesNotDependOnThreads) {
  const auto dir = test::scratch_dir();
  const PointCloud sphere = sample_surface(Surface::sphere(1.0), 20000, 0.0, Density::kUniform, 5);
  PointCloud cut;
  for (const glm::dvec3& p : sphere.positions)
    if (p.z < 0.5 && std::abs(p.x) < 0.8) cut.positions.push_back(p);
  const auto in = dir / "cut.ply";
  write_ply(in, cut);
  std::string bytes[2];
  for (int t = 1; t <= 2; ++t) {
    const auto out = dir / ("filled-" + std::to_string(t) + ".ply");
    const CliRun r = run("normals " + quoted(in) + " -o " + quoted(out) +
                         " --k 16 --fill-holes --threads " + std::to_string(t));
    ASSERT_EQ(r.exit_code, 0) << r.out;
    std::ifstream f(out, std::ios::binary);
    bytes[t - 1].assign(std::istreambuf_iterator<char>(f), {});
  }
  EXPECT_GT(read_cloud(dir / "filled-1.ply").size(), cut.size());
  EXPECT_TRUE(bytes[0] == bytes[1]) << "outputs differ between --threads 1 and 2";
}

}  // namespace
}  // namespace speclink
