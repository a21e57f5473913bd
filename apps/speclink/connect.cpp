// speclink connect --scene S.json --from x,y,z [--to x,y,z]: specular connections from a point
// to a target through the scene's mirrors and glass (docs/method.md sections 1 and 2).
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "load_scene.h"
#include "option_table.h"
#include "speclink/connect/search.h"

namespace speclink::cli {
namespace {

// {name}: the defaults, filled in by usage().
constexpr std::string_view kUsageTemplate =
    "usage: speclink connect --scene S.json --from x,y,z [--to x,y,z | --light N]\n"
    "                        [--bounces K] [--solver lm|gd] [--seeds N] [--seed S]\n"
    "                        [--tolerance T] [--loss last|min] [--no-tir] [--fresnel]\n"
    "                        [--casters A,B]\n"
    "                        [--json OUT] [--obj OUT] [--force] [--quiet]\n"
    "  Finds initial directions at --from whose specular path (reflections, refractions,\n"
    "  total internal reflection; at most --bounces events, default {bounces}) passes through the\n"
    "  target, from --seeds random seeds (default {seeds}) aimed at the specular objects for each\n"
    "  number of events 1 .. K (a path ends at the target, whatever lies beyond it), and\n"
    "  prints the distinct solutions: objects and events, vertices, residual, iterations.\n"
    "  --to        the target point (default: the position of the scene's only light)\n"
    "  --light N   the target is light N's position / centre (0-based, file order)\n"
    "  --solver    {solver} (default: Gauss-Newton in a trust region, each step first aimed at\n"
    "              the solution with every surface replaced by its osculating quadric) or gd\n"
    "              (the thesis's descent)\n"
    "  --seed S    random number seed for the seed directions (default {seed})\n"
    "  --tolerance converged when |residual| <= T x the scene's diagonal, 0 < T <= 0.1\n"
    "              (default {tolerance})\n"
    "  --loss      {loss} (default: the last segment's closest point) or min (the closest of\n"
    "              all segments, docs/method.md section 1.2)\n"
    "  --no-tir    total internal reflection ends a path instead of reflecting it\n"
    "  --fresnel   also the paths that reflect off glass where it could refract (Fresnel\n"
    "              reflection; event 'fresnel-reflect'): a search for every subset of the\n"
    "              events that reflect\n"
    "  --casters   only these objects (names, comma-separated) may carry specular vertices\n"
    "  --json OUT  write the solutions and statistics as JSON\n"
    "  --obj OUT   write each solution as a polyline (x0, vertices, target) to view beside\n"
    "              the scene\n"
    "  --force     overwrite existing output files\n"
    "  --quiet     leave out the scene summary and the 'wrote' lines (solutions still print)\n";

constexpr double kMaxTolerance = 0.1;

// More than SearchOptions::seeds (16, per search of the renderer's many): the command runs one
// search and lists every distinct solution, so it spends more seeds to miss fewer of them.
constexpr int kSeeds = 64;

// The usage text with the defaults of a default-constructed SearchOptions (and kSeeds).
std::string usage() {
  const SearchOptions d;
  return fill(kUsageTemplate, {{"bounces", std::to_string(d.solve.trace.max_events)},
                               {"seeds", std::to_string(kSeeds)},
                               {"solver", std::string(to_string(d.solve.solver))},
                               {"seed", std::to_string(d.rng_seed)},
                               {"tolerance", format_number(d.solve.tolerance)},
                               {"loss", std::string(to_string(d.solve.trace.loss))}});
}

// "1 light", "2 lights", "no light" (when `none` is given).
std::string count_of(std::size_t n, std::string_view one, std::string_view none = {}) {
  if (n == 0 && !none.empty()) return std::string(none);
  return std::to_string(n) + " " + std::string(one) + (n == 1 ? "" : "s");
}

nlohmann::json json_vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

}  // namespace

int run_connect(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  // Every option absent takes its value from `d` (or kSeeds).
  const SearchOptions d;
  // Flags first, so that `--json --force` is a missing value, not an output named "--force".
  const bool no_tir = args.flag("--no-tir");
  const bool fresnel = args.flag("--fresnel");
  const bool force = args.flag("--force");
  const bool quiet = args.flag("--quiet");
  const std::string scene_path = args.option("--scene");
  const std::string from = args.option("--from");
  const std::string to = args.option("--to");
  const std::string light = args.option("--light");
  const std::string bounces = args.option("--bounces", std::to_string(d.solve.trace.max_events));
  const std::string solver = args.option("--solver", to_string(d.solve.solver));
  const std::string seeds = args.option("--seeds", std::to_string(kSeeds));
  const std::string seed = args.option("--seed", std::to_string(d.rng_seed));
  const std::string tolerance = args.option("--tolerance", format_number(d.solve.tolerance));
  const std::string loss = args.option("--loss", to_string(d.solve.trace.loss));
  const std::string casters = args.option("--casters");
  const std::string json_out = args.option("--json");
  const std::string obj_out = args.option("--obj");
  if (!args.positionals("connect").empty())
    throw UsageError("unexpected argument (see speclink connect --help)");
  if (scene_path.empty()) throw UsageError("--scene S.json is required\n" + usage());
  if (from.empty()) throw UsageError("--from x,y,z is required\n" + usage());
  if (!to.empty() && !light.empty()) throw UsageError("give --to or --light, not both");

  SearchOptions options;
  const glm::dvec3 x0 = parse_point("--from", from);
  // Checked before the (possibly long) scene load; the light's index against the scene after.
  const glm::dvec3 to_point = to.empty() ? glm::dvec3(0.0) : parse_point("--to", to);
  const std::size_t light_index =
      light.empty() ? 0 : std::size_t(parse_int("--light", light, 0, 1'000'000));
  options.solve.trace.max_events = int(parse_int("--bounces", bounces, 1, 64));
  options.solve.solver = OptionTable::parse_choice<SolverKind>("--solver", solver);
  options.seeds = int(parse_int("--seeds", seeds, 1, 10'000'000));
  options.rng_seed = std::uint64_t(parse_int("--seed", seed, 0, 0x7fffffffffffffffL));
  // Relative to the scene's diagonal: beyond a tenth of it every seed would "converge".
  options.solve.tolerance = parse_positive("--tolerance", tolerance);
  if (options.solve.tolerance > kMaxTolerance)
    throw UsageError("--tolerance: '" + tolerance +
                     "' is not in (0, 0.1] (a fraction of the scene's diagonal)");
  options.solve.trace.loss = OptionTable::parse_choice<LossKind>("--loss", loss);
  if (no_tir) options.solve.trace.allow_tir = false;
  if (fresnel) options.fresnel = true;
  if (!json_out.empty()) check_output(json_out, scene_path, force);
  if (!obj_out.empty()) check_output(obj_out, scene_path, force);
  if (!json_out.empty() && !obj_out.empty() && same_file(json_out, obj_out))
    throw UsageError("--json and --obj name the same file");

  const LoadedScene loaded = load_scene_reporting(scene_path, quiet);
  const World& world = loaded.world;

  glm::dvec3 target;
  if (!to.empty()) {
    target = to_point;
  } else {
    const auto& lights = world.lights();
    const std::size_t index = light_index;
    if (!light.empty()) {
      if (index >= lights.size())
        throw UsageError("--light " + light + ": the scene has " +
                         count_of(lights.size(), "light", "no light") +
                         (lights.empty() ? "; give --to x,y,z"
                                         : " (0 .. " + std::to_string(lights.size() - 1) + ")"));
    } else if (lights.empty()) {
      throw UsageError("--to x,y,z is required: the scene has no light");
    } else if (lights.size() != 1) {
      throw UsageError("--to x,y,z is required: the scene has " + count_of(lights.size(), "light") +
                       " (or pick one with --light N)");
    }
    const Light& l = lights[index];
    target = l.centre();
  }

  std::vector<std::uint8_t> allowed;
  if (!casters.empty()) {
    allowed.assign(world.object_count(), 0);
    std::size_t start = 0;
    while (start <= casters.size()) {
      const std::size_t comma = std::min(casters.find(',', start), casters.size());
      const std::string name = casters.substr(start, comma - start);
      bool found = false;
      for (std::uint32_t id = 0; id < world.object_count(); ++id)
        if (world.object(id).name == name) allowed[id] = 1, found = true;
      if (!found) throw UsageError("--casters: the scene has no object named '" + name + "'");
      start = comma + 1;
    }
    options.solve.trace.allowed_objects = allowed;
  }
  if (default_casters(world, options.solve.trace).empty())
    throw Error(scene_path + ": no specular object (mirror or dielectric) to connect through");

  SpecularTracer tracer(world);
  const SearchResult result = find_connections(tracer, x0, target, options);
  const SearchStats& st = result.stats;
  const int k = options.solve.trace.max_events;
  const std::string per_count =
      k == 1 ? "all for 1 event"
             : std::to_string(options.seeds) + " for each of 1 .. " + std::to_string(k) + " events";
  std::printf(
      "%s from %s (%s; %d reached a caster, %d converged) in %.2f ms, %s, tolerance %.1e "
      "x %.3g\n",
      count_of(result.solutions.size(), "solution").c_str(),
      count_of(std::size_t(st.seeds), "seed").c_str(), per_count.c_str(), st.seeds_on_caster,
      st.converged, 1e3 * st.seconds, std::string(to_string(options.solve.solver)).c_str(),
      options.solve.tolerance, world.scale());
  nlohmann::json j_solutions = nlohmann::json::array();
  std::string obj = "# speclink connect: one polyline per solution, x0 -> vertices -> target\n";
  std::size_t obj_vertices = 0;
  for (std::size_t i = 0; i < result.solutions.size(); ++i) {
    const Solution& sol = result.solutions[i];
    const Connection& c = sol.connection;
    std::string signature;
    for (const PathVertex& v : c.vertices) {
      if (!signature.empty()) signature += " -> ";
      signature += object_name(world, v.object_id) + ":" + std::string(to_string(v.event));
    }
    const double g = c.jacobian_det != 0.0 ? 1.0 / std::abs(c.jacobian_det) : 0.0;
    std::printf("solution %zu: %s\n", i + 1, signature.c_str());
    std::printf("  direction (%.9f, %.9f, %.9f), found by %d of %d converged seed%s\n",
                c.direction.x, c.direction.y, c.direction.z, sol.found, st.converged,
                st.converged == 1 ? "" : "s");
    for (const PathVertex& v : c.vertices)
      std::printf("  vertex (%.9g, %.9g, %.9g) on %s, normal (%.6f, %.6f, %.6f)\n", v.p.x, v.p.y,
                  v.p.z, object_name(world, v.object_id).c_str(), v.n.x, v.n.y, v.n.z);
    std::printf(
        "  residual %.3g (%.2g of the scene size), %s (%s), geometry term "
        "1/|det J_perp| = %.6g per steradian\n",
        c.residual, c.residual / c.length_scale, count_of(c.iterations, "iteration").c_str(),
        count_of(c.evaluations, "trace").c_str(), g);
    nlohmann::json jv = nlohmann::json::array();
    for (const PathVertex& v : c.vertices)
      jv.push_back({{"position", json_vec(v.p)},
                    {"normal", json_vec(v.n)},
                    {"object", object_name(world, v.object_id)},
                    {"object_id", v.object_id},
                    {"primitive", v.prim_id},
                    {"event", to_string(v.event)}});
    j_solutions.push_back({{"signature", signature},
                           {"direction", json_vec(c.direction)},
                           {"vertices", jv},
                           {"residual", c.residual},
                           {"residual_relative", c.residual / c.length_scale},
                           {"iterations", c.iterations},
                           {"evaluations", c.evaluations},
                           {"found", sol.found},
                           {"jacobian_det", c.jacobian_det},
                           {"final_direction", json_vec(c.final_dir)}});
    obj.append("o solution_").append(std::to_string(i + 1)).append("\n");
    const auto add_v = [&](const glm::dvec3& p) {
      char line[128];
      std::snprintf(line, sizeof line, "v %.9g %.9g %.9g\n", p.x, p.y, p.z);
      obj += line;
    };
    add_v(x0);
    for (const PathVertex& v : c.vertices) add_v(v.p);
    add_v(target);
    obj += "l";
    for (std::size_t idx = 0; idx < c.vertices.size() + 2; ++idx)
      obj.append(" ").append(std::to_string(obj_vertices + idx + 1));
    obj += "\n";
    obj_vertices += c.vertices.size() + 2;
  }
  if (!json_out.empty()) {
    const nlohmann::json j = {{"scene", scene_path},
                              {"from", json_vec(x0)},
                              {"to", json_vec(target)},
                              {"solver", to_string(options.solve.solver)},
                              {"bounces", options.solve.trace.max_events},
                              {"fresnel", options.fresnel},
                              {"tolerance", options.solve.tolerance},
                              {"length_scale", world.scale()},
                              {"stats",
                               {{"seeds", st.seeds},
                                {"seeds_on_caster", st.seeds_on_caster},
                                {"converged", st.converged},
                                {"iterations", st.iterations},
                                {"evaluations", st.evaluations},
                                {"ray_casts", st.ray_casts},
                                {"seconds", st.seconds}}},
                              {"solutions", j_solutions}};
    write_text_atomically(json_out, j.dump(2) + "\n");
    if (!quiet) std::printf("wrote %s\n", json_out.c_str());
  }
  if (!obj_out.empty()) {
    write_text_atomically(obj_out, obj);
    if (!quiet) std::printf("wrote %s\n", obj_out.c_str());
  }
  return 0;
}

}  // namespace speclink::cli
