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
// --bunny: the glass bunny of data/scenes/bunny-glass.json (the ten raw scans as a splat cloud,
// two refractions: many solutions per light point, each with a tiny basin), where the
// connections' seeds miss most chains. Scored by the caustic's mean over the floor pixels
// (the render minus one without caustics) against path tracing's: how much of the caustic
// each method finds (bunny.csv, bunny.md). The same for the mirror bunny of the raw scans
// (bunny-mirror-sphere-light.json: one reflection, under a small sphere light).
//
// Not a Google Benchmark program (each row is a whole render); it accepts and ignores
// --benchmark_* flags so that scripts/run_benchmarks.sh can run it with the others.
// --light R: only the light of radius R (0: the point light); --reuse: read each reference from
// DIR/reference-*.exr where an earlier run wrote it (with the same image size) instead of
// rendering it again.
//   render_bench [--out DIR] [--quick] [--bunny] [--light R] [--reuse]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "speclink/io/scene_file.h"
#include "speclink/render/image.h"
#include "speclink/render/integrator.h"

namespace speclink {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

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
std::vector<std::uint8_t> floor_mask(const World& w, const Camera& cam, std::uint32_t floor = 0) {
  std::vector<std::uint8_t> mask(std::size_t(cam.width) * cam.height, 0);
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x) {
      const std::optional<HitRecord> h = w.scene().intersect(camera_ray(cam, x + 0.5, y + 0.5));
      mask[std::size_t(y) * cam.width + x] = h && h->object_id == floor ? 1 : 0;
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

// The caustic's mean over the mask: the image minus the one without caustics (base).
double caustic_mean(const Image& im, const Image& base, const std::vector<std::uint8_t>& mask) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < im.pixels.size(); ++i) {
    if (!mask[i]) continue;
    sum += double(im.pixels[i].y) - double(base.pixels[i].y);
    ++n;
  }
  return n > 0 ? sum / double(n) : 0.0;
}

// One bunny scene: rows appended to csv and md.
void bunny_scene(const std::string& file, bool quick, std::ofstream& csv, std::ofstream& md) {
  const LoadedScene scene = load_scene(SPECLINK_DATA_DIR "/scenes/" + file);
  const World& w = scene.world;
  Camera cam = *w.camera();
  cam.width = quick ? 80 : 160;
  cam.height = quick ? 60 : 120;
  std::uint32_t floor = 0;
  for (std::uint32_t i = 0; i < w.object_count(); ++i)
    if (w.object(i).name == "floor") floor = i;
  const std::vector<std::uint8_t> mask = floor_mask(w, cam, floor);
  RenderOptions base_options;
  base_options.caustics = CausticMethod::kNone;
  base_options.samples = 64;
  const Image base = render(w, cam, base_options);
  // Path tracing is unbiased; its two halves (different seeds) bound the reference's noise.
  RenderOptions pt;
  pt.caustics = CausticMethod::kPathTrace;
  pt.samples = quick ? 256 : 1024;
  RenderStats st_a, st_b;
  pt.seed = 7;
  const Image ref_a = render(w, cam, pt, &st_a);
  pt.seed = 8;
  const Image ref_b = render(w, cam, pt, &st_b);
  const double ca = caustic_mean(ref_a, base, mask), cb = caustic_mean(ref_b, base, mask);
  const double ref = 0.5 * (ca + cb), ref_noise = 0.5 * std::abs(ca - cb);
  std::fprintf(stderr,
               "%s: path-traced reference %d + %d spp in %.1f + %.1f s: floor caustic %.5f "
               "+- %.5f (halves %.5f, %.5f)\n",
               file.c_str(), pt.samples, pt.samples, st_a.seconds, st_b.seconds, ref, ref_noise, ca,
               cb);
  // "-session13": 8 photon seeds, only in searches without warm seeds; "-nophotons": none.
  struct Case {
    std::string name;
    CausticMethod method;
    int photon_seeds;
    double photon_skip;
    int samples;
  };
  const int spp = quick ? 2 : 4;
  const int photons = RenderOptions{}.photon_seeds;
  const double skip = RenderOptions{}.photon_skip;
  const std::vector<Case> cases = {
      {"mis", CausticMethod::kMis, photons, skip, spp},
      {"mis", CausticMethod::kMis, photons, skip, 4 * spp},
      {"mis-session13", CausticMethod::kMis, 8, kInf, spp},
      {"connect", CausticMethod::kConnect, photons, skip, spp},
      {"connect-session13", CausticMethod::kConnect, 8, kInf, spp},
      {"connect-nophotons", CausticMethod::kConnect, 0, skip, spp},
      {"path-trace", CausticMethod::kPathTrace, 0, skip, quick ? 64 : 256},
  };
  char head[256];
  std::snprintf(head, sizeof head,
                "\nFloor caustic of %s (%d x %d), against path tracing at 2 x %d spp: "
                "%.5f +- %.5f\n\n| method | spp | seconds | caustic mean | fraction of path "
                "tracing's |\n|---|---|---|---|---|\n",
                file.c_str(), cam.width, cam.height, pt.samples, ref, ref_noise);
  md << head;
  for (const Case& c : cases) {
    RenderOptions o;
    o.caustics = c.method;
    o.samples = c.samples;
    o.photon_seeds = c.photon_seeds;
    o.photon_skip = c.photon_skip;
    RenderStats st;
    const Image im = render(w, cam, o, &st);
    const double m = caustic_mean(im, base, mask);
    std::fprintf(stderr, "  %-18s %4d spp %7.2f s  caustic %.5f = %.3f of path tracing's\n",
                 c.name.c_str(), c.samples, st.seconds, m, m / ref);
    char line[256];
    std::snprintf(line, sizeof line, "%s,%s,%d,%.3f,%.6f,%.6f,%.6f,%.4f\n", file.c_str(),
                  c.name.c_str(), c.samples, st.seconds, m, ref, ref_noise, m / ref);
    csv << line;
    std::snprintf(line, sizeof line, "| %s | %d | %.2f | %.5f | %.3f |\n", c.name.c_str(),
                  c.samples, st.seconds, m, m / ref);
    md << line;
  }
}

// The glass bunny, and the mirror bunny under a small sphere light (bunny-mirror.json's point
// light would give path tracing nothing to see).
int bunny(const std::filesystem::path& out_dir, bool quick) {
  std::ofstream csv(out_dir / "bunny.csv");
  csv << "scene,method,samples,seconds,caustic_mean,reference,reference_noise,fraction\n";
  std::ofstream md(out_dir / "bunny.md");
  for (const char* file : {"bunny-glass.json", "bunny-mirror-sphere-light.json"})
    bunny_scene(file, quick, csv, md);
  std::printf("render_bench: %s, %s\n", (out_dir / "bunny.csv").c_str(),
              (out_dir / "bunny.md").c_str());
  return 0;
}

int main_impl(int argc, char** argv) {
  std::filesystem::path out_dir = "build/bench/render";
  bool quick = false, bunny_only = false, reuse = false;
  double only_light = -1.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--bunny") {
      bunny_only = true;
    } else if (a == "--reuse") {
      reuse = true;
    } else if (a == "--light" && i + 1 < argc) {
      only_light = std::atof(argv[++i]);
    } else if (a.starts_with("--benchmark_out=")) {
      out_dir = std::filesystem::path(a.substr(16)).parent_path() / "render";
    } else if (!a.starts_with("--benchmark")) {
      std::fprintf(stderr,
                   "usage: render_bench [--out DIR] [--quick] [--bunny] [--light R] [--reuse]\n");
      return 2;
    }
  }
  std::filesystem::create_directories(out_dir);
  if (bunny_only) return bunny(out_dir, quick);
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  std::vector<Row> rows;
  for (const double radius : {0.1, 0.5, 0.0}) {
    if (only_light >= 0.0 && std::abs(radius - only_light) > 1e-9) continue;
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
    const std::string stem = point ? "point" : radius == 0.1 ? "sphere" : "sphere-large";
    const std::filesystem::path ref_path = out_dir / ("reference-" + stem + ".exr");
    Image ref;
    if (reuse && std::filesystem::exists(ref_path)) {
      ref = read_exr(ref_path);
      if (ref.width != cam.width || ref.height != cam.height) {
        std::fprintf(stderr, "render_bench: %s is %d x %d, not %d x %d\n", ref_path.c_str(),
                     ref.width, ref.height, cam.width, cam.height);
        return 1;
      }
      std::fprintf(stderr, "%s: reference read from %s\n", light.c_str(), ref_path.c_str());
    } else {
      ref = render(w, cam, ref_options, &ref_stats);
      std::fprintf(stderr, "%s: reference (%s, %d spp, 32 seeds) in %.1f s\n", light.c_str(),
                   std::string(to_string(ref_options.caustics)).c_str(), ref_options.samples,
                   ref_stats.seconds);
      write_exr(ref_path, ref);
      write_png(out_dir / ("reference-" + stem + ".png"), ref);
    }
    // The default mis, mis as session 13 rendered, mis with the unbiased estimator, connections
    // alone (now and as in session 13), and path tracing (stratified: its first direction from
    // the pixel's pattern).
    // "-session13": 8 photon seeds, only in searches without warm seeds (photon_skip infinite).
    struct Series {
      CausticMethod method;
      bool stratified;
      bool unbiased = false;  // ConnectEstimator::kUnbiased with 4 trials per search
      bool session13 = false;
    };
    for (const Series series :
         {Series{CausticMethod::kMis, true}, Series{CausticMethod::kMis, true, false, true},
          Series{CausticMethod::kMis, true, true}, Series{CausticMethod::kConnect, true},
          Series{CausticMethod::kConnect, true, false, true},
          Series{CausticMethod::kPathTrace, true}}) {
      const CausticMethod m = series.method;
      const int max_spp = m != CausticMethod::kPathTrace ? (quick ? 8 : 32) : (quick ? 64 : 1024);
      for (int spp = 1; spp <= max_spp; spp *= 2) {
        RenderOptions o;
        o.caustics = m;
        o.samples = spp;
        o.stratified = series.stratified;
        if (series.session13) {
          o.photon_seeds = 8;
          o.photon_skip = kInf;
        }
        if (series.unbiased) {
          o.estimator = ConnectEstimator::kUnbiased;
          o.connect_seeds = 4;
        }
        o.seed = 1000 + std::uint64_t(spp);
        RenderStats st;
        const Image im = render(w, cam, o, &st);
        Row row{light,
                std::string(to_string(m)) + (series.unbiased ? "-unbiased" : "") +
                    (series.session13 ? "-session13" : "") + (series.stratified ? "" : "-random"),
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
