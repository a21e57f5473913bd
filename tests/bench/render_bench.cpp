// Render time against error for the caustic methods (METHOD.md section 6), side by side in one
// run: a glass ball (ior 1.5) 1.2 above a diffuse floor under a small spherical light (radius
// 0.1: path tracing can hit it at all), seen from low at the side so that the caustic in the
// ball's shadow fills much of the view. Each method renders at doubling samples per pixel; the
// error is against a reference rendered by the default method (mis: connections and path
// tracing weighted by the balance heuristic, whose mean is path tracing's) with many samples
// and seeds, over the pixels that see the floor directly. Also a point light of the same power:
// path tracing cannot render that caustic at any cost (there mis is connect). Connections run
// twice, with stratified pixel samples (the default, render/sampler.h) and with independent ones
// ("connect-random").
//
// Not a Google Benchmark program (each row is a whole render); it accepts and ignores
// --benchmark_* flags so that scripts/run_benchmarks.sh can run it with the others.
//   render_bench [--out DIR] [--quick]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "speclink/render/image.h"
#include "speclink/render/integrator.h"

namespace speclink {
namespace {

// radius 0: a point light.
World scene(double radius) {
  World w;
  const auto floor = w.add_material({Material::Kind::kDiffuse, glm::dvec3(0.8), 1.0, "floor"});
  const auto glass = w.add_material({Material::Kind::kDielectric, glm::dvec3(1.0), 1.5, "glass"});
  w.add(AnalyticShape::quad({-5, -5, 0}, {10, 0, 0}, {0, 10, 0}), floor, "floor");
  w.add(AnalyticShape::sphere({0, 0, 2.2}, 1.0), glass, "ball");
  Light l;
  l.position = {0.3, 0.2, 5.0};
  if (radius == 0.0) {
    l.kind = Light::Kind::kPoint;
    l.emission = glm::dvec3(50.0);
  } else {
    // The same power as the point light: I = L pi r^2.
    l.kind = Light::Kind::kSphere;
    l.radius = radius;
    l.emission = glm::dvec3(50.0 / (3.14159265358979 * radius * radius));
  }
  w.add_light(l);
  w.commit();
  Camera cam;
  cam.eye = {0, -5, 1.5};
  cam.look_at = {0, 0, 0.4};
  cam.up = {0, 0, 1};
  cam.fov_deg = 45;
  w.set_camera(cam);
  return w;
}

struct Row {
  std::string light, method;
  int samples = 0;
  double seconds = 0.0, rel_mae = 0.0, rel_mean = 0.0;
};

// Pixels whose centre ray hits the floor directly: the error is measured on the caustic where
// it lands (what the caustic estimators compute), not on its refracted image in the ball, where
// the camera path's own Fresnel sampling adds noise to every method alike.
std::vector<std::uint8_t> floor_mask(const World& w, const Camera& cam) {
  std::vector<std::uint8_t> mask(std::size_t(cam.width) * cam.height, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const std::optional<HitRecord> h =
          w.scene().intersect(Integrator::camera_ray(cam, x + 0.5, y + 0.5));
      mask[std::size_t(y) * cam.width + x] = h && h->object_id == 0 ? 1 : 0;
    }
  return mask;
}

// The mean absolute error over the floor pixels, relative to the reference's mean there, and
// the relative error of the mean (the bias, once the noise has averaged out). Not the RMSE:
// at a point light's caustic the irradiance has an integrable singularity (1 / |det J| is
// unbounded at the fold), so a pixel's estimate has a finite mean but no finite variance, and
// squared errors are ruled by the few pixels on the fold.
void score(const Image& im, const Image& ref, const std::vector<std::uint8_t>& mask, Row& row) {
  double ae = 0.0, sum = 0.0, sum_ref = 0.0;
  for (std::size_t i = 0; i < im.pixels.size(); ++i) {
    if (!mask[i]) continue;
    const double a = im.pixels[i].y, b = ref.pixels[i].y;
    ae += std::abs(a - b);
    sum += a;
    sum_ref += b;
  }
  row.rel_mae = ae / sum_ref;
  row.rel_mean = (sum - sum_ref) / sum_ref;
}

int main_impl(int argc, char** argv) {
  std::filesystem::path out_dir = "build/bench/render";
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--quick") {
      quick = true;
    } else if (a.starts_with("--benchmark_out=")) {
      out_dir = std::filesystem::path(a.substr(16)).parent_path() / "render";
    } else if (!a.starts_with("--benchmark")) {
      std::fprintf(stderr, "usage: render_bench [--out DIR] [--quick]\n");
      return 2;
    }
  }
  std::filesystem::create_directories(out_dir);
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  std::vector<Row> rows;
  for (const double radius : {0.1, 0.5, 0.0}) {
    const bool point = radius == 0.0;
    const World w = scene(radius);
    Camera cam = *w.camera();
    cam.width = width;
    cam.height = height;
    char light_name[32];
    std::snprintf(light_name, sizeof light_name, "sphere r=%g", radius);
    const std::string light = point ? "point" : light_name;
    const std::vector<std::uint8_t> mask = floor_mask(w, cam);
    RenderOptions ref_options;
    ref_options.samples = quick ? 32 : 128;
    ref_options.connect_seeds = 32;
    ref_options.warm_random_seeds = 32;
    ref_options.fresnel_seeds = 32;
    ref_options.seed = 99;
    RenderStats ref_stats;
    const Image ref = render(w, cam, ref_options, &ref_stats);
    std::fprintf(stderr, "%s: reference (%s, %d spp, 32 seeds) in %.1f s\n", light.c_str(),
                 std::string(to_string(ref_options.caustics)).c_str(), ref_options.samples,
                 ref_stats.seconds);
    const std::string stem = point ? "point" : radius == 0.1 ? "sphere" : "sphere-large";
    write_exr(out_dir / ("reference-" + stem + ".exr"), ref);
    write_png(out_dir / ("reference-" + stem + ".png"), ref);
    // Connections with stratified samples (the default) and with independent ones, and path
    // tracing (stratified too: its first direction from the pixel's pattern).
    struct Series {
      CausticMethod method;
      bool stratified;
      bool unbiased = false;  // ConnectEstimator::kUnbiased with 4 trials per search
      int mis_paths = RenderOptions{}.mis_paths;
    };
    for (const Series series :
         {Series{CausticMethod::kMis, true}, Series{CausticMethod::kMis, true, false, 16},
          Series{CausticMethod::kMis, true, true}, Series{CausticMethod::kConnect, true},
          Series{CausticMethod::kConnect, false}, Series{CausticMethod::kPathTrace, true}}) {
      const CausticMethod m = series.method;
      const int max_spp = m != CausticMethod::kPathTrace ? (quick ? 8 : 32) : (quick ? 64 : 1024);
      for (int spp = 1; spp <= max_spp; spp *= 2) {
        RenderOptions o;
        o.caustics = m;
        o.samples = spp;
        o.stratified = series.stratified;
        o.mis_paths = series.mis_paths;
        if (series.unbiased) {
          o.estimator = ConnectEstimator::kUnbiased;
          o.connect_seeds = 4;
        }
        o.seed = 1000 + std::uint64_t(spp);
        RenderStats st;
        const Image im = render(w, cam, o, &st);
        Row row{light,
                std::string(to_string(m)) + (series.unbiased ? "-unbiased" : "") +
                    (m == CausticMethod::kMis && series.mis_paths != RenderOptions{}.mis_paths
                         ? "-" + std::to_string(series.mis_paths) + "paths"
                         : std::string()) +
                    (series.stratified ? "" : "-random"),
                spp, st.seconds};
        score(im, ref, mask, row);
        std::fprintf(stderr, "  %-10s %5d spp %8.2f s  rel. MAE %.3f  mean %+.3f\n",
                     row.method.c_str(), spp, row.seconds, row.rel_mae, row.rel_mean);
        rows.push_back(row);
        if (spp == max_spp) {
          const std::string name = stem + "-" + row.method;
          write_png(out_dir / (name + ".png"), im);
        }
      }
    }
  }
  std::ofstream csv(out_dir / "render.csv");
  csv << "light,method,samples,seconds,rel_mae,rel_mean_error\n";
  for (const Row& r : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "%s,%s,%d,%.4f,%.5f,%.5f\n", r.light.c_str(), r.method.c_str(),
                  r.samples, r.seconds, r.rel_mae, r.rel_mean);
    csv << line;
  }
  csv.close();
  std::ofstream md(out_dir / "render.md");
  md << "| light | method | spp | seconds | rel. MAE | rel. mean error "
        "|\n|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    char line[256];
    std::snprintf(line, sizeof line, "| %s | %s | %d | %.2f | %.3f | %+.3f |\n", r.light.c_str(),
                  r.method.c_str(), r.samples, r.seconds, r.rel_mae, r.rel_mean);
    md << line;
  }
  md.close();
  std::printf("render_bench: %s, %s\n", (out_dir / "render.csv").c_str(),
              (out_dir / "render.md").c_str());
  const std::string plot = "/usr/bin/python3 " SPECLINK_SOURCE_DIR "/scripts/plot_render.py " +
                           (out_dir / "render.csv").string() + " " +
                           (out_dir / "render.png").string();
  if (std::system(plot.c_str()) != 0) std::fprintf(stderr, "render_bench: plot failed\n");
  return 0;
}

}  // namespace
}  // namespace speclink

int main(int argc, char** argv) { return speclink::main_impl(argc, argv); }
