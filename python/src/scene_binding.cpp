// Scenes and specular connections: speclink.load_scene, speclink.Scene and speclink.connect
// (scene/scene_file.h, connect/search.h), with the checks and defaults of `speclink connect`.
#include "scene_binding.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "arrays.h"
#include "bindings.h"
#include "speclink/connect/search.h"
#include "speclink/core/error.h"

namespace speclink::python {
namespace {

// `speclink connect`'s seeds per search: more than SearchOptions::seeds, since one search lists
// every distinct solution.
constexpr int kConnectSeeds = 64;
constexpr double kMaxTolerance = 0.1;

py::array vec3(const glm::dvec3& v) {
  return py::array_t<double>(std::vector<py::ssize_t>{3}, &v.x);
}

py::tuple bounds(const Aabb& b) { return py::make_tuple(vec3(b.min), vec3(b.max)); }

const char* light_kind(Light::Kind k) {
  switch (k) {
    case Light::Kind::kSphere:
      return "sphere";
    case Light::Kind::kQuad:
      return "quad";
    case Light::Kind::kPoint:
      break;
  }
  return "point";
}

const char* backend_name(WorldObject::Backend b) {
  switch (b) {
    case WorldObject::Backend::kMesh:
      return "mesh";
    case WorldObject::Backend::kCloud:
      return "cloud";
    case WorldObject::Backend::kAnalytic:
      break;
  }
  return "analytic";
}

std::string object_name(const World& w, std::uint32_t id) {
  const std::string& n = w.object(id).name;
  return n.empty() ? "#" + std::to_string(id) : n;
}

// One of E's names (core/enum_names.h): "loss: 'x', expected 'last' or 'min'" otherwise.
template <NamedEnum E>
E enum_argument(const std::string& what, const std::string& text) {
  if (const std::optional<E> v = parse_enum<E>(text)) return *v;
  std::string list;
  const auto& values = EnumNames<E>::kValues;
  for (std::size_t i = 0; i < values.size(); ++i)
    list += std::string(i == 0                   ? "'"
                        : i + 1 == values.size() ? " or '"
                                                 : ", '") +
            std::string(values[i].name) + "'";
  throw py::value_error(what + ": '" + text + "', expected " + list);
}

std::string count_of(std::size_t n, const std::string& one) {
  return std::to_string(n) + " " + one + (n == 1 ? "" : "s");
}

py::dict solution_dict(const World& world, const Solution& sol, const glm::dvec3& x0,
                       const glm::dvec3& target) {
  const Connection& c = sol.connection;
  const auto m = py::ssize_t(c.vertices.size());
  py::array_t<double> vertices({m, py::ssize_t(3)}), normals({m, py::ssize_t(3)});
  auto pv = vertices.mutable_unchecked<2>();
  auto pn = normals.mutable_unchecked<2>();
  py::list objects, events, primitives;
  std::string signature;
  for (py::ssize_t i = 0; i < m; ++i) {
    const PathVertex& v = c.vertices[std::size_t(i)];
    for (int a = 0; a < 3; ++a) pv(i, a) = v.p[a], pn(i, a) = v.n[a];
    objects.append(object_name(world, v.object_id));
    events.append(std::string(to_string(v.event)));
    primitives.append(v.prim_id);
    if (!signature.empty()) signature += " -> ";
    signature += object_name(world, v.object_id) + ":" + std::string(to_string(v.event));
  }
  py::dict d;
  d["signature"] = signature;
  d["objects"] = objects;
  d["events"] = events;
  d["primitives"] = primitives;
  d["x0"] = vec3(x0);
  d["target"] = vec3(target);
  d["direction"] = vec3(c.direction);
  d["vertices"] = vertices;
  d["normals"] = normals;
  d["residual"] = c.residual;
  d["residual_relative"] = c.residual / c.length_scale;
  d["iterations"] = c.iterations;
  d["evaluations"] = c.evaluations;
  d["found"] = sol.found;
  d["jacobian_det"] = c.jacobian_det;
  // The renderer's geometry term, per steradian at x0 (as `speclink connect` prints it).
  d["geometry_term"] = c.jacobian_det != 0.0 ? 1.0 / std::abs(c.jacobian_det) : 0.0;
  d["final_direction"] = vec3(c.final_dir);
  return d;
}

py::list connect(const SceneHandle& scene, py::handle x0_in, py::handle target_in,
                 std::optional<long> light, int bounces, int seeds, std::uint64_t seed,
                 const std::string& solver, double tolerance, const std::string& loss, bool tir,
                 bool fresnel, std::optional<std::vector<std::string>> casters) {
  const World& world = scene.loaded.world;
  SearchOptions options;
  const glm::dvec3 x0 = position_from(x0_in, "x0");
  if (bounces < 1 || bounces > 64)
    throw py::value_error("bounces: " + std::to_string(bounces) + ", expected 1 .. 64");
  options.solve.trace.max_events = bounces;
  if (seeds < 1 || seeds > 10'000'000)
    throw py::value_error("seeds: " + std::to_string(seeds) + ", expected 1 .. 10000000");
  options.seeds = seeds;
  options.rng_seed = seed;
  options.solve.solver = enum_argument<SolverKind>("solver", solver);
  // Relative to the scene's diagonal: beyond a tenth of it every seed would "converge".
  if (!(tolerance > 0.0 && tolerance <= kMaxTolerance))
    throw py::value_error("tolerance: " + py::repr(py::float_(tolerance)).cast<std::string>() +
                          ", expected 0 < tolerance <= 0.1 (a fraction of the scene's diagonal)");
  options.solve.tolerance = tolerance;
  options.solve.trace.loss = enum_argument<LossKind>("loss", loss);
  options.solve.trace.allow_tir = tir;
  options.fresnel = fresnel;

  const auto& lights = world.lights();
  glm::dvec3 target;
  if (!target_in.is_none()) {
    if (light) throw py::value_error("give target or light, not both");
    target = position_from(target_in, "target");
  } else if (light) {
    if (*light < 0 || std::size_t(*light) >= lights.size())
      throw py::value_error("light " + std::to_string(*light) + ": the scene has " +
                            (lights.empty() ? "no light; give target=(x, y, z)"
                                            : count_of(lights.size(), "light") + " (0 .. " +
                                                  std::to_string(lights.size() - 1) + ")"));
    target = lights[std::size_t(*light)].centre();
  } else if (lights.size() == 1) {
    target = lights[0].centre();
  } else {
    throw py::value_error("target=(x, y, z) is required: the scene has " +
                          (lights.empty()
                               ? std::string("no light")
                               : count_of(lights.size(), "light") + " (or pick one with light=N)"));
  }

  std::vector<std::uint8_t> allowed;
  if (casters) {
    allowed.assign(world.object_count(), 0);
    for (const std::string& name : *casters) {
      bool found = false;
      for (std::uint32_t id = 0; id < world.object_count(); ++id)
        if (world.object(id).name == name) allowed[id] = 1, found = true;
      if (!found) throw py::value_error("casters: the scene has no object named '" + name + "'");
    }
    options.solve.trace.allowed_objects = allowed;
  }
  if (default_casters(world, options.solve.trace).empty())
    throw Error(scene.name + ": no specular object (mirror or dielectric) to connect through");

  SearchResult result;
  {
    py::gil_scoped_release release;
    const SpecularTracer tracer(world);
    result = find_connections(tracer, x0, target, options);
  }
  py::list out;
  for (const Solution& s : result.solutions) out.append(solution_dict(world, s, x0, target));
  return out;
}

}  // namespace

void bind_scene(py::module_& m) {
  py::class_<SceneHandle, std::shared_ptr<SceneHandle>>(m, "Scene")
      .def_property_readonly("name", [](const SceneHandle& s) { return s.name; })
      .def_property_readonly("log", [](const SceneHandle& s) { return s.loaded.log; })
      .def_property_readonly("scale", [](const SceneHandle& s) { return s.loaded.world.scale(); })
      .def_property_readonly("bounds",
                             [](const SceneHandle& s) { return bounds(s.loaded.world.bounds()); })
      .def_property_readonly("camera",
                             [](const SceneHandle& s) -> py::object {
                               const auto& cam = s.loaded.world.camera();
                               if (!cam) return py::none();
                               py::dict d;
                               d["eye"] = vec3(cam->eye);
                               d["look_at"] = vec3(cam->look_at);
                               d["up"] = vec3(cam->up);
                               d["fov"] = cam->fov_deg;
                               d["width"] = cam->width;
                               d["height"] = cam->height;
                               return d;
                             })
      .def_property_readonly("lights",
                             [](const SceneHandle& s) {
                               py::list out;
                               for (const Light& l : s.loaded.world.lights()) {
                                 py::dict d;
                                 d["name"] = l.name;
                                 d["type"] = light_kind(l.kind);
                                 d["position"] = vec3(l.position);
                                 d["centre"] = vec3(l.centre());
                                 d["radius"] = l.radius;
                                 d["e1"] = vec3(l.e1);
                                 d["e2"] = vec3(l.e2);
                                 d["emission"] = vec3(l.emission);
                                 out.append(d);
                               }
                               return out;
                             })
      .def_property_readonly("materials",
                             [](const SceneHandle& s) {
                               py::list out;
                               for (const Material& mat : s.loaded.world.materials()) {
                                 py::dict d;
                                 d["name"] = mat.name;
                                 d["type"] = std::string(to_string(mat.kind));
                                 d["albedo"] = vec3(mat.albedo);
                                 d["ior"] = mat.ior;
                                 out.append(d);
                               }
                               return out;
                             })
      .def_property_readonly("objects", [](const SceneHandle& s) {
        const World& w = s.loaded.world;
        py::list out;
        for (std::uint32_t id = 0; id < w.object_count(); ++id) {
          const WorldObject& o = w.object(id);
          py::dict d;
          d["name"] = object_name(w, id);
          d["backend"] = backend_name(o.backend);
          d["material"] = w.material(o.material_id).name;
          d["primitives"] = o.primitive_count;
          d["bounds"] = bounds(o.bounds);
          out.append(d);
        }
        return out;
      });

  m.def(
      "load_scene",
      [](const std::string& path) {
        auto s = std::make_shared<SceneHandle>();
        s->name = path;
        py::gil_scoped_release release;
        s->loaded = load_scene(path);
        return s;
      },
      py::arg("path"));
  m.def(
      "load_scene_string",
      [](const std::string& json, const std::string& base_dir, const std::string& name) {
        auto s = std::make_shared<SceneHandle>();
        s->name = name;
        py::gil_scoped_release release;
        s->loaded = load_scene_string(json, base_dir, name);
        return s;
      },
      py::arg("json"), py::arg("base_dir"), py::arg("name"));

  m.def("connect", &connect, py::arg("scene"), py::arg("x0"), py::arg("target"), py::arg("light"),
        py::arg("bounces"), py::arg("seeds"), py::arg("seed"), py::arg("solver"),
        py::arg("tolerance"), py::arg("loss"), py::arg("tir"), py::arg("fresnel"),
        py::arg("casters"));
  // The defaults of speclink.connect: the library's (and kConnectSeeds), as the CLI's.
  const SearchOptions d;
  py::dict defaults;
  defaults["bounces"] = d.solve.trace.max_events;
  defaults["seeds"] = kConnectSeeds;
  defaults["seed"] = d.rng_seed;
  defaults["solver"] = std::string(to_string(d.solve.solver));
  defaults["tolerance"] = d.solve.tolerance;
  defaults["loss"] = d.solve.trace.loss == LossKind::kMinOverSegments ? "min" : "last";
  defaults["tir"] = d.solve.trace.allow_tir;
  defaults["fresnel"] = d.fresnel;
  m.attr("connect_defaults") = defaults;
}

}  // namespace speclink::python
