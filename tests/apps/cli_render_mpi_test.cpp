// `mpirun -n N speclink render` (apps/speclink/render_mpi.cpp) on one machine: the EXR and PNG
// are the single process's, byte for byte, for 2 and 3 processes, with light tracing,
// connections and the planner's pilot; rank 0 alone speaks and writes; an error ends the job.
// Skipped, saying so, in a build without MPI.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "cli_run.h"
#include "test_paths.h"

namespace speclink {
namespace {

constexpr const char* kMpiexec = SPECLINK_MPIEXEC;

std::string read_bytes(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// N processes of the CLI under mpirun (as root here, which Open MPI refuses unless told; the
// waiting processes yield their cores, as they may be more than the cores), bounded in time.
CliRun mpirun(int processes, const std::string& args, const std::string& env = "") {
  // Appended piecewise: g++ 12 warns (-Wrestrict, falsely) about the sum once inlined.
  std::string cmd = "env OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 ";
  cmd += "OMPI_MCA_mpi_yield_when_idle=1 ";
  // Under make sanitize: no leak check in the ranks. LeakSanitizer's stop-the-world tracer
  // segfaults now and then at the exit of a process whose Open MPI threads are ending ("Tracer
  // caught signal 11", google/sanitizers#1353), failing a run that leaked nothing; the same
  // render is leak-checked as one process (the first run of each test). AddressSanitizer and
  // UndefinedBehaviorSanitizer still check every rank.
  cmd += "ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 ";
  cmd += env;
  cmd += " timeout 300 ";
  cmd += kMpiexec;
  cmd += " -n ";
  cmd += std::to_string(processes);
  cmd += " --oversubscribe ";
  cmd += test::cli_path().string();
  cmd += ' ';
  cmd += args;
  return run_command(cmd);
}

// `text` with every run of spaces and line breaks as one space (the help is wrapped).
std::string unwrapped(const std::string& text) {
  std::string s;
  for (const char ch : text)
    if (ch != ' ' && ch != '\n')
      s += ch;
    else if (!s.empty() && s.back() != ' ')
      s += ' ';
  return s;
}

// The summary lines of light tracing and of the light images, their seconds left out: what the
// processes counted, summed over them (photons, solves, splats).
std::string light_counts(const std::string& out) {
  static const std::regex seconds(R"re([0-9.]+ s\b)re");
  std::istringstream lines(out);
  std::string line, counts;
  while (std::getline(lines, line))
    if (line.starts_with("  light tracing:") || line.starts_with("  lights seen through"))
      counts += std::regex_replace(line, seconds, "T s") + "\n";
  return counts;
}

bool has_mpi() {
  const CliRun help = run("render --help");
  EXPECT_EQ(help.exit_code, 0);
  const bool says = contains(unwrapped(help.out), "(this build has MPI;");
  EXPECT_EQ(says, std::string(kMpiexec) != "") << help.out;
  return says && std::string(kMpiexec) != "";
}

// The single process's render and N processes' of the same command line, compared byte for byte.
void expect_same_files(const std::string& scene, const std::string& size,
                       std::initializer_list<int> processes, const std::string& env = "") {
  const auto dir = test::scratch_dir();
  const std::string args = "render --scene " + quoted(test::data_dir() / "scenes" / scene) + " " +
                           size + " --samples 2 --threads 1 --quiet --out ";
  const CliRun one = run(args + quoted(dir / "one.exr"));
  ASSERT_EQ(one.exit_code, 0) << one.out;
  const std::string exr = read_bytes(dir / "one.exr"), png = read_bytes(dir / "one.png");
  ASSERT_GT(exr.size(), 1000u);
  for (const int n : processes) {
    SCOPED_TRACE(std::to_string(n) + " processes");
    std::string name = "n";
    name += std::to_string(n);
    const CliRun many = mpirun(n, args + quoted(dir / (name + ".exr")), env);
    ASSERT_EQ(many.exit_code, 0) << many.out;
    EXPECT_TRUE(contains(many.out, std::to_string(n) + " processes (mpirun)")) << many.out;
    EXPECT_EQ(occurrences(many.out, "wrote "), 1u) << many.out;  // rank 0 alone
    EXPECT_TRUE(read_bytes(dir / (name + ".exr")) == exr) << "the EXR differs";
    EXPECT_TRUE(read_bytes(dir / (name + ".png")) == png) << "the PNG differs";
    EXPECT_EQ(light_counts(many.out), light_counts(one.out)) << many.out;
  }
}

// A point light through a glass ball: the pilot gives light tracing the focused caustic, the
// connections the rest.
// Every test here runs mpirun; a build without MPI (SPECLINK_MPI=OFF) skips them, saying so.
class CliRenderMpi : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!has_mpi()) GTEST_SKIP() << "this build has no MPI (SPECLINK_MPI=OFF): mpirun not tested";
  }
};

TEST_F(CliRenderMpi, GlassBallCausticIsTheSingleProcessImageOnTwoAndThreeProcesses) {
  expect_same_files("glass-ball-caustic.json", "--width 48 --height 36", {2, 3});
}

// A sphere light through a bumpy glass plane: the pilot splits tiles between light tracing and
// MIS (connections and path-traced chains).
TEST_F(CliRenderMpi, SphereLightThroughBumpyGlassIsTheSingleProcessImageOnTwoProcesses) {
  expect_same_files("gaussian-glass-plane.json", "--width 40 --height 30", {2});
}

// Rank 0 only handing out the units (SPECLINK_MPI_ROOT=coordinate): the same image.
TEST_F(CliRenderMpi, ACoordinatingRankZeroGivesTheSameImage) {
  expect_same_files("glass-ball-caustic.json", "--width 32 --height 24", {2},
                    "SPECLINK_MPI_ROOT=coordinate");
}

// An image that exists (no --force): rank 0 refuses before rendering, and the job ends with its
// error instead of waiting for it; the image is left as it was.
TEST_F(CliRenderMpi, AnErrorOnRankZeroEndsTheJob) {
  const auto dir = test::scratch_dir();
  const auto out = dir / "exists.exr";
  std::ofstream(out) << "keep";
  const CliRun r = mpirun(
      2, "render --scene " + quoted(test::data_dir() / "scenes" / "glass-ball-caustic.json") +
             " --width 16 --height 12 --samples 1 --threads 1 --out " + quoted(out));
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.exit_code, 124) << "timed out: " << r.out;
  EXPECT_TRUE(contains(r.out, "exists")) << r.out;
  EXPECT_EQ(read_bytes(out), "keep");
}

// A usage error every rank meets alike, and --help: printed once, by rank 0.
TEST_F(CliRenderMpi, RankZeroAlonePrintsUsageErrorsAndHelp) {
  const auto dir = test::scratch_dir();
  const CliRun bad = mpirun(2, "render --scene " +
                                   quoted(test::data_dir() / "scenes" / "glass-ball-caustic.json") +
                                   " --samples 0 --out " + quoted(dir / "x.exr"));
  EXPECT_NE(bad.exit_code, 0) << bad.out;
  EXPECT_NE(bad.exit_code, 124) << "timed out: " << bad.out;
  EXPECT_EQ(occurrences(bad.out, "speclink render: --samples"), 1u) << bad.out;
  const CliRun help = mpirun(2, "render --help");
  EXPECT_EQ(help.exit_code, 0) << help.out;
  EXPECT_EQ(occurrences(help.out, "usage: speclink render"), 1u) << help.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

TEST_F(CliRenderMpi, AnUnknownRootModeIsAnError) {
  const auto dir = test::scratch_dir();
  const CliRun r =
      mpirun(2,
             "render --scene " + quoted(test::data_dir() / "scenes" / "glass-ball-caustic.json") +
                 " --width 16 --height 12 --samples 1 --threads 1 --out " + quoted(dir / "x.exr"),
             "SPECLINK_MPI_ROOT=both");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.exit_code, 124) << "timed out: " << r.out;
  EXPECT_TRUE(contains(r.out, "SPECLINK_MPI_ROOT: 'both' is not render or coordinate")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.exr"));
}

}  // namespace
}  // namespace speclink
