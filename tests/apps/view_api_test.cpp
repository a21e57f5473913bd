// speclink view's JSON API (apps/speclink/view/api.h) without the HTTP server: solve requests
// parsed, validated and bounded (every malformed or hostile body an ApiError 400 naming what is
// wrong), the scene's geometry for drawing within its limits, and the answers of a solve on a
// closed-form case (the plane mirror's image point).
#include "view/api.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

#include "speclink/geometry/splat_cloud.h"

namespace speclink::view {
namespace {

using nlohmann::json;

glm::dvec3 vec(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

Defaults some_defaults() {
  Defaults d;
  d.from = {-1, 0.3, 1};
  d.to = {0.8, -0.2, 2};
  d.bounces = 2;
  d.seeds = 64;
  return d;
}

// The ApiError a body gives: its status and message (status 0 when it parses).
struct Refusal {
  int status = 0;
  std::string message;
};
Refusal refusal(const std::string& body, const Limits& limits = {}) {
  try {
    parse_solve_request(body, some_defaults(), limits);
  } catch (const ApiError& e) {
    return {e.status(), e.what()};
  }
  return {};
}

TEST(ViewApi, SolveRequestTakesItsValuesOrTheDefaults) {
  const Limits limits;
  const SolveRequest d = parse_solve_request("{}", some_defaults(), limits);
  EXPECT_EQ(d.from, glm::dvec3(-1, 0.3, 1));
  EXPECT_EQ(d.to, glm::dvec3(0.8, -0.2, 2));
  EXPECT_EQ(d.options.solve.trace.max_events, 2);
  EXPECT_EQ(d.options.seeds, 64);
  const SearchOptions plain;
  EXPECT_EQ(d.options.rng_seed, plain.rng_seed);
  EXPECT_EQ(d.options.solve.solver, SolverKind::kLm);
  EXPECT_EQ(d.options.solve.tolerance, plain.solve.tolerance);
  EXPECT_FALSE(d.options.fresnel);
  EXPECT_TRUE(d.iterates);
  EXPECT_TRUE(d.options.record_iterates);
  EXPECT_EQ(d.options.time_limit, limits.time_limit);

  const SolveRequest r = parse_solve_request(
      R"({"from": [1, 2, 3.5], "to": [-4, 5e-3, 6], "bounces": 3, "seeds": 10, "seed": 7,
          "solver": "gd", "tolerance": 1e-5, "fresnel": true, "iterates": false})",
      some_defaults(), limits);
  EXPECT_EQ(r.from, glm::dvec3(1, 2, 3.5));
  EXPECT_EQ(r.to, glm::dvec3(-4, 5e-3, 6));
  EXPECT_EQ(r.options.solve.trace.max_events, 3);
  EXPECT_EQ(r.options.seeds, 10);
  EXPECT_EQ(r.options.rng_seed, 7u);
  EXPECT_EQ(r.options.solve.solver, SolverKind::kGd);
  EXPECT_EQ(r.options.solve.tolerance, 1e-5);
  EXPECT_TRUE(r.options.fresnel);
  EXPECT_FALSE(r.iterates);
  EXPECT_FALSE(r.options.record_iterates);
}

TEST(ViewApi, MalformedAndHostileRequestsAreRefusedWithAMessage) {
  const struct {
    std::string body, message;
  } cases[] = {
      {"", "malformed JSON"},
      {"{\"from\": [1, 2, 3]", "malformed JSON"},
      {"{\"from\": [NaN, 0, 0]}", "malformed JSON"},
      {"[1, 2, 3]", "expected a JSON object"},
      {"\"from\"", "expected a JSON object"},
      {R"({"form": [0, 0, 0]})", "unknown key 'form'"},
      {R"({"from": [0, 0, 0], "seeds": 2, "from": [1, 1, 1]})", "duplicate key 'from'"},
      {R"({"from": "0,0,0"})", "from: expected [x, y, z]"},
      {R"({"from": [0, 0]})", "from: expected [x, y, z]"},
      {R"({"to": [0, 0, "1"]})", "to: expected three numbers"},
      {R"({"to": [0, 0, 1e999]})", "number overflow parsing '1e999'"},
      {R"({"from": [1e20, 0, 0]})", "from: beyond +-1e15"},
      {R"({"bounces": 0})", "bounces: 0 is not in [1, 8]"},
      {R"({"bounces": 9})", "bounces: 9 is not in [1, 8]"},
      {R"({"bounces": 1.5})", "bounces: expected a whole number"},
      {R"({"bounces": "2"})", "bounces: expected a whole number"},
      {R"({"seeds": -3})", "seeds: -3 is not in [1, 1024]"},
      {R"({"seeds": 1e12})", "seeds: expected a whole number"},
      {R"({"seeds": 18446744073709551615})", "seeds: 18446744073709551615 is not in"},
      {R"({"seeds": 99999999999999999999999})", "seeds: expected a whole number"},
      {R"({"seed": -1})", "seed: -1 is not in"},
      {R"({"solver": "newton"})", "solver: expected one of lm, gd (a string)"},
      {R"({"solver": 1})", "solver: expected one of lm, gd (a string)"},
      {R"({"tolerance": 0})", "tolerance: expected a number in (0, 0.1]"},
      {R"({"tolerance": 0.5})", "tolerance: expected a number in (0, 0.1]"},
      {R"({"tolerance": "1e-7"})", "tolerance: expected a number in (0, 0.1]"},
      {R"({"fresnel": 1})", "fresnel: expected true or false"},
      {R"({"iterates": null})", "iterates: expected true or false"},
      {std::string(100000, '[') + std::string(100000, ']'), "nested deeper than 8"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.body.substr(0, 60));
    const Refusal r = refusal(c.body);
    EXPECT_EQ(r.status, 400);
    EXPECT_NE(r.message.find(c.message), std::string::npos) << r.message;
  }
  // Brackets inside strings are not nesting (and the key is still unknown).
  const Refusal in_string = refusal(R"({"[[[[[[[[[[[[": 1})");
  EXPECT_NE(in_string.message.find("unknown key"), std::string::npos) << in_string.message;
  // The limits are the caller's.
  Limits small;
  small.max_seeds = 5;
  EXPECT_EQ(refusal(R"({"seeds": 5})", small).status, 0);
  EXPECT_NE(refusal(R"({"seeds": 6})", small).message.find("not in [1, 5]"), std::string::npos);
}

World mirror_plane_world() {
  World w;
  const auto m = w.add_material({Material::Kind::kMirror, glm::dvec3(1.0), 1.0, "m"});
  w.add(AnalyticShape::quad({-10, -10, 0}, {20, 0, 0}, {0, 20, 0}), m, "mirror");
  w.commit();
  return w;
}

TEST(ViewApi, SolveAnswersTheImagePointsPathWithItsIterates) {
  const World w = mirror_plane_world();
  Limits limits;
  limits.max_iterates = 2;
  SolveRequest r = parse_solve_request(R"({"bounces": 1, "seeds": 16})", some_defaults(), limits);
  const json a = json::parse(solve_json(w, r, limits));
  const glm::dvec3 x0(-1, 0.3, 1), s(0.8, -0.2, 2), image(0.8, -0.2, -2);
  EXPECT_EQ(vec(a["from"]), x0);
  EXPECT_EQ(vec(a["to"]), s);
  ASSERT_EQ(a["solutions"].size(), 1u);
  const json& sol = a["solutions"][0];
  EXPECT_EQ(sol["signature"], "mirror:reflect");
  ASSERT_EQ(sol["vertices"].size(), 1u);
  const glm::dvec3 p = vec(sol["vertices"][0]["position"]);
  const double t = x0.z / (x0.z - image.z);
  EXPECT_LT(glm::length(p - (x0 + t * (image - x0))), 1e-9);
  EXPECT_EQ(vec(sol["vertices"][0]["normal"]), glm::dvec3(0, 0, 1));
  EXPECT_EQ(sol["vertices"][0]["event"], "reflect");
  EXPECT_LE(sol["residual"].get<double>(), 1e-7 * w.scale());
  // Thinned to the limit, the first (the seed's) and the last (the solution's) kept.
  const json& iterates = sol["iterates"];
  ASSERT_EQ(iterates.size(), std::min<std::size_t>(2, sol["iterate_count"].get<std::size_t>()));
  ASSERT_GE(sol["iterate_count"].get<int>(), 2);
  EXPECT_EQ(sol["iterate_count"].get<int>(), sol["iterations"].get<int>() + 1);
  EXPECT_EQ(vec(iterates[1][0]), x0);
  EXPECT_EQ(vec(iterates[1][1]), p);
  const json& st = a["stats"];
  EXPECT_EQ(st["seeds"], 16);
  EXPECT_EQ(st["failed"].get<int>(), 16 - st["converged"].get<int>());
  EXPECT_FALSE(st["timed_out"].get<bool>());

  r.iterates = r.options.record_iterates = false;
  const json b = json::parse(solve_json(w, r, limits));
  ASSERT_EQ(b["solutions"].size(), 1u);
  EXPECT_TRUE(b["solutions"][0]["iterates"].empty());
  EXPECT_EQ(vec(b["solutions"][0]["vertices"][0]["position"]), p);
}

// The default start point is the floor straight below the scene's centre (the lowest surface
// there), not the bounds' bottom a rounding margin below it; the bottom where nothing is there.
TEST(ViewApi, DefaultStartIsOnTheFloorBelowTheCentre) {
  World w;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  w.add(AnalyticShape::quad({-2, -2, 0}, {4, 0, 0}, {0, 4, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 1}, 0.5), glass, "ball");
  w.commit();
  const Defaults d = scene_defaults(w, 64);
  EXPECT_LT(w.bounds().min.z, 0.0);
  EXPECT_NEAR(d.from.x, 0.0, 1e-12);
  EXPECT_NEAR(d.from.y, 0.0, 1e-12);
  EXPECT_NEAR(d.from.z, 0.0, 1e-12);
  World ball_only;
  ball_only.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  ball_only.add(AnalyticShape::sphere({3, 0, 1}, 0.5), 0, "ball");
  ball_only.add(AnalyticShape::sphere({-3, 0, 1}, 0.5), 0, "other");
  ball_only.commit();
  EXPECT_EQ(scene_defaults(ball_only, 64).from, glm::dvec3(0, 0, ball_only.bounds().min.z));
}

TEST(ViewApi, SceneHoldsEveryObjectWithinTheLimits) {
  World w;
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::sphere({1, 2, 3}, 0.5), glass, "ball");
  TriangleMesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}, {9, 9, 9}};  // one unused
  mesh.triangles = {{0, 1, 2}, {1, 3, 2}};
  w.add(mesh, glass, "tris");
  std::vector<glm::dvec3> c, n;
  for (int i = 0; i < 50; ++i) {
    c.push_back({0.1 * i, 0.05 * (i % 3), 1.0});
    n.push_back({0, 0, 1});
  }
  w.add(SplatCloud::build_with_radii(c, n, {}, std::vector<double>(c.size(), 0.2)), glass, "cloud");
  Light l;
  l.position = {0, 0, 5};
  w.add_light(l);
  w.commit();
  Limits limits;
  limits.max_points = 10;
  limits.analytic_segments = 16;
  const Defaults d = scene_defaults(w, 64);
  EXPECT_EQ(d.to, glm::dvec3(0, 0, 5));
  EXPECT_EQ(d.from.z, w.bounds().min.z);
  const json s = json::parse(scene_json(w, "test.json", d, limits));
  EXPECT_EQ(s["name"], "test.json");
  EXPECT_EQ(s["scale"].get<double>(), w.scale());
  ASSERT_EQ(s["objects"].size(), 3u);
  const json& ball = s["objects"][0];
  EXPECT_EQ(ball["backend"], "analytic");
  EXPECT_EQ(ball["material"]["kind"], "dielectric");
  const json& bp = ball["positions"];
  ASSERT_GT(bp.size(), 30u);
  for (std::size_t i = 0; i < bp.size(); i += 3)
    EXPECT_NEAR(glm::length(glm::dvec3(bp[i], bp[i + 1], bp[i + 2]) - glm::dvec3(1, 2, 3)), 0.5,
                1e-12);
  for (const json& index : ball["triangles"]) EXPECT_LT(index.get<std::size_t>(), bp.size() / 3);
  const json& tris = s["objects"][1];
  EXPECT_EQ(tris["backend"], "mesh");
  EXPECT_EQ(tris["triangles"], json({0, 1, 2, 1, 3, 2}));
  EXPECT_EQ(tris["positions"].size(), 12u);  // the unused vertex left out
  const json& cloud = s["objects"][2];
  EXPECT_EQ(cloud["backend"], "cloud");
  EXPECT_FALSE(cloud.contains("triangles"));
  EXPECT_EQ(cloud["point_count"], 50);
  EXPECT_EQ(cloud["points_drawn"], 10);
  ASSERT_EQ(cloud["positions"].size(), 30u);
  // Evenly thinned, in the cloud's own order: its first and last splat kept.
  const std::span<const glm::dvec3> centres = w.geometry(2).points;
  EXPECT_EQ(glm::dvec3(cloud["positions"][0], cloud["positions"][1], cloud["positions"][2]),
            centres.front());
  EXPECT_EQ(glm::dvec3(cloud["positions"][27], cloud["positions"][28], cloud["positions"][29]),
            centres.back());
  ASSERT_EQ(s["lights"].size(), 1u);
  EXPECT_EQ(vec(s["lights"][0]["centre"]), glm::dvec3(0, 0, 5));
  EXPECT_EQ(vec(s["defaults"]["from"]), d.from);
  EXPECT_EQ(s["limits"]["max_bounces"], limits.max_bounces);
}

TEST(ViewApi, ErrorsAreJsonEvenForInvalidText) {
  EXPECT_EQ(json::parse(error_json("no such page: /x"))["error"], "no such page: /x");
  EXPECT_NO_THROW(json::parse(error_json(std::string("bad \xff byte"))));
}

}  // namespace
}  // namespace speclink::view
