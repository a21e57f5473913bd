// speclink view's JSON API, apart from the HTTP server (view/server.h) so that it is tested on its
// own: the scene's geometry for drawing, and solve requests (parsed, validated and bounded) with
// their answers, from the same search as `speclink connect` (connect/search.h).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include <glm/vec3.hpp>

#include "speclink/connect/search.h"
#include "speclink/core/error.h"
#include "speclink/geometry/world.h"

namespace speclink::view {

// A request the API refuses: the HTTP status (4xx) and what is wrong with it.
class ApiError : public Error {
 public:
  ApiError(int status, const std::string& message) : Error(message), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

// Bounds on what one request may ask for and on what an answer holds.
struct Limits {
  int max_bounces = 8;
  int max_seeds = 1024;
  double time_limit = 10.0;             // seconds per solve (SearchOptions::time_limit)
  std::size_t max_points = 200'000;     // cloud points drawn, over all clouds
  std::size_t max_triangles = 400'000;  // mesh triangles drawn, over all meshes
  std::size_t max_iterates = 100;       // iterate polylines per solution (evenly thinned)
  int analytic_segments = 64;           // tessellate() divisions for analytic shapes
};

// What the page starts from (and shows as the request's defaults).
struct Defaults {
  glm::dvec3 from{0.0};
  glm::dvec3 to{0.0};
  int bounces = 0;
  int seeds = 0;
};

// A validated solve request: the search options (SearchOptions, as `speclink connect` builds
// them from the same values) and its two points.
struct SolveRequest {
  glm::dvec3 from{0.0};
  glm::dvec3 to{0.0};
  SearchOptions options;
  bool iterates = true;  // answer with each solution's iterates
};

// The defaults of a scene: to its only (or first) light's centre, else above the bounds; from
// the middle of the bounds' floor. connect_seeds: `speclink connect`'s default seed count.
Defaults scene_defaults(const World& world, int connect_seeds);

// The body of GET /api/scene: every object's geometry (analytic shapes tessellated, meshes as
// triangles, clouds as points, thinned evenly to the limits), materials, lights, camera, bounds,
// the defaults and the limits. `name`: the scene file's name.
std::string scene_json(const World& world, std::string_view name, const Defaults& defaults,
                       const Limits& limits);

// Parses the body of POST /api/solve: {"from": [x, y, z], "to": [x, y, z]} and optionally
// "bounces", "seeds", "seed", "solver" ("lm" | "gd"), "tolerance", "fresnel", "iterates".
// Absent values take the defaults (and SearchOptions' own). ApiError 400 for malformed JSON,
// unknown keys, wrong types, non-finite numbers and values beyond `limits`.
SolveRequest parse_solve_request(std::string_view body, const Defaults& defaults,
                                 const Limits& limits);

// Runs the request's search (find_connections, as `speclink connect` does) and answers it as
// JSON: the solutions (signature, vertices with normals, objects and events, residual,
// iterations, iterates) and the statistics (seeds, failed seeds, converged, seconds,
// timed_out).
std::string solve_json(const World& world, const SolveRequest& request, const Limits& limits);

// {"error": message}.
std::string error_json(std::string_view message);

}  // namespace speclink::view
