// `speclink accuracy` on a small sweep: the files it writes and what they say.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "cli_run.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::vector<std::map<std::string, std::string>> read_csv(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(f, line)) {
    std::stringstream ls(line);
    std::map<std::string, std::string> row;
    std::string v;
    for (std::size_t i = 0; i < header.size() && std::getline(ls, v, ','); ++i) row[header[i]] = v;
    rows.push_back(row);
  }
  return rows;
}

TEST(CliAccuracy, SphereSweepWritesTablesAndPlot) {
  const auto dir = test::scratch_dir() / "acc";
  const CliRun r = run("accuracy -o '" + dir.string() +
                       "' --surfaces sphere,saddle --noise 0 --density uniform --k 16,auto "
                       "--methods pca,jet,pcl --n 4000 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto rows = read_csv(dir / "accuracy.csv");
  ASSERT_EQ(rows.size(), 2u * (2 + 2 + 1));  // pca and jet at 16 and auto, pcl at 16
  EXPECT_TRUE(std::filesystem::exists(dir / "accuracy.md"));
  EXPECT_GT(std::filesystem::file_size(dir / "accuracy.png"), 10000u);
  std::map<std::string, double> err;
  for (const auto& row : rows)
    if (row.at("k") == "16")
      err[row.at("surface") + "/" + row.at("method")] = std::stod(row.at("normal_rms_deg"));
  // PCL and our PCA are the same estimator; the quadric fit is far better on curved surfaces.
  EXPECT_NEAR(err["sphere/pca"], err["sphere/pcl"], 0.02 * err["sphere/pcl"] + 1e-4);
  EXPECT_LT(err["sphere/jet"], 0.1 * err["sphere/pca"]);
  EXPECT_LT(err["saddle/jet"], 0.1 * err["saddle/pca"]);
  for (const auto& row : rows)
    if (row.at("method") == "jet") {
      EXPECT_LT(std::stod(row.at("mean_curv_rel_rms")), 0.05) << row.at("surface");
    }
  // Outputs are not overwritten without --force.
  const CliRun again =
      run("accuracy -o '" + dir.string() + "' --surfaces sphere --noise 0 --n 500");
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_NE(again.out.find("--force"), std::string::npos) << again.out;
}

TEST(CliAccuracy, RejectsBadLists) {
  const auto dir = test::scratch_dir() / "bad";
  EXPECT_EQ(run("accuracy -o '" + dir.string() + "' --surfaces klein").exit_code, 2);
  EXPECT_EQ(run("accuracy -o '" + dir.string() + "' --k 2").exit_code, 2);
  EXPECT_EQ(run("accuracy -o '" + dir.string() + "' --noise x").exit_code, 2);
  EXPECT_EQ(run("accuracy -o '" + dir.string() + "' --methods magic").exit_code, 2);
  for (const std::string list : {"plane,,sphere", "plane,", ",plane"}) {
    const CliRun r = run("accuracy -o '" + dir.string() + "' --surfaces " + list);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.out, "--surfaces: '" + list + "' has an empty item")) << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "accuracy.csv"));
}

TEST(CliAccuracy, ScanInputsAreCheckedBeforeTheSweep) {
  const auto dir = test::scratch_dir();
  const std::string base =
      "accuracy -o " + quoted(dir / "out" / "sub") + " --surfaces plane --n 100 ";
  const auto conf = test::data_dir() / "stanford-bunny" / "scans" / "bun.conf";
  const auto scan = test::data_dir() / "stanford-bunny" / "scans" / "bun000.ply";
  // Both missing files are named, and the sweep has not started.
  const CliRun missing = run(base + "--scans " + quoted(dir / "nonexist.conf") + " --reference " +
                             quoted(dir / "nonexist.ply"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(contains(missing.out, "nonexist.conf: no such file")) << missing.out;
  EXPECT_TRUE(contains(missing.out, "nonexist.ply: no such file")) << missing.out;
  EXPECT_FALSE(contains(missing.out, "accuracy: 1/")) << missing.out;
  // --reference must be a PLY mesh (a range scan has no faces), --scans a .conf.
  const CliRun no_faces = run(base + "--scans " + quoted(conf) + " --reference " + quoted(scan));
  EXPECT_EQ(no_faces.exit_code, 1);
  EXPECT_TRUE(contains(no_faces.out, "bun000.ply: no faces, expected a triangle mesh"))
      << no_faces.out;
  EXPECT_FALSE(contains(no_faces.out, "accuracy: 1/")) << no_faces.out;
  const CliRun not_conf = run(base + "--scans " + quoted(scan) + " --reference " + quoted(scan));
  EXPECT_EQ(not_conf.exit_code, 2);
  EXPECT_TRUE(contains(not_conf.out, "is not a Stanford .conf file")) << not_conf.out;
  const CliRun not_ply = run(base + "--scans " + quoted(conf) + " --reference " + quoted(conf));
  EXPECT_EQ(not_ply.exit_code, 2);
  EXPECT_TRUE(contains(not_ply.out, "is not a PLY mesh")) << not_ply.out;
  // The folders the failed runs made (out and out/sub) are gone; one that was there before stays.
  EXPECT_FALSE(std::filesystem::exists(dir / "out"));
  std::filesystem::create_directory(dir / "kept");
  const CliRun kept = run("accuracy -o " + quoted(dir / "kept") + " --surfaces plane --n 100 " +
                          "--scans " + quoted(conf) + " --reference " + quoted(scan));
  EXPECT_EQ(kept.exit_code, 1);
  EXPECT_TRUE(std::filesystem::is_directory(dir / "kept"));
}

TEST(CliAccuracy, OutputFolderThatIsAFileIsAClearError) {
  const auto dir = test::scratch_dir();
  const auto file = dir / "a-file";
  std::ofstream(file) << "keep me\n";
  const CliRun r = run("accuracy -o " + quoted(file) + " --surfaces plane --n 100");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.out, "-o " + file.string() + ": exists and is not a directory")) << r.out;
  EXPECT_FALSE(contains(r.out, "internal error")) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;  // one line
  const CliRun under = run("accuracy -o " + quoted(file / "sub") + " --surfaces plane --n 100");
  EXPECT_EQ(under.exit_code, 1);
  EXPECT_TRUE(contains(under.out, "cannot create the folder")) << under.out;
  EXPECT_FALSE(contains(under.out, "internal error")) << under.out;
}

TEST(CliAccuracy, NothingToComputeIsAUsageError) {
  const auto dir = test::scratch_dir() / "none";
  const std::string base = "accuracy -o " + quoted(dir) + " --n 100 ";
  for (const char* args : {"--surfaces ''", "--k auto --methods pcl", "--methods ''", "--k ''",
                           "--noise ''", "--density ''"}) {
    SCOPED_TRACE(args);
    const CliRun r = run(base + args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.out, "nothing to compute: ")) << r.out;
    EXPECT_FALSE(contains(r.out, "Traceback")) << r.out;
  }
  const CliRun pcl = run(base + "--k auto --methods pcl");
  EXPECT_TRUE(contains(pcl.out, "--methods pcl takes only a fixed k")) << pcl.out;
  EXPECT_FALSE(std::filesystem::exists(dir));
}

TEST(CliAccuracy, IntegerOptionsAreStrict) {
  const auto dir = test::scratch_dir() / "ints";
  for (const char* args : {"--threads 2.5", "--threads 1e10", "--threads -1", "--seed -1",
                           "--seed 1e300", "--seed 1.5", "--n 1e3", "--n ' 100'", "--k 8.5"}) {
    SCOPED_TRACE(args);
    const CliRun r = run("accuracy -o " + quoted(dir) + " --surfaces plane " + args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.out, "is not an integer in [")) << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir));
}

}  // namespace
}  // namespace speclink
