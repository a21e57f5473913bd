// render_bench's scenes (the glass ball, the mirror ring, the raw-scan bunnies), their references
// (path tracing in two halves, or the photon-binning truth of render_truth.h under point lights),
// the noise-corrected score against them, and the rows of results with their CSV and plot. For
// render_bench.cpp only.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bench/render_truth.h"
#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"
#include "speclink/render/environment.h"
#include "speclink/render/image.h"
#include "speclink/render/integrator.h"
#include "speclink/scene/scene_file.h"

namespace speclink::render_bench {

struct BenchScene {
  std::string name;
  World world;
  Camera camera;
  bool point = false;
  std::uint32_t floor = 0;
  std::optional<truth::PointLightScene> truth;  // point lights: the photon-binning truth
  // The scene file's "environment" (the glass bunny's sky), rendered by every method as the CLI
  // renders it: null where the file has none.
  std::shared_ptr<const Environment> environment;
};

inline World ball_world(double radius) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 2.2}, 1.0), glass, "ball");
  Light l;
  l.name = "key";
  l.position = {0.3, 0.2, 5.0};
  if (radius == 0.0) {
    l.kind = Light::Kind::kPoint;
    l.emission = glm::dvec3(50.0);
  } else {
    // The same power as the point light: I = L pi r^2.
    l.kind = Light::Kind::kSphere;
    l.radius = radius;
    l.emission = glm::dvec3(50.0 / (std::numbers::pi * radius * radius));
  }
  w.add_light(l);
  w.commit();
  return w;
}

inline Camera ball_camera(int width, int height) {
  Camera cam;
  cam.eye = {0, -5, 1.5};
  cam.look_at = {0, 0, 0.4};
  cam.up = {0, 0, 1};
  cam.fov_deg = 45;
  cam.width = width;
  cam.height = height;
  return cam;
}

inline std::uint32_t object_named(const World& w, const std::string& name) {
  for (std::uint32_t i = 0; i < w.object_count(); ++i)
    if (w.object(i).name == name) return i;
  return 0;
}

// A scene file as render_bench --scene reads it (any scene: its camera at width x height, its
// environment; `point` where its first light is a point light, whose caustics path tracing
// cannot see).
inline BenchScene scene_file(const std::filesystem::path& file, int width, int height) {
  LoadedScene loaded = load_scene(file);
  BenchScene s{file.stem().string(), std::move(loaded.world)};
  if (!s.world.camera()) throw Error(file.string() + ": render_bench --scene needs a camera");
  s.camera = *s.world.camera();
  s.camera.width = width;
  s.camera.height = height;
  s.floor = object_named(s.world, "floor");
  s.point = s.world.lights().empty() || s.world.lights().front().kind == Light::Kind::kPoint;
  if (loaded.environment) s.environment = make_environment(*loaded.environment);
  return s;
}

inline std::vector<BenchScene> scenes(int width, int height, const std::string& only) {
  std::vector<BenchScene> out;
  const auto want = [&](const std::string& n) { return only.empty() || only == n; };
  for (const double radius : {0.1, 0.0}) {
    const std::string name = radius > 0.0 ? "ball-sphere" : "ball-point";
    if (!want(name)) continue;
    BenchScene s{name, ball_world(radius), ball_camera(width, height), radius == 0.0};
    if (s.point) {
      truth::PointLightScene t;
      t.caster = truth::PointLightScene::Caster::kGlassBall;
      t.centre = {0, 0, 2.2};
      t.radius = 1.0;
      t.light = {0.3, 0.2, 5.0};
      t.intensity = 50.0;
      t.camera = s.camera;
      s.truth = t;
    }
    out.push_back(std::move(s));
  }
  for (const auto& [name, file] : std::vector<std::pair<std::string, std::string>>{
           {"ring", "mirror-ring.json"},
           {"bunny-glass", "bunny-glass.json"},
           {"bunny-mirror", "bunny-mirror-sphere-light.json"},
           {"glints", "gaussian-mirror-plane.json"}}) {
    if (!want(name)) continue;
    LoadedScene loaded = load_scene(SPECLINK_DATA_DIR "/scenes/" + file);
    BenchScene s{name, std::move(loaded.world)};
    s.camera = *s.world.camera();
    s.camera.width = width;
    s.camera.height = height;
    s.floor = object_named(s.world, "floor");
    s.point = s.world.lights().front().kind == Light::Kind::kPoint;
    if (loaded.environment) s.environment = make_environment(*loaded.environment);
    if (name == "ring") {
      truth::PointLightScene t;
      t.caster = truth::PointLightScene::Caster::kMirrorRing;
      t.centre = {0, 0, 0};
      t.radius = 1.0;
      t.height = 0.5;
      t.tint = 0.95;
      t.floor_half = 4.0;
      t.light = {-3, 0, 1.5};
      t.intensity = 30.0;
      t.max_events = 1;
      t.camera = s.camera;
      s.truth = t;
    }
    out.push_back(std::move(s));
  }
  return out;
}

// The options every method of a scene shares (the ring and the glints: one reflection, as they
// are rendered).
inline RenderOptions scene_options(const BenchScene& s) {
  RenderOptions o;
  o.environment = s.environment;
  if (s.name == "ring" || s.name == "glints") o.max_events = 1;
  return o;
}

struct Reference {
  Image a, b;  // two independent halves
  std::string how;
  double seconds = 0.0;
};

inline Reference make_reference(const BenchScene& s, const std::vector<std::uint8_t>& mask,
                                const std::filesystem::path& dir, bool reuse, int spp, bool quick) {
  Reference ref;
  const std::filesystem::path pa = dir / ("reference-" + s.name + "-a.exr");
  const std::filesystem::path pb = dir / ("reference-" + s.name + "-b.exr");
  const auto start = std::chrono::steady_clock::now();
  if (reuse && std::filesystem::exists(pa) && std::filesystem::exists(pb)) {
    ref.a = read_exr(pa);
    ref.b = read_exr(pb);
    if (ref.a.width == s.camera.width && ref.a.height == s.camera.height) {
      ref.how = "read from " + pa.parent_path().string();
      return ref;
    }
  }
  if (s.truth) {
    // Photon binning: 2 x 1e8 photons (2 x 1e7 quick), direct light by 16 x 16 points a pixel.
    const std::uint64_t photons = quick ? 10'000'000 : 100'000'000;
    const Image direct = truth::direct_by_supersampling(*s.truth, mask, 16);
    ref.a = truth::caustic_by_photons(*s.truth, mask, photons, 11);
    ref.b = truth::caustic_by_photons(*s.truth, mask, photons, 12);
    for (std::size_t i = 0; i < direct.pixels.size(); ++i) {
      ref.a.pixels[i] += direct.pixels[i];
      ref.b.pixels[i] += direct.pixels[i];
    }
    ref.how = "photon binning, 2 x " + std::to_string(photons) + " photons";
  } else {
    RenderOptions o = scene_options(s);
    o.caustics = CausticMethod::kPathTrace;
    o.light_paths = 0.0;
    o.light_image_samples = 0;  // plain path tracing: the camera paths alone see the lights
    o.samples = spp;
    o.seed = 7;
    ref.a = render(s.world, s.camera, o);
    o.seed = 8;
    ref.b = render(s.world, s.camera, o);
    ref.how = "path tracing, 2 x " + std::to_string(spp) + " spp";
  }
  ref.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_exr(pa, ref.a);
  write_exr(pb, ref.b);
  return ref;
}

struct Score {
  double rel_rmse = 0.0, rel_mean = 0.0, ref_noise = 0.0;
};

inline double mean3(const glm::vec3& c) { return (double(c.x) + c.y + c.z) / 3.0; }

inline Score score(const Image& im, const Reference& ref, const std::vector<std::uint8_t>& mask) {
  double se = 0.0, ref_var = 0.0, sum = 0.0, sum_ref = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < im.pixels.size(); ++i) {
    if (!mask[i]) continue;
    const double ra = mean3(ref.a.pixels[i]), rb = mean3(ref.b.pixels[i]);
    const double r = 0.5 * (ra + rb), a = mean3(im.pixels[i]);
    se += (a - r) * (a - r);
    ref_var += 0.25 * (ra - rb) * (ra - rb);
    sum += a;
    sum_ref += r;
    ++n;
  }
  Score s;
  const double mean_ref = sum_ref / double(n);
  s.rel_rmse = std::sqrt(std::max(0.0, (se - ref_var) / double(n))) / mean_ref;
  s.ref_noise = std::sqrt(ref_var / double(n)) / mean_ref;
  s.rel_mean = (sum - sum_ref) / sum_ref;
  return s;
}

struct Row {
  std::string scene, method;
  int samples = 0;
  double seconds = 0.0;
  Score s;
  std::uint64_t photons = 0;
};

// The error of a method's series at time t, interpolated in log-log between its rows (nullopt
// outside them).
inline std::optional<double> error_at(const std::vector<Row>& rows, const std::string& scene,
                                      const std::string& method, double t) {
  std::vector<const Row*> pts;
  for (const Row& r : rows)
    if (r.scene == scene && r.method == method && r.s.rel_rmse > 0.0) pts.push_back(&r);
  std::sort(pts.begin(), pts.end(),
            [](const Row* a, const Row* b) { return a->seconds < b->seconds; });
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i - 1]->seconds <= t && t <= pts[i]->seconds) {
      const double f =
          std::log(t / pts[i - 1]->seconds) / std::log(pts[i]->seconds / pts[i - 1]->seconds);
      return std::exp((1.0 - f) * std::log(pts[i - 1]->s.rel_rmse) +
                      f * std::log(pts[i]->s.rel_rmse));
    }
  return std::nullopt;
}

// " T s: R;" for each time T at which both series have an error, R = a's error / b's.
inline std::string equal_time_ratios(const std::vector<Row>& rows, const std::string& scene,
                                     const std::string& a, const std::string& b,
                                     std::initializer_list<double> times) {
  std::string out;
  for (const double t : times) {
    const std::optional<double> ea = error_at(rows, scene, a, t), eb = error_at(rows, scene, b, t);
    if (ea && eb) {
      char buf[64];
      std::snprintf(buf, sizeof buf, " %.0f s: %.3f;", t, *ea / *eb);
      out += buf;
    }
  }
  return out;
}

// The rows as CSV, and scripts/plot_render.py's error-against-time plot beside it (a PNG, one
// panel per scene, one curve per method; ylabel: what the error is over).
inline void write_csv_and_plot(const std::filesystem::path& csv_path, const std::vector<Row>& rows,
                               const std::string& ylabel) {
  std::ofstream csv(csv_path);
  csv << "scene,method,samples,seconds,photons,rel_rmse,rel_mean_error\n";
  for (const Row& r : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "%s,%s,%d,%.4f,%llu,%.6f,%.6f\n", r.scene.c_str(),
                  r.method.c_str(), r.samples, r.seconds, (unsigned long long)r.photons,
                  r.s.rel_rmse, r.s.rel_mean);
    csv << line;
  }
  csv.close();
  std::filesystem::path png = csv_path;
  png.replace_extension(".png");
  const std::string plot = "/usr/bin/python3 " SPECLINK_SOURCE_DIR "/scripts/plot_render.py '" +
                           csv_path.string() + "' '" + png.string() + "' '" + ylabel + "'";
  if (std::system(plot.c_str()) != 0) std::fprintf(stderr, "render_bench: plot failed\n");
}

}  // namespace speclink::render_bench
