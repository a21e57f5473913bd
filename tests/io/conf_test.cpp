// The Stanford bunny .conf: ten raw scans merged into one frame, checked against the zipper
// reconstruction (every scan should lie within about 1 mm, median, of that surface).
#include "speclink/io/conf.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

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
    merged_ = new PointCloud(read_conf(dir / "scans" / "bun.conf", {}, &info_));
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
  const auto entries = parse_conf(test::data_dir() / "stanford-bunny" / "scans" / "bun.conf");
  const PointCloud raw = read_ply(entries[1].file);  // bun045: a 35 degree rotation
  const glm::dmat3 r = glm::mat3_cast(entries[1].rotation);
  std::vector<double> right, wrong;
  for (std::size_t i = 0; i < raw.size(); i += 11) {
    right.push_back(surface_->distance(r * raw.positions[i] + entries[1].translation));
    wrong.push_back(
        surface_->distance(glm::transpose(r) * raw.positions[i] + entries[1].translation));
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

}  // namespace
}  // namespace speclink
