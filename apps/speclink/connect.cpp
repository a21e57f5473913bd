// speclink connect --scene S.json --from x,y,z [--to x,y,z]: specular connections from a point
// to a target through the scene's mirrors and glass (docs/method.md sections 1 and 2).
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "load_scene.h"
#include "option_table.h"
#include "speclink/connect/search.h"

namespace speclink::cli {
namespace {

constexpr double kMaxTolerance = 0.1;

constexpr int kSeeds = kConnectSeeds;

// The command's own settings beside SearchOptions.
struct CommandOptions {
  std::string scene, casters, json, obj;
  std::optional<glm::dvec3> from, to;
  std::optional<std::size_t> light;
  std::string light_text;  // as given, for messages
  bool force = false, quiet = false;
};

// Every option, once: name, help, parser and the field it sets in `o` or `c`, whose value there
// is the default the help states.
OptionTable option_table(SearchOptions& o, CommandOptions& c) {
  OptionTable t;
  t.text("--scene", "S.json", &c.scene, "the scene file (docs/scene-format.md)", true);
  t.add(
      "--from", "x,y,z", "the start point of the paths",
      [&c](const std::string& s) { c.from = parse_position("--from", s); },
      [] { return std::string(); });
  t.require_previous();
  t.add(
      "--to", "x,y,z", "the target point (default: the position of the scene's only light)",
      [&c](const std::string& s) { c.to = parse_position("--to", s); },
      [] { return std::string(); });
  t.add(
      "--light", "N", "the target is light N's position / centre (0-based, file order)",
      [&c](const std::string& s) {
        c.light = std::size_t(parse_int("--light", s, 0, 1'000'000));
        c.light_text = s;
      },
      [] { return std::string(); });
  t.join_previous(" | ");
  t.integer("--bounces", "K", &o.solve.trace.max_events, 1, 64,
            "specular events at most (default {default})");
  t.choice("--solver", &o.solve.solver,
           "{default} (default: Gauss-Newton in a trust region, each step first aimed at the "
           "solution with every surface replaced by its osculating quadric) or gd (the thesis's "
           "descent)");
  t.integer("--seeds", "N", &o.seeds, 1, 10'000'000,
            "random seed directions per number of events (default {default})");
  t.integer("--seed", "S", &o.rng_seed, 0, 0x7fffffffffffffffL,
            "random number seed for the seed directions (default {default})");
  t.add(
      "--tolerance", "T",
      "converged when |residual| <= T x the scene's diagonal, 0 < T <= 0.1 (default {default})",
      [&o](const std::string& s) {
        // Relative to the scene's diagonal: beyond a tenth of it every seed would "converge".
        o.solve.tolerance = parse_positive("--tolerance", s);
        if (o.solve.tolerance > kMaxTolerance)
          throw UsageError("--tolerance: '" + s +
                           "' is not in (0, 0.1] (a fraction of the scene's diagonal)");
      },
      [&o] { return format_number(o.solve.tolerance); });
  t.choice("--loss", &o.solve.trace.loss,
           "{default} (default: the last segment's closest point) or min (the closest of all "
           "segments, docs/method.md section 1.2)");
  t.flag("--no-tir", &o.solve.trace.allow_tir,
         "total internal reflection ends a path instead of reflecting it", false);
  t.flag("--fresnel", &o.fresnel,
         "also the paths that reflect off glass where it could refract (Fresnel reflection; "
         "event 'fresnel-reflect'): a search for every subset of the events that reflect");
  t.text("--casters", "A,B", &c.casters,
         "only these objects (names, comma-separated) may carry specular vertices");
  t.text("--json", "OUT", &c.json, "write the solutions and statistics as JSON");
  t.text("--obj", "OUT", &c.obj,
         "write each solution as a polyline (x0, vertices, target) to view beside the scene");
  t.flag("--force", &c.force, "overwrite existing output files");
  t.flag("--quiet", &c.quiet,
         "leave out the scene summary and the 'wrote' lines (solutions still print)");
  return t;
}

SearchOptions command_defaults() {
  SearchOptions o;
  o.seeds = kSeeds;
  return o;
}

// The usage text with the defaults of a default-constructed SearchOptions (and kSeeds).
std::string usage() {
  SearchOptions o = command_defaults();
  CommandOptions c;
  const std::string description =
      "Finds initial directions at --from whose specular path (reflections, refractions, total "
      "internal reflection; at most --bounces events, default " +
      std::to_string(o.solve.trace.max_events) + ") passes through the target, from --seeds " +
      "random seeds (default " + std::to_string(o.seeds) +
      ") aimed at the specular objects for each number of events 1 .. K (a path ends at the "
      "target, whatever lies beyond it), and prints the distinct solutions: objects and events, "
      "vertices, residual, iterations.";
  return option_table(o, c).usage("connect", "", description);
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
  SearchOptions options = command_defaults();
  CommandOptions command;
  option_table(options, command).parse(args);
  if (!args.positionals("connect").empty())
    throw UsageError("unexpected argument (see speclink connect --help)");
  if (command.scene.empty()) throw UsageError("--scene S.json is required\n" + usage());
  if (!command.from) throw UsageError("--from x,y,z is required\n" + usage());
  if (command.to && command.light) throw UsageError("give --to or --light, not both");
  const std::string& scene_path = command.scene;
  const std::string& json_out = command.json;
  const std::string& obj_out = command.obj;
  const std::string& casters = command.casters;
  const std::string& light = command.light_text;
  const bool force = command.force, quiet = command.quiet;
  const glm::dvec3 x0 = *command.from;
  if (!json_out.empty()) check_output(json_out, scene_path, force);
  if (!obj_out.empty()) check_output(obj_out, scene_path, force);
  if (!json_out.empty() && !obj_out.empty() && same_file(json_out, obj_out))
    throw UsageError("--json and --obj name the same file");

  const LoadedScene loaded = load_scene_reporting(scene_path, quiet);
  const World& world = loaded.world;

  glm::dvec3 target;
  if (command.to) {
    target = *command.to;
  } else {
    const auto& lights = world.lights();
    const std::size_t index = command.light.value_or(0);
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
  if (default_casters(world, options.solve.trace).empty()) {
    if (!casters.empty())
      throw UsageError("--casters: '" + casters +
                       "' names no specular object (mirror or dielectric) to connect through");
    throw Error(scene_path + ": no specular object (mirror or dielectric) to connect through");
  }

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
