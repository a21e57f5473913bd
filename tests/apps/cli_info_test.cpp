// `speclink info` as a user runs it: the binary, its output and its exit codes.
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "test_paths.h"

namespace speclink {
namespace {

std::string data(const std::string& rel) { return (test::data_dir() / rel).string(); }

TEST(CliInfo, StanfordScanSummary) {
  const CliRun r = run("info " + data("stanford-bunny/scans/bun000.ply"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("40,256"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("512 x 400"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("x:float"), std::string::npos) << r.out;
}

TEST(CliInfo, JsonForConfAndPcd) {
  const CliRun r = run("info --json " + data("stanford-bunny/scans/bun.conf") + " " +
                       data("pcl/table_scene_mug_stereo_textured.pcd"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["format"], "conf");
  EXPECT_EQ(j[0]["scans"].size(), 10u);
  EXPECT_EQ(j[1]["format"], "pcd");
  EXPECT_EQ(j[1]["grid"]["width"], 640);
  EXPECT_EQ(j[1]["points"].get<std::size_t>() + j[1]["nonfinite_dropped"].get<std::size_t>(),
            640u * 480u);
  EXPECT_EQ(j[1]["scans"][0]["sensor"]["kind"], "point");
}

TEST(CliInfo, SingleFileJsonIsAnObject) {
  const CliRun r = run("info --json " + data("pcl/bun0.pcd"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["points"], 397);
}

// Without PCL's module (speclink/io/pcl_module.h) a PLY still reads, a PCD is an error naming the
// module and where it was looked for, and --version says it is not found (and where it is when
// it is).
TEST(CliInfo, WithoutThePclModuleOnlyPcdFilesFail) {
  const std::string missing = (test::scratch_dir() / "no-such-module.so").string();
  const std::string env = "SPECLINK_PCL_MODULE=" + quoted(std::filesystem::path(missing)) + " ";
  const CliRun ply = run_command(env + test::cli_path().string() + " info " +
                                 data("stanford-bunny/scans/bun000.ply"));
  EXPECT_EQ(ply.exit_code, 0) << ply.out;
  const CliRun pcd = run_command(env + test::cli_path().string() + " info " + data("pcl/bun0.pcd"));
  EXPECT_EQ(pcd.exit_code, 1) << pcd.out;
  EXPECT_TRUE(contains(pcd.out, "reading a PCD file needs PCL")) << pcd.out;
  EXPECT_TRUE(contains(pcd.out, "libspeclink_pcl.so")) << pcd.out;
  EXPECT_TRUE(contains(pcd.out, missing)) << pcd.out;
  const CliRun version = run_command(env + test::cli_path().string() + " --version");
  EXPECT_EQ(version.exit_code, 0) << version.out;
  EXPECT_TRUE(contains(version.out, "PCL module: not found")) << version.out;
  const CliRun found = run("--version");
  EXPECT_TRUE(contains(found.out, "PCL module: /")) << found.out;
  EXPECT_TRUE(contains(found.out, "libspeclink_pcl.so")) << found.out;
}

TEST(CliInfo, BadFileNamesFileAndExitsNonZero) {
  const std::string bad = (test::test_data_dir() / "bad" / "pcd_ascii_short_line.pcd").string();
  const CliRun r = run("info " + bad);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("pcd_ascii_short_line.pcd: line 13"), std::string::npos) << r.out;
}

TEST(CliInfo, UsageErrors) {
  EXPECT_EQ(run("info").exit_code, 2);
  EXPECT_EQ(run("info --bogus x.ply").exit_code, 2);
  EXPECT_EQ(run("frobnicate").exit_code, 2);
  EXPECT_EQ(run("--help").exit_code, 0);
}

// The shared argument parser: an option or flag given twice is named, in every command.
TEST(CliArgs, OptionGivenTwiceIsNamedInEveryCommand) {
  const std::string bunny = data("pcl/bun0.pcd");
  const std::pair<std::string, std::string> cases[] = {
      {"accuracy --n 100 --n 15", "--n given twice"},
      {"accuracy --n=100 --n 15", "--n given twice"},
      {"info --json --json " + bunny, "--json given twice"},
      {"normals " + bunny + " -o a.ply -o b.ply", "-o given twice"},
      {"connect --scene x.json --scene y.json --from 0,0,0", "--scene given twice"},
      {"connect --force --force --scene x.json --from 0,0,0", "--force given twice"},
      {"render --scene x.json --samples 1 --samples=2", "--samples given twice"},
  };
  for (const auto& [args, message] : cases) {
    SCOPED_TRACE(args);
    const CliRun r = run(args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.out.find(message), std::string::npos) << r.out;
  }
}

// With stdout and stderr in one file (as cli_run.h captures them), progress and errors come
// after the lines printed before them.
TEST(CliOutput, StdoutIsFlushedBeforeProgressAndErrors) {
  const std::string scene = data("scenes/glass-sphere.json");
  const auto out = test::scratch_dir() / "r.exr";
  const CliRun render = run("render --scene " + scene + " --out '" + out.string() +
                            "' --width 8 --height 10 --samples 1");
  ASSERT_EQ(render.exit_code, 0) << render.out;
  const std::size_t header = render.out.find("render: 8 x 10");
  ASSERT_NE(header, std::string::npos) << render.out;
  EXPECT_LT(render.out.find("scene "), header) << render.out;
  EXPECT_GT(render.out.find("rendering rows: 1/10"), header) << render.out;

  const CliRun connect = run("connect --scene " + scene + " --from 2,0,0 --light 3");
  EXPECT_EQ(connect.exit_code, 2);
  EXPECT_LT(connect.out.find("scene: "), connect.out.find("speclink connect: --light 3"))
      << connect.out;

  const CliRun info = run("info " + data("pcl/bun0.pcd") + " " + data("nope.ply"));
  EXPECT_EQ(info.exit_code, 1);
  EXPECT_LT(info.out.find("bun0.pcd"), info.out.find("speclink info: ")) << info.out;
}

TEST(CliInfo, ReaderLimitsAreSaidInUserTerms) {
  const std::string bad = (test::test_data_dir() / "bad").string() + "/";
  const CliRun huge = run("info " + bad + "ply_huge_vertex_count.ply");
  EXPECT_EQ(huge.exit_code, 1);
  EXPECT_NE(huge.out.find("more than the 2,147,483,648 points speclink reads"), std::string::npos)
      << huge.out;
  const CliRun strict = run("info --strict " + bad + "ply_nonfinite_strict.ply");
  EXPECT_EQ(strict.exit_code, 1);
  EXPECT_NE(strict.out.find("non-finite coordinates are rejected (strict reading)"),
            std::string::npos)
      << strict.out;
  for (const CliRun* r : {&huge, &strict})
    EXPECT_EQ(r->out.find("ReadOptions"), std::string::npos) << r->out;
}

TEST(CliArgs, DashHIsHelpInEveryCommand) {
  for (const char* command : {"info", "normals", "accuracy", "connect", "render"}) {
    SCOPED_TRACE(command);
    const CliRun h = run(std::string(command) + " -h");
    const CliRun help = run(std::string(command) + " --help");
    EXPECT_EQ(h.exit_code, 0) << h.out;
    EXPECT_NE(h.out.find("usage: speclink " + std::string(command)), std::string::npos) << h.out;
    EXPECT_EQ(h.out, help.out);
  }
}

// A file cut inside its header (as by `head -c`) says so, wherever the cut falls.
TEST(CliInfo, FileCutInsideTheHeaderSaysSo) {
  const auto dir = test::scratch_dir();
  const auto cut = [&](const std::string& rel, std::size_t bytes) {
    std::ifstream in(test::data_dir() / rel, std::ios::binary);
    std::string head(bytes, '\0');
    in.read(head.data(), std::streamsize(bytes));
    const auto p = dir / (std::to_string(bytes) + std::filesystem::path(rel).extension().string());
    std::ofstream(p, std::ios::binary) << head;
    return p.string();
  };
  for (const std::size_t bytes : {300, 500, 545}) {
    SCOPED_TRACE(bytes);
    const CliRun r = run("info " + cut("stanford-bunny/scans/bun000.ply", bytes));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.out.find("missing end_header (the file ends inside the header)"), std::string::npos)
        << r.out;
  }
  for (const std::size_t bytes : {150, 200}) {
    SCOPED_TRACE(bytes);
    const CliRun r = run("info " + cut("pcl/bun0.pcd", bytes));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.out.find("missing DATA line (the file ends inside the header)"), std::string::npos)
        << r.out;
    EXPECT_EQ(r.out.find("one per field"), std::string::npos) << r.out;
  }
  // A complete VIEWPOINT line of the wrong length: its values are a pose, not one per field.
  const auto vp = dir / "viewpoint.pcd";
  std::ofstream(vp) << "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                       "WIDTH 1\nHEIGHT 1\nVIEWPOINT 0 0 0 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  const CliRun r = run("info " + vp.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("line 8: VIEWPOINT has 4 values, expected 7 (tx ty tz qw qx qy qz)"),
            std::string::npos)
      << r.out;
}

TEST(CliInfo, ConfListingAConfNamesTheOuterFileAndLine) {
  const auto dir = test::scratch_dir();
  std::ofstream(dir / "m.conf") << "bmesh "
                                << (test::data_dir() / "stanford-bunny/scans/bun000.ply").string()
                                << " 0 0 0 0 0 0 1\n";
  std::ofstream(dir / "rec.conf") << "camera 0 0 0 0 0 0 1\nbmesh m.conf 0 0 0 0 0 0 1\n";
  const CliRun r = run("info '" + (dir / "rec.conf").string() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("rec.conf: line 2: scan file '" + (dir / "m.conf").string() +
                       "' is a .conf; a .conf file cannot list another .conf"),
            std::string::npos)
      << r.out;
}

// README.md's usage block of each command is its --help usage line (render's is not checked
// here).
TEST(CliArgs, ReadmeUsageMatchesHelp) {
  std::ifstream f(test::data_dir().parent_path() / "README.md");
  const std::string readme{std::istreambuf_iterator<char>(f), {}};
  ASSERT_FALSE(readme.empty());
  for (const std::string command : {"info", "normals", "accuracy", "connect", "view"}) {
    SCOPED_TRACE(command);
    const CliRun help = run(command + " --help");
    ASSERT_EQ(help.exit_code, 0);
    // The usage line and its continuations (indented, starting with '[').
    std::string usage;
    std::istringstream lines(help.out);
    for (std::string line; std::getline(lines, line);) {
      const std::size_t first = line.find_first_not_of(' ');
      if (usage.empty() ? !line.starts_with("usage: ")
                        : first == std::string::npos || line[first] != '[')
        break;
      usage += line + "\n";
    }
    ASSERT_FALSE(usage.empty()) << help.out;
    const std::size_t start = readme.find("```\nspeclink " + command + " ");
    ASSERT_NE(start, std::string::npos);
    const std::size_t end = readme.find("\n```", start + 4);
    EXPECT_EQ(squeezed(readme.substr(start + 4, end - start - 4)),
              squeezed(usage.substr(std::string("usage: ").size())));
  }
}

}  // namespace
}  // namespace speclink
