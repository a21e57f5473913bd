#include "view/api.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "speclink/geometry/hit_record.h"
#include "speclink/geometry/tessellate.h"

namespace speclink::view {
namespace {

using nlohmann::json;

// Nesting deeper than this is refused before parsing (a request is a flat object of arrays).
constexpr int kMaxDepth = 8;
constexpr double kMaxTolerance = 0.1;  // as `speclink connect --tolerance`

json vec(const glm::dvec3& v) { return {v.x, v.y, v.z}; }

std::string object_name(const World& w, std::uint32_t id) {
  const std::string& n = w.object(id).name;
  // (append, not operator+: g++ 12's -Wrestrict misfires on "#" + std::string)
  return n.empty() ? std::string("#").append(std::to_string(id)) : n;
}

// Indices 0 .. n - 1 thinned to at most `keep`, evenly, the first and last kept.
std::vector<std::size_t> thinned(std::size_t n, std::size_t keep) {
  std::vector<std::size_t> out;
  if (n == 0 || keep == 0) return out;
  if (n <= keep) {
    for (std::size_t i = 0; i < n; ++i) out.push_back(i);
    return out;
  }
  if (keep == 1) return {n - 1};
  for (std::size_t i = 0; i < keep; ++i) out.push_back(i * (n - 1) / (keep - 1));
  return out;
}

// The deepest nesting of arrays and objects in `text` (outside strings), stopping past `limit`.
int nesting(std::string_view text, int limit) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > limit) break;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

[[noreturn]] void bad(const std::string& what) { throw ApiError(400, what); }

glm::dvec3 point_value(const json& j, const char* key) {
  if (!j.is_array() || j.size() != 3) bad(std::string(key) + ": expected [x, y, z]");
  glm::dvec3 p;
  for (int i = 0; i < 3; ++i) {
    if (!j[i].is_number()) bad(std::string(key) + ": expected three numbers");
    p[i] = j[i].get<double>();
    if (!std::isfinite(p[i])) bad(std::string(key) + ": not a finite number");
  }
  if (!within_coordinate_range(p)) bad(std::string(key) + ": beyond " + kCoordinateRangeText);
  return p;
}

long integer_value(const json& j, const char* key, long lo, long hi) {
  const std::string range =
      std::string("[").append(std::to_string(lo)).append(", ").append(std::to_string(hi)) + "]";
  if (!j.is_number_integer()) bad(std::string(key) + ": expected a whole number in " + range);
  // (nlohmann holds every non-negative whole number as unsigned, up to 2^64 - 1: compared as
  // such, and checked against lo too.)
  const bool in_range =
      j.is_number_unsigned()
          ? j.get<std::uint64_t>() <= std::uint64_t(hi) && j.get<std::int64_t>() >= lo
          : j.get<std::int64_t>() >= lo && j.get<std::int64_t>() <= hi;
  if (!in_range) bad(std::string(key) + ": " + j.dump() + " is not in " + range);
  return long(j.get<std::int64_t>());
}

bool bool_value(const json& j, const char* key) {
  if (!j.is_boolean()) bad(std::string(key) + ": expected true or false");
  return j.get<bool>();
}

}  // namespace

Defaults scene_defaults(const World& world, int connect_seeds) {
  Defaults d;
  const Aabb& b = world.bounds();
  const glm::dvec3 centre = 0.5 * (b.min + b.max);
  // The lowest surface straight below the centre (the floor), not the bounds' bottom, which
  // lies a rounding margin below it; the bounds' bottom where nothing is there.
  d.from = {centre.x, centre.y, b.min.z};
  Ray down{{centre.x, centre.y, b.max.z + 0.01 * world.scale()}, {0.0, 0.0, -1.0}};
  for (int hits = 0; hits < 64; ++hits) {
    const std::optional<HitRecord> h = world.scene().intersect(down);
    if (!h) break;
    d.from = h->p;
    down.tnear = h->t + 1e-9 * world.scale();
  }
  d.to = world.lights().empty() ? glm::dvec3(centre.x, centre.y, b.max.z + 0.5 * world.scale())
                                : world.lights().front().centre();
  const SearchOptions o;
  d.bounces = o.solve.trace.max_events;
  d.seeds = connect_seeds;
  return d;
}

std::string scene_json(const World& world, std::string_view name, const Defaults& defaults,
                       const Limits& limits) {
  std::size_t total_points = 0, total_triangles = 0;
  for (std::uint32_t id = 0; id < world.object_count(); ++id) {
    const ObjectGeometry g = world.geometry(id);
    if (g.shape) continue;
    if (g.triangles.empty()) {
      total_points += g.points.size();
    } else {
      total_triangles += g.triangles.size();
    }
  }
  // One share of the limit per element, the same for every object of a kind.
  const double point_share =
      total_points > limits.max_points ? double(limits.max_points) / double(total_points) : 1.0;
  const double triangle_share = total_triangles > limits.max_triangles
                                    ? double(limits.max_triangles) / double(total_triangles)
                                    : 1.0;
  json objects = json::array();
  for (std::uint32_t id = 0; id < world.object_count(); ++id) {
    const WorldObject& o = world.object(id);
    const Material& m = world.material(o.material_id);
    const ObjectGeometry g = world.geometry(id);
    json j = {
        {"id", id},
        {"name", object_name(world, id)},
        {"backend", o.backend == WorldObject::Backend::kAnalytic ? "analytic"
                    : o.backend == WorldObject::Backend::kMesh   ? "mesh"
                                                                 : "cloud"},
        {"material", {{"kind", to_string(m.kind)}, {"name", m.name}, {"albedo", vec(m.albedo)}}}};
    json positions = json::array(), triangles = json::array();
    if (g.shape || !g.triangles.empty()) {
      TriangleMesh tessellated;
      std::span<const glm::dvec3> points = g.points;
      std::span<const glm::uvec3> tris = g.triangles;
      double share = triangle_share;
      if (g.shape) {
        tessellated = tessellate(*g.shape, limits.analytic_segments);
        points = tessellated.positions;
        tris = tessellated.triangles;
        share = 1.0;
      }
      const std::vector<std::size_t> keep =
          thinned(tris.size(), std::size_t(std::ceil(share * double(tris.size()))));
      // Only the vertices the kept triangles use, renumbered in order of first use.
      std::vector<std::int64_t> index(points.size(), -1);
      std::int64_t next = 0;
      for (const std::size_t t : keep) {
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t v = tris[t][k];
          if (index[v] < 0) {
            index[v] = next++;
            for (int c = 0; c < 3; ++c) positions.push_back(points[v][c]);
          }
          triangles.push_back(index[v]);
        }
      }
      j["triangle_count"] = tris.size();
      j["triangles_drawn"] = keep.size();
    } else {
      const std::vector<std::size_t> keep =
          thinned(g.points.size(), std::size_t(std::ceil(point_share * double(g.points.size()))));
      for (const std::size_t i : keep)
        for (int c = 0; c < 3; ++c) positions.push_back(g.points[i][c]);
      j["point_count"] = g.points.size();
      j["points_drawn"] = keep.size();
    }
    j["positions"] = std::move(positions);
    if (!triangles.empty()) j["triangles"] = std::move(triangles);
    objects.push_back(std::move(j));
  }
  json lights = json::array();
  for (const Light& l : world.lights()) {
    lights.push_back({{"kind", l.kind == Light::Kind::kPoint    ? "point"
                               : l.kind == Light::Kind::kSphere ? "sphere"
                                                                : "quad"},
                      {"name", l.name},
                      {"position", vec(l.position)},
                      {"radius", l.radius},
                      {"e1", vec(l.e1)},
                      {"e2", vec(l.e2)},
                      {"centre", vec(l.centre())}});
  }
  json camera = nullptr;
  if (const auto& c = world.camera())
    camera = {{"eye", vec(c->eye)},
              {"look_at", vec(c->look_at)},
              {"up", vec(c->up)},
              {"fov", c->fov_deg}};
  const json out = {
      {"name", name},
      {"scale", world.scale()},
      {"bounds", {{"min", vec(world.bounds().min)}, {"max", vec(world.bounds().max)}}},
      {"objects", std::move(objects)},
      {"lights", std::move(lights)},
      {"camera", std::move(camera)},
      {"defaults",
       {{"from", vec(defaults.from)},
        {"to", vec(defaults.to)},
        {"bounces", defaults.bounces},
        {"seeds", defaults.seeds}}},
      {"limits",
       {{"max_bounces", limits.max_bounces},
        {"max_seeds", limits.max_seeds},
        {"time_limit", limits.time_limit}}}};
  return out.dump();
}

SolveRequest parse_solve_request(std::string_view body, const Defaults& defaults,
                                 const Limits& limits) {
  if (nesting(body, kMaxDepth) > kMaxDepth)
    bad("malformed request: nested deeper than " + std::to_string(kMaxDepth));
  json j;
  // A key given twice is refused, as in scene files (nlohmann would keep the last).
  int depth = 0;
  std::unordered_set<std::string> keys;
  std::string duplicate;
  const json::parser_callback_t no_duplicates = [&](int, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    if (event == E::object_start || event == E::array_start) ++depth;
    if (event == E::object_end || event == E::array_end) --depth;
    if (event == E::key && depth == 1 && !keys.insert(parsed.get<std::string>()).second &&
        duplicate.empty())
      duplicate = parsed.get<std::string>();
    return true;
  };
  try {
    j = json::parse(body, no_duplicates);
  } catch (const json::exception& e) {
    bad(std::string("malformed JSON: ") + e.what());
  }
  if (!duplicate.empty()) bad("duplicate key '" + duplicate + "'");
  if (!j.is_object()) bad("expected a JSON object");
  static const std::unordered_set<std::string> kKeys = {
      "from", "to", "bounces", "seeds", "seed", "solver", "tolerance", "fresnel", "iterates"};
  for (const auto& [key, value] : j.items())
    if (!kKeys.contains(key)) bad("unknown key '" + key + "'");
  SolveRequest r;
  r.from = j.contains("from") ? point_value(j["from"], "from") : defaults.from;
  r.to = j.contains("to") ? point_value(j["to"], "to") : defaults.to;
  SearchOptions& o = r.options;
  o.solve.trace.max_events =
      j.contains("bounces") ? int(integer_value(j["bounces"], "bounces", 1, limits.max_bounces))
                            : std::min(defaults.bounces, limits.max_bounces);
  o.seeds = j.contains("seeds") ? int(integer_value(j["seeds"], "seeds", 1, limits.max_seeds))
                                : std::min(defaults.seeds, limits.max_seeds);
  if (j.contains("seed"))
    o.rng_seed = std::uint64_t(integer_value(j["seed"], "seed", 0, 0x7fffffffffffffffL));
  if (j.contains("solver")) {
    const json& s = j["solver"];
    const auto kind = s.is_string() ? parse_enum<SolverKind>(s.get<std::string>()) : std::nullopt;
    if (!kind) bad("solver: expected one of " + enum_choices<SolverKind>(", ") + " (a string)");
    o.solve.solver = *kind;
  }
  if (j.contains("tolerance")) {
    const json& t = j["tolerance"];
    if (!t.is_number() || !(t.get<double>() > 0.0) || !(t.get<double>() <= kMaxTolerance))
      bad("tolerance: expected a number in (0, 0.1] (a fraction of the scene's diagonal)");
    o.solve.tolerance = t.get<double>();
  }
  if (j.contains("fresnel")) o.fresnel = bool_value(j["fresnel"], "fresnel");
  if (j.contains("iterates")) r.iterates = bool_value(j["iterates"], "iterates");
  o.time_limit = limits.time_limit;
  o.record_iterates = r.iterates;
  return r;
}

std::string solve_json(const World& world, const SolveRequest& request, const Limits& limits) {
  const SpecularTracer tracer(world);
  const SearchResult result = find_connections(tracer, request.from, request.to, request.options);
  json solutions = json::array();
  for (const Solution& sol : result.solutions) {
    const Connection& c = sol.connection;
    std::string signature;
    json vertices = json::array();
    for (const PathVertex& v : c.vertices) {
      if (!signature.empty()) signature += " -> ";
      signature += object_name(world, v.object_id) + ":" + std::string(to_string(v.event));
      vertices.push_back({{"position", vec(v.p)},
                          {"normal", vec(v.n)},
                          {"object", object_name(world, v.object_id)},
                          {"object_id", v.object_id},
                          {"event", to_string(v.event)}});
    }
    json iterates = json::array();
    const auto& lines = sol.record.iterates;
    for (const std::size_t i : thinned(lines.size(), limits.max_iterates)) {
      json line = json::array();
      for (const glm::dvec3& p : lines[i]) line.push_back(vec(p));
      iterates.push_back(std::move(line));
    }
    solutions.push_back({{"signature", signature},
                         {"direction", vec(c.direction)},
                         {"vertices", std::move(vertices)},
                         {"residual", c.residual},
                         {"residual_relative", c.residual / c.length_scale},
                         {"iterations", c.iterations},
                         {"evaluations", c.evaluations},
                         {"found", sol.found},
                         {"iterate_count", lines.size()},
                         {"iterates", std::move(iterates)}});
  }
  const SearchStats& st = result.stats;
  const SearchOptions& o = request.options;
  const json out = {{"from", vec(request.from)},
                    {"to", vec(request.to)},
                    {"bounces", o.solve.trace.max_events},
                    {"seeds", o.seeds},
                    {"seed", o.rng_seed},
                    {"solver", to_string(o.solve.solver)},
                    {"tolerance", o.solve.tolerance},
                    {"fresnel", o.fresnel},
                    {"stats",
                     {{"seeds", st.seeds},
                      {"seeds_on_caster", st.seeds_on_caster},
                      {"converged", st.converged},
                      {"failed", st.seeds - st.converged},
                      {"iterations", st.iterations},
                      {"evaluations", st.evaluations},
                      {"seconds", st.seconds},
                      {"timed_out", st.timed_out}}},
                    {"solutions", std::move(solutions)}};
  return out.dump();
}

std::string error_json(std::string_view message) {
  // Invalid UTF-8 in a message (echoed request text) is replaced, not thrown.
  return json{{"error", message}}.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace speclink::view
