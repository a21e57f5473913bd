// The Stanford bunny .conf: ten raw scans merged into one frame, checked against the zipper
// reconstruction (every scan should lie within about 1 mm, median, of that surface).
#include "speclink/io/conf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "speclink/core/error.h"
#include "speclink/core/parallel.h"

#include "speclink/cloud/reference_surface.h"
#include "speclink/io/ply.h"
#include "test_paths.h"

namespace speclink {
namespace {

double median(std::vector<double> d) {
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

class BunnyConf : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto dir = test::data_dir() / "stanford-bunny";
    std::vector<glm::uvec3> triangles;
    PointCloud mesh = read_ply(dir / "reconstruction" / "bun_zipper.ply", {}, nullptr, &triangles);
    surface_ = new ReferenceSurface(std::move(mesh.positions), std::move(triangles), 0.005);
    merged_ = new PointCloud(read_cloud(dir / "scans" / "bun.conf", {}, &info_));
  }
  static void TearDownTestSuite() {
    delete surface_;
    delete merged_;
  }
  static inline ReferenceSurface* surface_ = nullptr;
  static inline PointCloud* merged_ = nullptr;
  static inline SourceInfo info_;
};

TEST_F(BunnyConf, MergesTenScansWithProvenance) {
  ASSERT_EQ(merged_->scans.size(), 10u);
  EXPECT_EQ(info_.scans_merged.size(), 10u);
  EXPECT_EQ(merged_->scan_of_point.size(), merged_->size());
  std::size_t total = 0;
  for (const Scan& s : merged_->scans) total += s.point_count;
  EXPECT_EQ(total, merged_->size());
  EXPECT_GT(merged_->size(), 350000u);
  EXPECT_NE(merged_->scans[0].source.find("bun000.ply"), std::string::npos);
  EXPECT_EQ(merged_->scan_index(0), 0u);
  EXPECT_EQ(merged_->scan_index(merged_->size() - 1), 9u);
  EXPECT_TRUE(merged_->grid.empty());
}

// Every scan, transformed by its bmesh entry, lies on the reconstruction.
TEST_F(BunnyConf, EveryScanLiesOnTheReconstruction) {
  std::size_t start = 0;
  for (std::size_t s = 0; s < merged_->scans.size(); ++s) {
    const std::size_t n = merged_->scans[s].point_count;
    std::vector<double> d;
    for (std::size_t i = start; i < start + n; i += 7)
      d.push_back(surface_->distance(merged_->positions[i]));
    start += n;
    const double med = median(d);
    EXPECT_LT(med, 0.0012) << merged_->scans[s].source << ": median distance " << med * 1e3
                           << " mm";
    RecordProperty("median_mm_" + std::to_string(s), std::to_string(med * 1e3));
  }
}

// The check can fail: the file's quaternion taken as is (not conjugated) puts the scans far
// off the surface.
TEST_F(BunnyConf, InverseConventionIsDetectablyWrong) {
  const auto conf = parse_conf(test::data_dir() / "stanford-bunny" / "scans" / "bun.conf");
  const PointCloud raw = read_ply(conf.scans[1].file);  // bun045: a 35 degree rotation
  const glm::dmat3 r = glm::mat3_cast(conf.scans[1].pose.rotation);
  std::vector<double> right, wrong;
  for (std::size_t i = 0; i < raw.size(); i += 11) {
    right.push_back(surface_->distance(r * raw.positions[i] + conf.scans[1].pose.translation));
    wrong.push_back(
        surface_->distance(glm::transpose(r) * raw.positions[i] + conf.scans[1].pose.translation));
  }
  EXPECT_LT(median(right), 0.0012);
  EXPECT_GT(median(wrong), 0.004);
}

// Sensors follow their scans: bun000 looks along -z; bun090 is turned 90 degrees about y.
TEST_F(BunnyConf, SensorDirectionsAreTransformed) {
  EXPECT_EQ(merged_->scans[0].sensor.kind, Sensor::Kind::kDirection);
  EXPECT_NEAR(merged_->scans[0].sensor.direction.z, 1.0, 1e-12);
  const glm::dvec3 d90 = merged_->scans[2].sensor.direction;
  EXPECT_NEAR(std::abs(d90.x), 1.0, 2e-3);
  EXPECT_NEAR(d90.z, 0.0, 5e-3);
}

// The Stanford dragon's and Happy Buddha's .conf files: a camera line, then a mesh line naming
// a Cyberware cylindrical scan that is not distributed, then the bmesh scans. The mesh entry is
// a warning, the camera is read and listed, and the scans are merged as usual.
TEST(Conf, DragonShapedConfWithCameraAndMeshLines) {
  const auto dir = test::scratch_dir();
  const char* scan =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  std::ofstream(dir / "dragonStandRight_0.ply") << scan;
  std::ofstream(dir / "dragonStandRight_24.ply") << scan;
  std::ofstream(dir / "dragonStandRight.conf")
      << "camera 0.00890652 0.105103 0.787384  -0.00158218 0.0148519 -0.00342245 0.999883\n"
         "mesh dragonStandRight_cybcyl 0 0 0 0 0 0 1\n"
         "bmesh dragonStandRight_0.ply 0 0 0 0 0 0 1\n"
         "bmesh dragonStandRight_24.ply 0.5 0 0 0 0.70710678 0 0.70710678\n";
  SourceInfo info;
  const PointCloud c = read_cloud(dir / "dragonStandRight.conf", {}, &info);
  ASSERT_EQ(c.scans.size(), 2u);
  ASSERT_EQ(c.size(), 6u);
  // The second scan is turned by -90 degrees about y (the conjugate of the file's quaternion)
  // and moved by 0.5 in x: (1, 0, 0) -> (0.5, 0, 1).
  EXPECT_NEAR(c.positions[4].x, 0.5, 1e-7);
  EXPECT_NEAR(c.positions[4].z, 1.0, 1e-7);
  ASSERT_EQ(info.warnings.size(), 1u);
  EXPECT_NE(info.warnings[0].find("dragonStandRight.conf: line 2: mesh 'dragonStandRight_cybcyl' "
                                  "not merged"),
            std::string::npos)
      << info.warnings[0];
  EXPECT_NE(info.warnings[0].find("no file of that name is here"), std::string::npos);
  ASSERT_EQ(info.other_elements.size(), 2u);
  EXPECT_NE(info.other_elements[0].find("camera"), std::string::npos);
  EXPECT_NE(info.other_elements[1].find("mesh dragonStandRight_cybcyl (line 2, not merged)"),
            std::string::npos);

  const ConfFile conf = parse_conf(dir / "dragonStandRight.conf");
  ASSERT_TRUE(conf.camera.has_value());
  EXPECT_NEAR(conf.camera->translation.z, 0.787384, 1e-12);
  ASSERT_EQ(conf.meshes.size(), 1u);
  EXPECT_EQ(conf.meshes[0].line, 2u);
  std::filesystem::remove_all(dir);
}

// The scans are read in parallel; warnings come in the .conf's order and, of several broken
// scans, the first listed is the one reported, for any thread count.
TEST(Conf, ParallelReadKeepsTheFileOrder) {
  const auto dir = test::scratch_dir();
  auto scan = [](int i) {  // three points, a header line the reader skips with a warning
    return "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
           "property float z\nbye " +
           std::to_string(i) + "\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  };
  std::ofstream good(dir / "good.conf"), bad(dir / "bad.conf");
  for (int i = 0; i < 8; ++i) {
    std::ofstream(dir / ("s" + std::to_string(i) + ".ply")) << scan(i);
    good << "bmesh s" << i << ".ply 0 0 0 0 0 0 1\n";
  }
  std::ofstream(dir / "broken3.ply") << "ply\nformat ascii 1.0\nelement vertex 2\n";
  std::ofstream(dir / "broken6.ply") << "ply\nformat ascii 1.0\nelement vertex x\n";
  for (const char* f : {"s0", "s1", "s2", "broken3", "s4", "s5", "broken6", "s7"})
    bad << "bmesh " << f << ".ply 0 0 0 0 0 0 1\n";
  good.close();
  bad.close();
  for (const int threads : {1, 2, 4}) {
    ThreadLimit limit(threads);
    SourceInfo info;
    const PointCloud c = read_cloud(dir / "good.conf", {}, &info);
    ASSERT_EQ(c.size(), 24u);
    ASSERT_EQ(info.warnings.size(), 8u);
    for (int i = 0; i < 8; ++i)
      EXPECT_NE(info.warnings[i].find("s" + std::to_string(i) + ".ply"), std::string::npos)
          << threads << " threads: " << info.warnings[i];
    try {
      read_cloud(dir / "bad.conf");
      ADD_FAILURE() << "bad.conf was read";
    } catch (const FileError& e) {
      EXPECT_NE(std::string(e.what()).find("broken3.ply"), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove_all(dir);
}

// What the format does not allow still fails, at its line.
TEST(Conf, MalformedCameraAndMeshLinesFail) {
  const std::filesystem::path folder = "/nonexistent";
  auto fails = [&](const std::string& text, const std::string& where, const std::string& what) {
    try {
      parse_conf_text(text, "t.conf", folder);
      ADD_FAILURE() << text << " was accepted";
    } catch (const FileError& e) {
      EXPECT_EQ(e.where(), where) << e.what();
      EXPECT_NE(e.message().find(what), std::string::npos) << e.what();
    }
  };
  fails("camera 0 0 0 0 0 1\nbmesh a.ply 0 0 0 0 0 0 1\n", "line 1", "camera has 6 values");
  fails("camera 0 0 0 0 0 0 1\ncamera 0 0 0 0 0 0 1\nbmesh a.ply 0 0 0 0 0 0 1\n", "line 2",
        "second camera line");
  fails("mesh a 0 0 0 0 0 0\n", "line 1", "expected NAME tx ty tz qx qy qz qw");
  fails("mesh a 0 0 0 0 0 0 3\nbmesh a.ply 0 0 0 0 0 0 1\n", "line 1", "quaternion has length");
  fails("camera 0 0 0 0 0 0 1\nmesh a 0 0 0 0 0 0 1\n", "line 2", "no bmesh entries");
}

}  // namespace
}  // namespace speclink
