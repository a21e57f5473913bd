// `speclink connect` as a user runs it: solutions on the bundled scenes checked against the
// laws of reflection and refraction from the written JSON alone, the OBJ polylines, target and
// caster selection, and every kind of bad command line and bad scene.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "cli_run.h"
#include "speclink/connect/search.h"
#include "test_paths.h"

namespace speclink {
namespace {

using nlohmann::json;

std::filesystem::path scene(const char* name) { return test::data_dir() / "scenes" / name; }

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

glm::dvec3 vec(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

constexpr double kIor = 1.5;  // every dielectric in the bundled scenes; air outside

// Recomputes, from the JSON alone, each vertex's incoming and outgoing directions (x0 ->
// vertices -> target) and checks them against the event: the mirror law for reflections, Snell's
// law (n1 (d_in x n) = n2 (d_out x n), sides of the surface) for refractions.
void expect_physical(const json& run, double angle_tol) {
  const glm::dvec3 x0 = vec(run.at("from")), target = vec(run.at("to"));
  const double tolerance = run.at("tolerance");
  ASSERT_GT(tolerance, 0.0);
  for (const json& sol : run.at("solutions")) {
    const std::string sig = sol.at("signature");
    SCOPED_TRACE(sig);
    EXPECT_LE(sol.at("residual_relative").get<double>(), tolerance);
    EXPECT_GE(sol.at("found").get<int>(), 1);
    const json& vs = sol.at("vertices");
    ASSERT_GE(vs.size(), 1u);
    ASSERT_LE(vs.size(), run.at("bounces").get<std::size_t>());
    std::vector<glm::dvec3> path{x0};
    for (const json& v : vs) path.push_back(vec(v.at("position")));
    path.push_back(target);
    EXPECT_LT(glm::length(glm::normalize(path[1] - path[0]) - vec(sol.at("direction"))), angle_tol);
    for (std::size_t i = 0; i < vs.size(); ++i) {
      SCOPED_TRACE("vertex " + std::to_string(i));
      const json& v = vs[i];
      const glm::dvec3 n = vec(v.at("normal"));
      ASSERT_NEAR(glm::length(n), 1.0, 1e-9);
      const glm::dvec3 din = glm::normalize(path[i + 1] - path[i]);
      const glm::dvec3 dout = glm::normalize(path[i + 2] - path[i + 1]);
      const std::string event = v.at("event");
      if (event == "reflect" || event == "tir" || event == "fresnel-reflect") {
        EXPECT_LT(glm::length(dout - (din - 2.0 * glm::dot(din, n) * n)), angle_tol);
        if (event == "tir") {  // inside the glass, beyond the critical angle
          EXPECT_GT(glm::dot(din, n), 0.0);
          EXPECT_GT(glm::length(glm::cross(din, n)), 1.0 / kIor);
        }
        continue;
      }
      ASSERT_TRUE(event == "refract-in" || event == "refract-out") << event;
      const bool in = event == "refract-in";
      const double n1 = in ? 1.0 : kIor, n2 = in ? kIor : 1.0;
      // Normals point out of the glass: entering goes against them, leaving along them.
      EXPECT_GT((in ? -1.0 : 1.0) * glm::dot(din, n), 0.0);
      EXPECT_GT((in ? -1.0 : 1.0) * glm::dot(dout, n), 0.0);
      EXPECT_LT(glm::length(n1 * glm::cross(din, n) - n2 * glm::cross(dout, n)), angle_tol);
    }
  }
}

struct Connected {
  CliRun run;
  json j;
  std::string obj;
};

// Runs connect with --json and --obj into fresh files (in a folder of their own in the test's
// scratch folder, which a test may hold its own scene in) and reads them back.
Connected connect(const std::filesystem::path& scene_file, const std::string& args) {
  static int count = 0;
  const auto dir = test::scratch_dir() / ("connect-" + std::to_string(++count));
  std::filesystem::create_directories(dir);
  Connected c;
  c.run = run("connect --scene " + quoted(scene_file) + " " + args + " --json " +
              quoted(dir / "out.json") + " --obj " + quoted(dir / "out.obj"));
  if (c.run.exit_code == 0) {
    c.j = json::parse(read_text(dir / "out.json"));
    c.obj = read_text(dir / "out.obj");
  }
  std::filesystem::remove_all(dir);
  return c;
}

std::vector<std::string> events(const json& sol) {
  std::vector<std::string> e;
  for (const json& v : sol.at("vertices")) e.push_back(v.at("event"));
  return e;
}

TEST(CliConnect, GlassSphereRefractsTwice) {
  const Connected c = connect(scene("glass-sphere.json"), "--from 0.2,0.1,0");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  EXPECT_TRUE(contains(c.run.out, "solution 1: ball:refract-in -> ball:refract-out")) << c.run.out;
  ASSERT_GE(c.j.at("solutions").size(), 1u);
  EXPECT_EQ(vec(c.j.at("to")), glm::dvec3(0.3, 0.2, 5.0));  // the scene's only light
  for (const json& sol : c.j.at("solutions")) {
    EXPECT_EQ(events(sol), (std::vector<std::string>{"refract-in", "refract-out"}));
    for (const json& v : sol.at("vertices")) {
      EXPECT_EQ(v.at("object"), "ball");
      const glm::dvec3 p = vec(v.at("position"));
      EXPECT_NEAR(glm::length(p - glm::dvec3(0, 0, 1)), 1.0, 1e-9);  // on the ball
      EXPECT_LT(glm::length(vec(v.at("normal")) - (p - glm::dvec3(0, 0, 1))), 1e-9);
    }
  }
  expect_physical(c.j, 1e-6);
}

TEST(CliConnect, FresnelAddsTheReflectionOffTheGlassBall) {
  const Connected plain = connect(scene("glass-sphere.json"), "--from 1.6,0.2,0");
  ASSERT_EQ(plain.run.exit_code, 0) << plain.run.out;
  const Connected c = connect(scene("glass-sphere.json"), "--from 1.6,0.2,0 --fresnel");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  EXPECT_EQ(c.j.at("fresnel"), true);
  EXPECT_EQ(c.j.at("stats").at("seeds"), 6 * 64);  // 1 and 2 events, each subset reflecting
  int reflections = 0;
  for (const json& sol : c.j.at("solutions"))
    if (events(sol) == std::vector<std::string>{"fresnel-reflect"}) ++reflections;
  EXPECT_EQ(reflections, 1);
  EXPECT_EQ(c.j.at("solutions").size(), plain.j.at("solutions").size() + 1);
  for (const json& sol : plain.j.at("solutions"))
    EXPECT_EQ(events(sol), (std::vector<std::string>{"refract-in", "refract-out"}));
  expect_physical(c.j, 1e-6);
}

TEST(CliConnect, MirrorRingReflectsOnce) {
  const Connected c = connect(scene("mirror-ring.json"), "--from 0.2,0.1,0");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  ASSERT_GE(c.j.at("solutions").size(), 1u);
  for (const json& sol : c.j.at("solutions")) {
    EXPECT_EQ(events(sol), std::vector<std::string>{"reflect"});
    const glm::dvec3 p = vec(sol.at("vertices").at(0).at("position"));
    EXPECT_NEAR(std::hypot(p.x, p.y), 1.0, 1e-9);
    EXPECT_GE(p.z, -1e-12);
    EXPECT_LE(p.z, 0.5 + 1e-12);
  }
  expect_physical(c.j, 1e-6);
}

TEST(CliConnect, SlabMirrorNeedsThreeEvents) {
  const Connected c = connect(scene("slab-mirror.json"), "--from 0,0.73,0 --bounces 3");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  EXPECT_EQ(c.j.at("bounces"), 3);
  bool three = false;
  for (const json& sol : c.j.at("solutions"))
    three |= events(sol) == std::vector<std::string>{"reflect", "refract-in", "refract-out"};
  EXPECT_TRUE(three) << c.run.out;
  expect_physical(c.j, 1e-6);
  // With two events the mirror path is out of reach; the direct one through the slab remains.
  const Connected two = connect(scene("slab-mirror.json"), "--from 0,0.73,0");
  ASSERT_EQ(two.run.exit_code, 0) << two.run.out;
  ASSERT_GE(two.j.at("solutions").size(), 1u);
  for (const json& sol : two.j.at("solutions")) EXPECT_LE(sol.at("vertices").size(), 2u);
  expect_physical(two.j, 1e-6);
}

// The thesis's scenes, as docs/scene-format.md runs them: the normal-mapped mirror planes
// break one reflection into many glints (each solution obeys the mirror law about the mapped
// normal), the Cornell box's glass ball refracts twice and its block reflects once, the torus
// reflects into its hole.
TEST(CliConnect, ThesisScenesAsDocumented) {
  struct Example {
    const char* file;
    const char* args;
    std::size_t min_solutions;
    std::vector<std::string> events;
    const char* object;
  };
  const Example examples[] = {
      {"gaussian-mirror-plane.json",
       "--from 0.1,-0.3,0 --bounces 1 --seeds 200",
       8,
       {"reflect"},
       "mirror"},
      {"fractal-mirror-plane.json",
       "--from 0.1,-0.3,0 --bounces 1 --seeds 200",
       5,
       {"reflect"},
       "mirror"},
      {"gaussian-glass-plane.json",
       "--from 0.15,-0.1,0 --bounces 1 --seeds 200",
       1,
       {"refract-out"},
       "sheet"},
      {"cornell-box.json",
       "--from 0.75,-0.55,0 --bounces 2 --seeds 200",
       1,
       {"refract-in", "refract-out"},
       "glass ball"},
      {"cornell-box.json",
       "--from -0.1,0,0 --bounces 1 --seeds 200",
       1,
       {"reflect"},
       "mirror block"},
      {"torus-mirror.json", "--from 0.2,0.1,0 --bounces 1 --seeds 200", 1, {"reflect"}, "torus"},
  };
  for (const Example& e : examples) {
    SCOPED_TRACE(std::string(e.file) + " " + e.args);
    const Connected c = connect(scene(e.file), e.args);
    ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
    EXPECT_GE(c.j.at("solutions").size(), e.min_solutions) << c.run.out;
    for (const json& sol : c.j.at("solutions")) {
      EXPECT_EQ(events(sol), e.events);
      for (const json& v : sol.at("vertices")) EXPECT_EQ(v.at("object"), e.object);
    }
    expect_physical(c.j, 1e-6);
  }
  // The mapped mirror's solutions: its normals differ from the plane's (0, -1, 0).
  const Connected g =
      connect(scene("gaussian-mirror-plane.json"), "--from 0.1,-0.3,0 --bounces 1 --seeds 200");
  ASSERT_EQ(g.run.exit_code, 0) << g.run.out;
  double tilt = 0.0;
  for (const json& sol : g.j.at("solutions"))
    tilt = std::max(tilt,
                    glm::length(vec(sol.at("vertices").at(0).at("normal")) - glm::dvec3(0, -1, 0)));
  EXPECT_GT(tilt, 0.05);
}

TEST(CliConnect, GradientDescentSolverAlsoConverges) {
  for (const auto& [file, args] : std::vector<std::pair<const char*, std::string>>{
           {"glass-sphere.json", "--from 0.2,0.1,0"},
           {"mirror-ring.json", "--from 0.2,0.1,0"},
           {"slab-mirror.json", "--from 0,0.73,0 --bounces 3"}}) {
    SCOPED_TRACE(file);
    const Connected c = connect(scene(file), args + " --solver gd --seeds 16");
    ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
    EXPECT_EQ(c.j.at("solver"), "gd");
    // 16 seeds for each event count up to --bounces (default 2).
    EXPECT_EQ(c.j.at("stats").at("seeds"), 16 * c.j.at("bounces").get<int>());
    EXPECT_GE(c.j.at("solutions").size(), 1u) << c.run.out;
    expect_physical(c.j, 1e-5);  // gd stops nearer the tolerance
  }
}

TEST(CliConnect, ObjPolylinesMatchTheJson) {
  const Connected c = connect(scene("slab-mirror.json"), "--from 0,0.73,0 --bounces 3");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  const json& sols = c.j.at("solutions");
  ASSERT_GE(sols.size(), 1u);
  std::vector<glm::dvec3> expected;
  for (const json& sol : sols) {
    expected.push_back(vec(c.j.at("from")));
    for (const json& v : sol.at("vertices")) expected.push_back(vec(v.at("position")));
    expected.push_back(vec(c.j.at("to")));
  }
  std::istringstream lines(c.obj);
  std::string line;
  std::vector<glm::dvec3> vs;
  std::vector<std::vector<std::size_t>> polylines;
  std::size_t objects = 0;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    std::string kind;
    in >> kind;
    if (kind == "o") {
      ++objects;
    } else if (kind == "v") {
      glm::dvec3 p;
      ASSERT_TRUE(in >> p.x >> p.y >> p.z) << line;
      vs.push_back(p);
    } else if (kind == "l") {
      polylines.emplace_back();
      for (std::size_t k; in >> k;) polylines.back().push_back(k);
    } else {
      ADD_FAILURE() << "unexpected OBJ line: " << line;
    }
  }
  EXPECT_EQ(objects, sols.size());
  ASSERT_EQ(vs.size(), expected.size());
  for (std::size_t i = 0; i < vs.size(); ++i)
    EXPECT_LT(glm::length(vs[i] - expected[i]), 1e-7) << i;
  ASSERT_EQ(polylines.size(), sols.size());
  std::size_t next = 1;  // each polyline walks its own vertices in order
  for (std::size_t s = 0; s < sols.size(); ++s) {
    ASSERT_EQ(polylines[s].size(), sols[s].at("vertices").size() + 2);
    for (const std::size_t k : polylines[s]) EXPECT_EQ(k, next++);
  }
}

// A mirror ball under a point light and a quad light.
constexpr const char* kTwoLights = R"({
  "materials": {"chrome": {"type": "mirror"}},
  "objects": [{"name": "ball", "type": "sphere", "material": "chrome", "center": [0, 0, 1],
               "radius": 1}],
  "lights": [{"type": "point", "position": [0, 0, 5]},
             {"type": "quad", "corner": [0, 0, 4], "e1": [1, 0, 0], "e2": [0, 1, 0]}]
})";

TEST(CliConnect, LightSelectsTheTargetAndToOverridesIt) {
  const auto dir = test::scratch_dir();
  const auto two = dir / "two-lights.json";
  write_text(two, kTwoLights);
  const CliRun ambiguous = run("connect --scene " + quoted(two) + " --from 2,0,0");
  EXPECT_EQ(ambiguous.exit_code, 2);
  EXPECT_TRUE(contains(ambiguous.out, "--light")) << ambiguous.out;
  const Connected quad = connect(two, "--from 2,0,0 --light 1");
  ASSERT_EQ(quad.run.exit_code, 0) << quad.run.out;
  EXPECT_EQ(vec(quad.j.at("to")), glm::dvec3(0.5, 0.5, 4.0));  // the quad's centre
  ASSERT_GE(quad.j.at("solutions").size(), 1u);
  expect_physical(quad.j, 1e-6);
  const Connected point = connect(two, "--from 2,0,0 --light 0");
  ASSERT_EQ(point.run.exit_code, 0) << point.run.out;
  EXPECT_EQ(vec(point.j.at("to")), glm::dvec3(0.0, 0.0, 5.0));
  const CliRun out_of_range = run("connect --scene " + quoted(two) + " --from 2,0,0 --light 2");
  EXPECT_EQ(out_of_range.exit_code, 2);
  EXPECT_TRUE(contains(out_of_range.out, "--light 2: the scene has 2 lights (0 .. 1)"))
      << out_of_range.out;

  const Connected to = connect(scene("glass-sphere.json"), "--from 0.2,0.1,0 --to 0.1,-0.2,4");
  ASSERT_EQ(to.run.exit_code, 0) << to.run.out;
  EXPECT_EQ(vec(to.j.at("to")), glm::dvec3(0.1, -0.2, 4.0));
  ASSERT_GE(to.j.at("solutions").size(), 1u);
  expect_physical(to.j, 1e-6);
}

TEST(CliConnect, CastersRestrictTheObjects) {
  const Connected c =
      connect(scene("slab-mirror.json"), "--from 0,0.73,0 --bounces 3 --casters 'slab +y,slab -y'");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  ASSERT_GE(c.j.at("solutions").size(), 1u);
  for (const json& sol : c.j.at("solutions"))
    for (const json& v : sol.at("vertices")) {
      const std::string object = v.at("object");
      EXPECT_TRUE(object == "slab +y" || object == "slab -y") << object;
    }
  expect_physical(c.j, 1e-6);

  const CliRun unknown = run("connect --scene " + quoted(scene("slab-mirror.json")) +
                             " --from 0,0.73,0 --casters 'slab +y,nope'");
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_TRUE(contains(unknown.out, "--casters")) << unknown.out;
  EXPECT_TRUE(contains(unknown.out, "'nope'")) << unknown.out;
  // Only a diffuse object allowed: nothing specular left.
  const CliRun diffuse = run("connect --scene " + quoted(scene("slab-mirror.json")) +
                             " --from 0,0.73,0 --casters floor");
  EXPECT_EQ(diffuse.exit_code, 2);
  EXPECT_TRUE(contains(diffuse.out, "--casters: 'floor' names no specular object")) << diffuse.out;
}

TEST(CliConnect, UsageErrorsNameTheOption) {
  const std::string s = "--scene " + quoted(scene("glass-sphere.json"));
  const std::string ok = s + " --from 0.2,0.1,0";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--from 0,0,0", "--scene"},
      {s, "--from"},
      {s + " --from 1,2", "--from: '1,2'"},
      {s + " --from 1,2,3x", "--from"},
      {s + " --from nan,0,0", "--from"},
      {s + " --from 1e20,0,0", "--from: '1e20,0,0' is beyond +-1e15"},
      {ok + " --to 0,0,-1e16", "--to: '0,0,-1e16' is beyond"},
      {ok + " --to 1,2", "--to"},
      {ok + " --bounces 0", "--bounces: '0'"},
      {ok + " --bounces 2.5", "--bounces"},
      {ok + " --solver xx", "--solver: 'xx'"},
      {ok + " --seeds -1", "--seeds: '-1'"},
      {ok + " --seeds 0", "--seeds"},
      {ok + " --seed -5", "--seed"},
      {ok + " --tolerance 0", "--tolerance: '0'"},
      {ok + " --tolerance -1e-7", "--tolerance"},
      {ok + " --tolerance inf", "--tolerance"},
      {ok + " --loss foo", "--loss: 'foo'"},
      {ok + " --to 1,1,1 --light 0", "--to or --light"},
      {ok + " --light x", "--light"},
      {ok + " --bogus", "--bogus"},
      {ok + " extra", "unexpected argument"},
      {ok + " --bounces", "--bounces"},
      // A flag or option where a value belongs is not taken as the value.
      {ok + " --json --force", "--json"},
      {ok + " --obj --quiet", "--obj"},
      {ok + " --seeds --solver gd", "--seeds"},
  };
  for (const auto& [args, expected] : cases) {
    SCOPED_TRACE(args);
    const CliRun r = run("connect " + args);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_TRUE(contains(r.out, expected)) << r.out;
    EXPECT_FALSE(contains(r.out, " converged) in ")) << r.out;  // nothing was solved
  }
  EXPECT_FALSE(std::filesystem::exists("--force"));
  EXPECT_FALSE(std::filesystem::exists("--quiet"));
  const CliRun help = run("connect --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_TRUE(contains(help.out, "usage: speclink connect")) << help.out;
}

TEST(CliConnect, BadOrMissingSceneNamesTheFile) {
  const auto dir = test::scratch_dir();
  const auto bad = dir / "bad.json";
  write_text(bad, R"({"materials": {"glass": {"type": "dielectric"}},
    "objects": [{"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": -1}],
    "lights": [{"type": "point", "position": [0, 0, 5]}]})");
  const CliRun r = run("connect --scene " + quoted(bad) + " --from 0,0,0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.out, "bad.json: /objects/0/radius: expected a positive number, got -1"))
      << r.out;

  const auto syntax = dir / "syntax.json";
  write_text(syntax, "{\"objects\": [\n  {\"type\": \"sphere\",,}\n]}");
  const CliRun s = run("connect --scene " + quoted(syntax) + " --from 0,0,0");
  EXPECT_EQ(s.exit_code, 1);
  EXPECT_TRUE(contains(s.out, "syntax.json: line 2")) << s.out;

  const CliRun missing = run("connect --scene " + quoted(dir / "nope.json") + " --from 0,0,0");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(contains(missing.out, "nope.json")) << missing.out;
  EXPECT_TRUE(contains(missing.out, "no such file")) << missing.out;
}

TEST(CliConnect, SceneWithoutSpecularObjects) {
  const auto dir = test::scratch_dir();
  const auto diffuse = dir / "diffuse.json";
  write_text(diffuse, R"({"materials": {"chalk": {"type": "diffuse"}},
    "objects": [{"type": "sphere", "material": "chalk", "center": [0, 0, 1], "radius": 1}],
    "lights": [{"type": "point", "position": [0, 0, 5]}]})");
  const CliRun r = run("connect --scene " + quoted(diffuse) + " --from 0,0,0");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.out, "diffuse.json: no specular object (mirror or dielectric)")) << r.out;
}

TEST(CliConnect, RefusesToOverwriteWithoutForce) {
  const auto dir = test::scratch_dir();
  const std::string base =
      "connect --scene " + quoted(scene("glass-sphere.json")) + " --from 0.2,0.1,0 --quiet";
  for (const char* option : {"--json", "--obj"}) {
    SCOPED_TRACE(option);
    const auto out = dir / (std::string(option + 2) + ".out");
    write_text(out, "keep me\n");
    const CliRun refused = run(base + " " + option + " " + quoted(out));
    EXPECT_EQ(refused.exit_code, 1);
    EXPECT_TRUE(contains(refused.out, out.string() + " exists; pass --force")) << refused.out;
    EXPECT_EQ(read_text(out), "keep me\n");
    const CliRun forced = run(base + " " + option + " " + quoted(out) + " --force");
    ASSERT_EQ(forced.exit_code, 0) << forced.out;
    const std::string text = read_text(out);
    if (std::string(option) == "--json") {
      EXPECT_GE(json::parse(text).at("solutions").size(), 1u);
    } else {
      EXPECT_TRUE(text.starts_with("# speclink connect")) << text;
    }
    EXPECT_EQ(temp_files(dir), std::vector<std::string>{});
  }
  // Never over the scene itself, nor both outputs into one file, even with --force.
  const auto copy = dir / "scene.json";
  std::filesystem::copy_file(scene("glass-sphere.json"), copy);
  const std::string original = read_text(copy);
  const CliRun over_scene = run("connect --scene " + quoted(copy) + " --from 0.2,0.1,0 --json " +
                                quoted(copy) + " --force");
  EXPECT_EQ(over_scene.exit_code, 2);
  EXPECT_TRUE(contains(over_scene.out, "is the scene file")) << over_scene.out;
  EXPECT_EQ(read_text(copy), original);
  const CliRun same = run(base + " --json " + quoted(dir / "x") + " --obj " + quoted(dir / "x"));
  EXPECT_EQ(same.exit_code, 2);
  EXPECT_TRUE(contains(same.out, "--json and --obj")) << same.out;
}

TEST(CliConnect, OutputPathsAreCheckedBeforeTheSearch) {
  const auto dir = test::scratch_dir();
  const std::string base =
      "connect --scene " + quoted(scene("glass-sphere.json")) + " --from 0.2,0.1,0 --quiet";
  for (const char* option : {"--json", "--obj"}) {
    SCOPED_TRACE(option);
    const CliRun missing_dir = run(base + " " + option + " " + quoted(dir / "nope" / "o.json"));
    EXPECT_EQ(missing_dir.exit_code, 1);
    EXPECT_TRUE(contains(missing_dir.out, "o.json: cannot write (directory ")) << missing_dir.out;
    EXPECT_TRUE(contains(missing_dir.out, "does not exist)")) << missing_dir.out;
    EXPECT_FALSE(contains(missing_dir.out, "solution")) << missing_dir.out;  // no search ran
    const CliRun is_dir = run(base + " " + option + " " + quoted(dir) + " --force");
    EXPECT_EQ(is_dir.exit_code, 1);
    EXPECT_TRUE(contains(is_dir.out, dir.string() + " is a directory")) << is_dir.out;
    EXPECT_FALSE(contains(is_dir.out, "solution")) << is_dir.out;
  }
}

TEST(CliConnect, ToleranceIsAFractionOfTheSceneUpToATenth) {
  const std::string ok = "connect --scene " + quoted(scene("glass-sphere.json")) +
                         " --from 0.2,0.1,0 --quiet --tolerance ";
  for (const char* t : {"1e300", "0.2", "1"}) {
    SCOPED_TRACE(t);
    const CliRun r = run(ok + t);
    EXPECT_EQ(r.exit_code, 2) << r.out;
    EXPECT_TRUE(contains(r.out, "--tolerance: '" + std::string(t) + "' is not in (0, 0.1]"))
        << r.out;
    EXPECT_FALSE(contains(r.out, " converged) in ")) << r.out;
  }
  const CliRun tenth = run(ok + "0.1");
  EXPECT_EQ(tenth.exit_code, 0) << tenth.out;
}

TEST(CliConnect, HelpDescribesEveryOptionOfTheUsageLine) {
  const CliRun help = run("connect --help");
  ASSERT_EQ(help.exit_code, 0);
  const std::size_t options = help.out.find("\n  Finds");  // the usage lines end here
  ASSERT_NE(options, std::string::npos) << help.out;
  const std::string usage = help.out.substr(0, options), text = help.out.substr(options);
  for (std::size_t at = usage.find("[--"); at != std::string::npos; at = usage.find("[--", at)) {
    const std::size_t end = usage.find_first_of(" ]", at);
    const std::string option = usage.substr(at + 1, end - at - 1);
    at = end;
    if (option == "--bounces" || option == "--seeds") continue;  // in the paragraph
    EXPECT_TRUE(contains(text, "\n  " + option + " ")) << option << "\n" << help.out;
  }
  EXPECT_TRUE(contains(text, "\n  --quiet ")) << help.out;
}

// The command's defaults are a default-constructed SearchOptions' (but for --seeds, its own):
// `--help` states them, and a search without options uses them.
TEST(CliConnect, DefaultsAreTheLibrarys) {
  const SearchOptions d;
  const CliRun help = run("connect --help");
  ASSERT_EQ(help.exit_code, 0) << help.out;
  EXPECT_EQ(stated_default(help.out, "at most --bounces events"),
            std::to_string(d.solve.trace.max_events))
      << help.out;
  EXPECT_EQ(stated_default(help.out, "\n  --seed "), std::to_string(d.rng_seed)) << help.out;
  const std::string tolerance = stated_default(help.out, "\n  --tolerance ");
  ASSERT_FALSE(tolerance.empty()) << help.out;
  EXPECT_EQ(std::stod(tolerance), d.solve.tolerance) << help.out;
  EXPECT_EQ(marked_choice(help.out, "--solver"), to_string(d.solve.solver)) << help.out;
  EXPECT_EQ(marked_choice(help.out, "--loss"),
            d.solve.trace.loss == LossKind::kLastSegment ? "last" : "min")
      << help.out;
  // More seeds than a search of the renderer's (SearchOptions::seeds): one search, all listed.
  EXPECT_EQ(stated_default(help.out, "--seeds random seeds"), "64") << help.out;
  // The command only has --no-tir and --fresnel.
  EXPECT_TRUE(d.solve.trace.allow_tir);
  EXPECT_FALSE(d.fresnel);

  const Connected c = connect(scene("glass-sphere.json"), "--from 0.2,0.1,0");
  ASSERT_EQ(c.run.exit_code, 0) << c.run.out;
  EXPECT_EQ(c.j.at("bounces"), d.solve.trace.max_events);
  EXPECT_EQ(c.j.at("solver"), to_string(d.solve.solver));
  EXPECT_EQ(c.j.at("tolerance"), d.solve.tolerance);
  EXPECT_EQ(c.j.at("fresnel"), d.fresnel);
  EXPECT_EQ(c.j.at("stats").at("seeds"), 64 * d.solve.trace.max_events);
}

TEST(CliConnect, CountsAreSingularOrPlural) {
  const auto dir = test::scratch_dir();
  const CliRun one = run("connect --scene " + quoted(scene("mirror-ring.json")) +
                         " --from 0.2,0.1,0 --bounces 1 --seeds 1 --quiet");
  ASSERT_EQ(one.exit_code, 0) << one.out;
  EXPECT_TRUE(contains(one.out, " from 1 seed (all for 1 event; ")) << one.out;
  EXPECT_FALSE(contains(one.out, "1 .. 1 events")) << one.out;
  const CliRun two =
      run("connect --scene " + quoted(scene("glass-sphere.json")) + " --from 0.2,0.1,0 --quiet");
  ASSERT_EQ(two.exit_code, 0) << two.out;
  EXPECT_TRUE(contains(two.out, "2 solutions from 128 seeds (64 for each of 1 .. 2 events; "))
      << two.out;
  // No light: --to is needed, and --light has nothing to pick.
  const auto dark = dir / "dark.json";
  write_text(dark, R"({
  "materials": {"chrome": {"type": "mirror"}},
  "objects": [{"name": "ball", "type": "sphere", "material": "chrome", "center": [0, 0, 1],
               "radius": 1}]
})");
  const CliRun none = run("connect --scene " + quoted(dark) + " --from 2,0,0");
  EXPECT_EQ(none.exit_code, 2);
  EXPECT_TRUE(contains(none.out, "--to x,y,z is required: the scene has no light")) << none.out;
  const std::string error = none.out.substr(none.out.find("speclink connect: "));
  EXPECT_FALSE(contains(error, "0 lights")) << none.out;
  EXPECT_FALSE(contains(error, "--light N")) << none.out;
  const CliRun pick = run("connect --scene " + quoted(dark) + " --from 2,0,0 --light 0");
  EXPECT_EQ(pick.exit_code, 2);
  EXPECT_TRUE(contains(pick.out, "--light 0: the scene has no light; give --to x,y,z")) << pick.out;
}

}  // namespace
}  // namespace speclink
