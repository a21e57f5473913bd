// Render time against error for the caustic techniques, side by side in one run, on six scenes
// at 160 x 120 (80 x 60 with --quick):
//   ball-sphere  a glass ball 1.2 above a diffuse floor under a sphere light of radius 0.1
//   ball-point   the same under a point light of the same power
//   ring         data/scenes/mirror-ring.json (one reflection, point light)
//   bunny-glass  data/scenes/bunny-glass.json (the ten raw range scans as glass, sphere light)
//   bunny-mirror data/scenes/bunny-mirror-sphere-light.json (the same scans as a mirror)
//   glints       data/scenes/gaussian-mirror-plane.json (a normal-mapped mirror: many solutions,
//                each with a small basin; one reflection, sphere light)
// Methods: the default (mis on the camera side, light tracing where the planner picks it),
// mis alone, connections alone, path tracing alone (the baseline; not under point lights, whose
// caustics it cannot see) and light tracing alone (16 photons per pixel and sample), each at
// doubling samples per pixel until a render takes longer than --max-seconds.
// Scored over the pixels whose whole area sees the floor directly, against a reference that no
// method under test shares: under sphere lights path tracing (two halves of --reference-spp
// each, different seeds), under point lights a photon-binning truth (tests/bench/render_truth.h,
// analytic, its own two halves). The error is the relative RMSE with the reference's own noise
// taken out: mean (a - r)^2 - mean (r_a - r_b)^2 / 4 is an unbiased estimate of a's mean squared
// error when r = (r_a + r_b) / 2 is unbiased and independent of a.
// Writes render.csv, render.md (tables, and the default's error against path tracing's at equal
// time), render.png (error against time, one panel per scene) and the last image of each method.
//
// --cycles: ball-sphere against Blender Cycles (scripts/cycles_ball.py: path tracing, and its
// manifold next-event estimation) over the whole image, and where speclink and Cycles differ
// (the focus against the rest; in the focus, speclink's default against its own light tracing
// alone), cycles.md; skipped without blender.
// --ratios: the planner's photon count against fixed ones (ratios.md).
// --point-limit: both bunnies' point-light caustics against path tracing under sphere lights of
// the same intensity shrinking toward the point, and its limit at r = 0 (point-limit.md; --only
// bunny-mirror or bunny-glass for one).
// --convergence: the default on ball-point at 16, 64 and 256 spp over three seeds (how its error
// falls with samples; 1 / sqrt(N) gives 2x per 4x), convergence.md.
// --fixed-cost: where the default's time goes before its first sample (the caustic guide, light
// tracing's pilot, the camera pass's pilot) against its light tracing and camera pass, and the
// plan (the first light's), at 1, 2, 4 and 16 spp (until a render takes longer than
// --max-seconds), fixed-cost.md.
// --split: the default with its camera split against the same without it (camera_split 1) on
// the sphere-light scenes, over the whole image, the floor and the rest, split.md.
// --whole: the main tables scored over the whole image instead of the floor (sphere-light
// scenes only: the point lights' photon truth covers the floor alone).
// --scene FILE.json (repeatable): the main tables on these scene files instead of the six, over
// the whole image (--whole implied), e.g. every bundled scene under a sphere or quad light;
// scenes under a point light are skipped.
//
// Not a Google Benchmark program (each row is a whole render); it accepts and ignores
// --benchmark_* flags so that scripts/run_benchmarks.sh can run it with the others.
//   render_bench [--out DIR] [--quick] [--only SCENE] [--methods A,B] [--max-seconds S]
//                [--reference-spp N]
//                [--convergence] [--cycles] [--ratios] [--point-limit] [--fixed-cost] [--split]
//                [--reuse] [--whole] [--scene FILE.json ...]
// --reuse: read each reference from DIR where an earlier run wrote it (same size), and with
// --cycles also the Cycles renders there.
// --methods: only these (comma-separated: default, mis, connect, path-trace, light-trace).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "bench/render_scenes.h"
#include "bench/render_truth.h"
#include "speclink/io/file_bytes.h"
#include "speclink/render/image.h"
#include "speclink/render/integrator.h"
#include "speclink/render/planner.h"

namespace speclink {
namespace {

using render_bench::BenchScene;
using render_bench::equal_time_ratios;
using render_bench::make_reference;
using render_bench::mean3;
using render_bench::object_named;
using render_bench::Reference;
using render_bench::Row;
using render_bench::scene_options;
using render_bench::scenes;
using render_bench::Score;
using render_bench::score;
using render_bench::write_csv_and_plot;

struct Method {
  std::string name;
  CausticMethod caustics;
  double light_paths;
  int first_spp;
};

int convergence(const std::filesystem::path& dir, bool quick, bool reuse, int ref_spp) {
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  std::vector<BenchScene> all = scenes(width, height, "ball-point");
  BenchScene& s = all.front();
  const std::vector<std::uint8_t> mask = truth::interior_floor_mask(s.world, s.camera, s.floor);
  const Reference ref = make_reference(s, mask, dir, reuse, ref_spp, quick);
  std::ofstream md(dir / "convergence.md");
  md << "Default method on ball-point (" << width << " x " << height
     << "), relative RMSE over the floor against " << ref.how << "\n\n"
     << "| seed | spp | seconds | rel. RMSE | rel. mean error | RMSE ratio to 4x fewer spp |\n"
     << "|---|---|---|---|---|---|\n";
  for (std::uint64_t seed : {1, 2, 3}) {
    double previous = 0.0;
    for (const int spp : {16, 64, 256}) {
      RenderOptions o = scene_options(s);
      o.samples = spp;
      o.seed = seed;
      RenderStats st;
      const Image im = render(s.world, s.camera, o, &st);
      const Score sc = score(im, ref, mask);
      char line[256];
      std::snprintf(
          line, sizeof line, "| %llu | %d | %.2f | %.4f | %+.4f | %s |\n", (unsigned long long)seed,
          spp, st.seconds, sc.rel_rmse, sc.rel_mean,
          previous > 0.0 ? std::to_string(previous / sc.rel_rmse).substr(0, 4).c_str() : "");
      md << line;
      std::fprintf(stderr, "convergence seed %llu %4d spp %7.2f s  rel RMSE %.4f mean %+.4f\n",
                   (unsigned long long)seed, spp, st.seconds, sc.rel_rmse, sc.rel_mean);
      previous = sc.rel_rmse;
    }
  }
  std::printf("render_bench: %s\n", (dir / "convergence.md").c_str());
  return 0;
}

// --split: the default with its camera split (RenderOptions::camera_split auto) against the same
// without it (1) on the sphere-light scenes, at doubling spp until a render takes longer than
// --max-seconds, scored against path tracing over the whole image, the floor seen directly and
// the rest (what is seen in and through mirrors and glass, the lights, the background), and at
// equal time; each row the root mean squared error over kSplitSeeds seeds; split.md, split.csv
// and split.png (whole image).
constexpr std::uint64_t kSplitSeeds = 3;
int split_sweep(const std::filesystem::path& dir, bool quick, bool reuse, int ref_spp,
                double max_seconds, const std::string& only) {
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  std::ofstream md(dir / "split.md");
  std::vector<Row> rows;
  for (BenchScene& s : scenes(width, height, only)) {
    if (s.point) continue;  // the photon truth covers the floor alone
    const std::vector<std::uint8_t> all(std::size_t(width) * height, 1);
    const std::vector<std::uint8_t> floor = truth::interior_floor_mask(s.world, s.camera, s.floor);
    std::vector<std::uint8_t> rest(floor.size());
    for (std::size_t i = 0; i < rest.size(); ++i) rest[i] = !floor[i];
    const Reference ref = make_reference(s, all, dir, reuse, ref_spp, quick);
    std::fprintf(stderr, "%s: reference %s (%.1f s)\n", s.name.c_str(), ref.how.c_str(),
                 ref.seconds);
    md << "\n### " << s.name << " (" << width << " x " << height << ", reference: " << ref.how
       << "; its own rel. noise " << score(ref.a, ref, all).ref_noise << " whole, "
       << score(ref.a, ref, rest).ref_noise << " rest)\n\n"
       << "| camera split | spp | seconds | split samples (per render) | rel. RMSE, whole | rel. "
          "mean, whole | "
          "rel. RMSE, floor | rel. RMSE, rest | rel. mean, rest |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    std::vector<Row> rest_rows, floor_rows;
    for (const int split : {RenderOptions::kAutoSplit, 1}) {
      const std::string name = split == 1 ? "no-split" : "default";
      for (int spp = 1;; spp *= 2) {
        // Over kSplitSeeds seeds: the mean squared errors (heavy-tailed pixels make one render's
        // error a matter of luck), the mean time.
        Row row{s.name, name, spp, 0.0, {}, 0}, rest_row = row, floor_row = row;
        std::uint64_t split_samples = 0;
        for (std::uint64_t seed = 0; seed < kSplitSeeds; ++seed) {
          RenderOptions o = scene_options(s);
          o.camera_split = split;
          o.samples = spp;
          o.seed = 1000 + std::uint64_t(spp) + 100000 * seed;
          RenderStats st;
          const Image im = render(s.world, s.camera, o, &st);
          split_samples += st.split_samples;
          for (auto [r, mask] : {std::pair{&row, &all}, {&rest_row, &rest}, {&floor_row, &floor}}) {
            const Score sc = score(im, ref, *mask);
            r->seconds += st.seconds / kSplitSeeds;
            r->s.rel_rmse += sc.rel_rmse * sc.rel_rmse / kSplitSeeds;
            r->s.rel_mean += sc.rel_mean / kSplitSeeds;
          }
        }
        for (Row* r : {&row, &rest_row, &floor_row}) r->s.rel_rmse = std::sqrt(r->s.rel_rmse);
        rows.push_back(row);
        rest_rows.push_back(rest_row);
        floor_rows.push_back(floor_row);
        char line[256];
        std::snprintf(
            line, sizeof line, "| %s | %d | %.2f | %llu | %.4f | %+.4f | %.4f | %.4f | %+.4f |\n",
            name.c_str(), spp, row.seconds, (unsigned long long)(split_samples / kSplitSeeds),
            row.s.rel_rmse, row.s.rel_mean, floor_row.s.rel_rmse, rest_row.s.rel_rmse,
            rest_row.s.rel_mean);
        md << line;
        std::fprintf(stderr, "  %-9s %5d spp %8.2f s  whole %.4f %+.4f  floor %.4f  rest %.4f\n",
                     name.c_str(), spp, row.seconds, row.s.rel_rmse, row.s.rel_mean,
                     floor_row.s.rel_rmse, rest_row.s.rel_rmse);
        if (row.seconds > max_seconds || spp >= 1 << 16) break;
      }
    }
    for (const auto& [what, series] :
         {std::pair{"whole image", &rows}, {"floor", &floor_rows}, {"rest", &rest_rows}}) {
      md << "\nAt equal time, " << what << ", rel. RMSE with the split / without:"
         << equal_time_ratios(*series, s.name, "default", "no-split",
                              {2.0, 5.0, 10.0, 30.0, 60.0, 120.0})
         << "\n";
    }
    md.flush();
  }
  write_csv_and_plot(dir / "split.csv", rows, "relative RMSE over the whole image");
  std::printf("render_bench: %s\n", (dir / "split.md").c_str());
  return 0;
}

// The render time scripts/cycles_ball.py printed in its log ("seconds: S"), or -1.
double cycles_seconds(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::string line;
  double seconds = -1.0;
  while (std::getline(in, line))
    if (line.starts_with("seconds: ")) seconds = std::atof(line.c_str() + 9);
  return seconds;
}

// Runs scripts/cycles_ball.py in Blender; the render's seconds, or a negative number if it failed.
double run_cycles(const std::filesystem::path& out, int spp, int seed, bool mnee, double radius,
                  int width, int height) {
  const std::filesystem::path log = out.string() + ".log";
  char cmd[1024];
  std::snprintf(cmd, sizeof cmd,
                "blender -b --factory-startup --python " SPECLINK_SOURCE_DIR
                "/scripts/cycles_ball.py -- --out '%s' --samples %d --seed %d --light-radius %g "
                "--width %d --height %d %s > '%s' 2>&1",
                out.c_str(), spp, seed, radius, width, height, mnee ? "--mnee" : "", log.c_str());
  if (std::system(cmd) != 0) return -1.0;
  return cycles_seconds(log);
}

// --cycles: the glass ball under the sphere light of radius 0.1 against Blender Cycles, over the
// whole image, against Cycles' path tracing at 2 x --reference-spp (default 8192), noise-corrected.
int cycles(const std::filesystem::path& dir, bool quick, bool reuse, int ref_spp) {
  if (std::system("command -v blender > /dev/null 2>&1") != 0) {
    std::printf("render_bench --cycles: blender not found, nothing compared\n");
    return 0;
  }
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  Reference ref;
  const std::filesystem::path ra = dir / "cycles-reference-a.exr",
                              rb = dir / "cycles-reference-b.exr";
  if (!(reuse && std::filesystem::exists(ra) && std::filesystem::exists(rb))) {
    const double ta = run_cycles(ra, ref_spp, 1, false, 0.1, width, height);
    const double tb = run_cycles(rb, ref_spp, 2, false, 0.1, width, height);
    std::fprintf(stderr, "cycles reference: 2 x %d spp in %.1f + %.1f s\n", ref_spp, ta, tb);
    if (ta < 0.0 || tb < 0.0) return 1;
  }
  ref.a = read_exr(ra);
  ref.b = read_exr(rb);
  ref.how = "Cycles path tracing, 2 x " + std::to_string(ref_spp) + " spp";
  const std::vector<std::uint8_t> all(std::size_t(width) * height, 1);
  std::vector<BenchScene> sc = scenes(width, height, "ball-sphere");
  const std::vector<std::uint8_t> floor =
      truth::interior_floor_mask(sc.front().world, sc.front().camera, sc.front().floor);
  // The rest: every pixel that does not see the floor directly (the ball, what is seen through
  // it, the floor's far edge and the black background).
  std::vector<std::uint8_t> rest(floor.size());
  for (std::size_t i = 0; i < rest.size(); ++i) rest[i] = !floor[i];
  std::vector<Row> rows, floor_rows;
  std::ofstream md(dir / "cycles.md");
  md << "Glass ball under the sphere light of radius 0.1 (" << width << " x " << height
     << "), against " << ref.how << " (its own rel. noise " << score(ref.a, ref, all).ref_noise
     << " over the whole image, " << score(ref.a, ref, floor).ref_noise
     << " over the floor seen directly, " << score(ref.a, ref, rest).ref_noise
     << " over the rest)\n\n"
     << "| renderer | spp | seconds | rel. RMSE, whole image | rel. mean error | rel. RMSE, floor "
        "| rel. mean error, floor | rel. RMSE, the rest | rel. mean error, the rest |\n"
        "|---|---|---|---|---|---|---|---|---|\n";
  const auto add = [&](const std::string& name, int spp, double seconds, const Image& im) {
    Row row{"ball-sphere", name, spp, seconds, score(im, ref, all), 0};
    Row floor_row{"ball-sphere", name, spp, seconds, score(im, ref, floor), 0};
    const Score rest_score = score(im, ref, rest);
    rows.push_back(row);
    floor_rows.push_back(floor_row);
    char line[256];
    std::snprintf(line, sizeof line,
                  "| %s | %d | %.2f | %.4f | %+.4f | %.4f | %+.4f | %.4f | %+.4f |\n", name.c_str(),
                  spp, seconds, row.s.rel_rmse, row.s.rel_mean, floor_row.s.rel_rmse,
                  floor_row.s.rel_mean, rest_score.rel_rmse, rest_score.rel_mean);
    md << line;
    std::fprintf(stderr, "  %-22s %5d spp %8.2f s  rel. RMSE %.4f  mean %+.4f  floor %.4f %+.4f\n",
                 name.c_str(), spp, seconds, row.s.rel_rmse, row.s.rel_mean, floor_row.s.rel_rmse,
                 floor_row.s.rel_mean);
  };
  // With --reuse, a Cycles render already in DIR (with its log's time) is read, not run again.
  const auto cycles_render = [&](const std::filesystem::path& p, int spp, bool mnee) {
    if (reuse && std::filesystem::exists(p))
      if (const double seconds = cycles_seconds(p.string() + ".log"); seconds >= 0.0)
        return seconds;
    return run_cycles(p, spp, 3, mnee, 0.1, width, height);
  };
  for (const int spp : {16, 64, 256, 1024, 4096, 8192}) {
    if (quick && spp > 256) break;
    const std::filesystem::path p = dir / ("cycles-pt-" + std::to_string(spp) + ".exr");
    const double t = cycles_render(p, spp, false);
    if (t >= 0.0) add("cycles path tracing", spp, t, read_exr(p));
  }
  for (const int spp : {16, 64, 256}) {
    const std::filesystem::path p = dir / ("cycles-mnee-" + std::to_string(spp) + ".exr");
    const double t = cycles_render(p, spp, true);
    if (t >= 0.0) add("cycles mnee", spp, t, read_exr(p));
  }
  Image longest;  // speclink's default at its most samples
  for (const int spp : {1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024}) {
    RenderOptions o = scene_options(sc.front());
    o.samples = spp;
    o.seed = 500 + std::uint64_t(spp);
    RenderStats st;
    longest = render(sc.front().world, sc.front().camera, o, &st);
    add("speclink default", spp, st.seconds, longest);
    if (spp == 16) {
      write_png(dir / "cycles-speclink-16.png", longest);
      write_exr(dir / "cycles-speclink-16.exr", longest);
    }
  }
  // Where the renderers differ: the focus (floor pixels above 10x the floor's mean in the
  // reference) against the rest, and there speclink's default against speclink's own light
  // tracing alone (camera paths and photons, no connection, no light image), which shares no
  // estimator with it.
  {
    RenderOptions o = scene_options(sc.front());
    o.caustics = CausticMethod::kPathTrace;
    o.light_image_samples = 0;
    o.samples = quick ? 256 : 4096;
    o.seed = 900;
    RenderStats st;
    const Image traced = render(sc.front().world, sc.front().camera, o, &st);
    double floor_sum = 0.0, floor_n = 0.0;
    for (std::size_t i = 0; i < floor.size(); ++i)
      if (floor[i]) {
        floor_sum += 0.5 * (mean3(ref.a.pixels[i]) + mean3(ref.b.pixels[i]));
        floor_n += 1.0;
      }
    std::vector<std::uint8_t> focus(floor.size()), off_focus(floor.size());
    double se = 0.0, sum_traced = 0.0, sum_default = 0.0;
    for (std::size_t i = 0; i < floor.size(); ++i) {
      const double r = 0.5 * (mean3(ref.a.pixels[i]) + mean3(ref.b.pixels[i]));
      focus[i] = floor[i] && r > 10.0 * floor_sum / floor_n;
      off_focus[i] = !focus[i];
      if (!focus[i]) continue;
      const double d = mean3(longest.pixels[i]) - mean3(traced.pixels[i]);
      se += d * d;
      sum_traced += mean3(traced.pixels[i]);
      sum_default += mean3(longest.pixels[i]);
    }
    const double n = double(std::count(focus.begin(), focus.end(), 1));
    const Score in = score(longest, ref, focus), out = score(longest, ref, off_focus);
    char line[640];
    std::snprintf(line, sizeof line,
                  "\nWhere speclink's default (its last row) and Cycles differ: in the focus (%.0f "
                  "floor pixels above 10x the floor's mean), rel. RMSE %.4f and mean %+.4f "
                  "(Cycles' own noise there %.4f); everywhere else, rel. RMSE %.4f and mean "
                  "%+.4f. In the focus, speclink's default against speclink's light tracing alone "
                  "(%d spp, %.0f s; no connection, no light image): rel. RMSE %.4f, sums %+.4f "
                  "apart.\n",
                  n, in.rel_rmse, in.rel_mean, in.ref_noise, out.rel_rmse, out.rel_mean, o.samples,
                  st.seconds, std::sqrt(se / n) / (sum_traced / n),
                  (sum_default - sum_traced) / sum_traced);
    md << line;
  }
  for (const auto* set : {&rows, &floor_rows}) {
    md << "\nAt equal time, rel. RMSE of speclink / of Cycles path tracing, "
       << (set == &rows ? "whole image" : "floor") << ":"
       << equal_time_ratios(*set, "ball-sphere", "speclink default", "cycles path tracing",
                            {1.0, 2.0, 5.0, 10.0, 30.0, 60.0})
       << "\n";
  }
  // The plot: one panel for the whole image, one for the floor.
  std::vector<Row> both;
  for (Row r : rows) {
    r.scene = "ball-sphere (whole image)";
    both.push_back(r);
  }
  for (Row r : floor_rows) {
    r.scene = "ball-sphere (floor)";
    both.push_back(r);
  }
  write_csv_and_plot(dir / "cycles.csv", both, "relative RMSE against the Cycles reference");
  std::printf("render_bench: %s, %s\n", (dir / "cycles.md").c_str(), (dir / "cycles.csv").c_str());
  return 0;
}

// --ratios: the planner's photon count against a sweep of fixed ones (photons per pixel and
// sample, the camera side as the default's), at 4 spp: the efficiency 1 / (rel. RMSE^2 x time)
// of each over the floor, ratios.md.
int ratios(const std::filesystem::path& dir, bool quick, bool reuse, int ref_spp,
           const std::string& only) {
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  std::ofstream md(dir / "ratios.md");
  md << "| scene | photons per pixel and sample | seconds | rel. RMSE | efficiency / best |\n"
     << "|---|---|---|---|---|\n";
  for (BenchScene& s : scenes(width, height, only)) {
    const std::vector<std::uint8_t> mask = truth::interior_floor_mask(s.world, s.camera, s.floor);
    const Reference ref = make_reference(s, mask, dir, reuse, ref_spp, quick);
    struct Point {
      std::string label;
      double seconds, rmse;
    };
    std::vector<Point> pts;
    for (const double r : {RenderOptions::kAutoLightPaths, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0}) {
      RenderOptions o = scene_options(s);
      o.samples = 4;
      o.light_paths = r;
      o.seed = 77;
      RenderStats st;
      RenderPlan plan;
      const Image im = render(s.world, s.camera, o, &st, {}, &plan);
      char label[64];
      std::snprintf(label, sizeof label, r < 0.0 ? "auto (%.3g)" : "%.3g",
                    plan.lights.empty() ? 0.0 : plan.lights[0].photons_per_sample);
      pts.push_back({label, st.seconds, score(im, ref, mask).rel_rmse});
      std::fprintf(stderr, "  %s %-12s %7.2f s  rel. RMSE %.4f\n", s.name.c_str(), label,
                   st.seconds, pts.back().rmse);
    }
    double best = 0.0;
    for (const Point& p : pts) best = std::max(best, 1.0 / (p.rmse * p.rmse * p.seconds));
    for (const Point& p : pts) {
      char line[256];
      std::snprintf(line, sizeof line, "| %s | %s | %.2f | %.4f | %.2f |\n", s.name.c_str(),
                    p.label.c_str(), p.seconds, p.rmse, 1.0 / (p.rmse * p.rmse * p.seconds) / best);
      md << line;
    }
    md.flush();
  }
  std::printf("render_bench: %s\n", (dir / "ratios.md").c_str());
  return 0;
}

// --point-limit: both raw-scan bunnies under a point light, whose caustic no path can reach,
// against the limit of path tracing under sphere lights of the same intensity (radiance
// I / (pi r^2)) as r shrinks: the mirror bunny's own point light (data/scenes/bunny-mirror.json),
// and the glass bunny's sphere light (bunny-glass.json) as a point of its intensity. The caustic
// over the floor mask is the render minus the same light's direct light alone (--caustics none,
// no light paths). Path tracing at --reference-spp in two halves gives each radius's caustic and
// its noise; the limit is the weighted least-squares line through (r^2, caustic) at r = 0 (the
// floor's mean caustic is even in r: a sphere light blurs the point light's caustic by a kernel
// of radius proportional to r), with its standard error. point-limit.md.
struct PointLimitScene {
  const char* name;
  const char* file;      // in data/scenes
  const char* light;     // the light as the file states it, replaced for each variant
  const char* position;  // the point's position, "[x, y, z]"
  double intensity;      // W / sr
};

int point_limit(const std::filesystem::path& dir, bool quick, int ref_spp,
                const std::string& only) {
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  const PointLimitScene limit_scenes[] = {
      {"bunny-mirror", "bunny-mirror.json",
       R"({"name": "key", "type": "point", "position": [-1.5, -2, 3], "intensity": 40})",
       "[-1.5, -2, 3]", 40.0},
      {"bunny-glass", "bunny-glass.json",
       R"({"name": "key", "type": "sphere", "center": [-1.2, -1.0, 3.0], "radius": 0.15, )"
       R"("radiance": 400})",
       "[-1.2, -1.0, 3.0]", 400.0 * std::numbers::pi * 0.15 * 0.15},
  };
  const double radii[] = {0.3, 0.2, 0.15, 0.1, 0.075};
  std::ofstream md(dir / "point-limit.md");
  md << "Raw-scan bunnies (" << width << " x " << height
     << "): the floor's mean caustic (render minus direct light) under a point light and under "
        "sphere lights of the same intensity; path tracing "
     << ref_spp
     << " spp per radius in two halves (+- half their difference); the limit at r = 0 from the "
        "weighted least-squares line in r^2 (+- its standard error)\n\n"
     << "| scene | light | method | spp | seconds | floor caustic | +- | / point default |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const PointLimitScene& ps : limit_scenes) {
    if (!only.empty() && only != ps.name) continue;
    const std::filesystem::path file = std::filesystem::path(SPECLINK_DATA_DIR "/scenes") / ps.file;
    const std::string text(FileBytes(file).view());  // throws FileError naming the file
    const std::size_t at = text.find(ps.light);
    if (at == std::string::npos) {
      std::fprintf(stderr, "render_bench --point-limit: %s: its light changed\n", file.c_str());
      return 1;
    }
    double point_caustic = 0.0;
    const auto add = [&](const char* light, const char* method, int spp, double seconds,
                         double caustic, double err) {
      char line[320];
      std::snprintf(
          line, sizeof line, "| %s | %s | %s | %s | %s | %.5f | %s | %s |\n", ps.name, light,
          method, spp > 0 ? std::to_string(spp).c_str() : "",
          seconds > 0.0 ? std::to_string(seconds).substr(0, 5).c_str() : "", caustic,
          err > 0.0 ? std::to_string(err).substr(0, 7).c_str() : "",
          point_caustic > 0.0 ? std::to_string(caustic / point_caustic).substr(0, 5).c_str() : "");
      md << line;
      md.flush();
      std::fprintf(stderr, "point-limit %s %s %s %d spp: %.1f s, floor caustic %.5f +- %.5f\n",
                   ps.name, light, method, spp, seconds, caustic, err);
    };
    std::vector<double> r2, c, sigma;
    std::vector<double> lights = {0.0};
    lights.insert(lights.end(), std::begin(radii), std::end(radii));
    for (const double& radius : lights) {
      char light[256];
      if (radius > 0.0)
        std::snprintf(light, sizeof light,
                      R"({"name": "key", "type": "sphere", "center": %s, "radius": %g, )"
                      R"("radiance": %.9g})",
                      ps.position, radius, ps.intensity / (std::numbers::pi * radius * radius));
      else
        std::snprintf(light, sizeof light,
                      R"({"name": "key", "type": "point", "position": %s, "intensity": %.9g})",
                      ps.position, ps.intensity);
      std::string variant = text;
      variant.replace(at, std::strlen(ps.light), light);
      LoadedScene loaded = load_scene_string(variant, file.parent_path(), file.filename().string());
      Camera cam = *loaded.world.camera();
      cam.width = width;
      cam.height = height;
      const std::vector<std::uint8_t> mask =
          truth::interior_floor_mask(loaded.world, cam, object_named(loaded.world, "floor"));
      const auto floor_mean = [&](const Image& im) {
        double sum = 0.0;
        std::size_t n = 0;
        for (std::size_t i = 0; i < im.pixels.size(); ++i)
          if (mask[i]) sum += mean3(im.pixels[i]), ++n;
        return sum / double(std::max<std::size_t>(n, 1));
      };
      // Each light's renders get seeds of their own (nested spheres traced with the same
      // random numbers would share their errors); the direct light alone in two halves too, so
      // that each half's caustic carries its noise.
      const std::uint64_t seed = 21 + 4 * std::uint64_t(&radius - lights.data());
      RenderOptions direct;
      direct.caustics = CausticMethod::kNone;
      direct.light_paths = 0.0;
      direct.samples = 32;
      direct.seed = seed + 2;
      const double da = floor_mean(render(loaded.world, cam, direct));
      direct.seed = seed + 3;
      const double db = floor_mean(render(loaded.world, cam, direct));
      const double d = 0.5 * (da + db);
      char name[32];
      std::snprintf(name, sizeof name, radius > 0.0 ? "sphere r %g" : "point", radius);
      if (radius == 0.0) {
        for (const int spp : {16, 4}) {
          RenderOptions o;
          o.samples = quick ? spp / 4 : spp;
          RenderStats st;
          const double caustic = floor_mean(render(loaded.world, cam, o, &st)) - d;
          if (point_caustic == 0.0) point_caustic = caustic;
          add(name, "default", o.samples, st.seconds, caustic, 0.0);
        }
      } else {
        RenderOptions o;
        o.caustics = CausticMethod::kPathTrace;
        o.light_paths = 0.0;
        o.light_image_samples = 0;
        o.samples = std::max(1, ref_spp / 2);
        RenderStats sa, sb;
        o.seed = seed;
        const double a = floor_mean(render(loaded.world, cam, o, &sa)) - da;
        o.seed = seed + 1;
        const double b = floor_mean(render(loaded.world, cam, o, &sb)) - db;
        add(name, "path-trace", 2 * o.samples, sa.seconds + sb.seconds, 0.5 * (a + b),
            0.5 * std::abs(a - b));
        r2.push_back(radius * radius);
        c.push_back(0.5 * (a + b));
        sigma.push_back(0.5 * std::abs(a - b));
      }
    }
    // c = c0 + c2 r^2 by weighted least squares. Path tracing's noise under a sphere light of
    // fixed intensity grows as 1 / r (a path meets it with probability ~ r^2 and carries its
    // radiance ~ 1 / r^2), so sigma_i = s r_0 / r_i, with s^2 pooled from every radius's halves
    // ((a - b)^2 / 4 estimates the variance of their mean) rather than one draw each. c0's
    // standard error from those weights, scaled up by sqrt(chi^2 / (n - 2)) where the points
    // scatter about the line more than their noise says (a misfit of the model, or a noise
    // estimate drawn low).
    const std::size_t n = r2.size();
    double s2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) s2 += sigma[i] * sigma[i] * r2[i] / r2[0];
    s2 /= double(n);
    double sw = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
    const auto weight = [&](std::size_t i) { return r2[i] / (r2[0] * s2); };
    for (std::size_t i = 0; i < n; ++i) {
      const double w = weight(i);
      sw += w, sx += w * r2[i], sy += w * c[i], sxx += w * r2[i] * r2[i], sxy += w * r2[i] * c[i];
    }
    const double det = sw * sxx - sx * sx;
    if (n < 3 || !(s2 > 0.0) || !(det > 0.0)) {
      md << "\n(" << ps.name << ": no limit: " << n
         << " radii with a noise estimate of zero or too few to fit)\n\n";
      std::fprintf(stderr, "point-limit %s: no limit (noise estimate zero or too few radii)\n",
                   ps.name);
      continue;
    }
    const double c0 = (sxx * sy - sx * sxy) / det, c2 = (sw * sxy - sx * sy) / det;
    double chi2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double res = c[i] - (c0 + c2 * r2[i]);
      chi2 += weight(i) * res * res;
    }
    const double reduced = chi2 / double(n - 2);
    const double se = std::sqrt(sxx / det * std::max(1.0, reduced));
    char label[64];
    std::snprintf(label, sizeof label, "limit of path tracing (chi^2/dof %.2f)", reduced);
    add("r -> 0", label, 0, 0.0, c0, se);
  }
  std::printf("render_bench: %s\n", (dir / "point-limit.md").c_str());
  return 0;
}

// --fixed-cost: the default's phases, in seconds and in counted rays (RenderPlan), per scene.
int fixed_cost(const std::filesystem::path& dir, bool quick, const std::string& only,
               double max_seconds) {
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  std::ofstream md(dir / "fixed-cost.md");
  md << "The default's phases at " << width << " x " << height
     << ": seconds (and counted rays, millions)\n\n"
     << "| scene | spp | guide | photon pilot | camera pilot | pilot layout | light tracing | "
        "camera pass | total | camera pilot / render estimate | photons per pixel and sample | "
        "tiles light-traced / camera side / paths alone |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (BenchScene& s : scenes(width, height, only)) {
    for (const int spp : {1, 2, 4, 16}) {
      RenderOptions o = scene_options(s);
      o.samples = spp;
      o.seed = 1000 + std::uint64_t(spp);
      RenderStats st;
      RenderPlan plan;
      render(s.world, s.camera, o, &st, {}, &plan);
      const LightPlan lp = plan.lights.empty() ? LightPlan{} : plan.lights.front();
      const double camera_pass =
          st.seconds - st.guide_seconds - st.pilot_seconds - st.light_seconds;
      const double render_cost = double(st.rays) + kSolverRayCost * double(st.solver_rays);
      char line[512];
      std::snprintf(
          line, sizeof line,
          "| %s | %d | %.2f (%.1f) | %.2f (%.1f) | %.2f (%.1f) | %d px, %d each | %.2f | "
          "%.2f | %.2f (render %.1f) | %.3f | %.3g | %zu / %zu / %zu |\n",
          s.name.c_str(), spp, st.guide_seconds, plan.guide_cost * 1e-6, plan.pilot_photon_seconds,
          plan.pilot_photon_cost * 1e-6, plan.pilot_camera_seconds, plan.pilot_camera_cost * 1e-6,
          plan.pilot_tile, plan.pilot_pixels, st.light_seconds, camera_pass, st.seconds,
          render_cost * 1e-6,
          plan.render_cost_estimate > 0.0 ? plan.pilot_camera_cost / plan.render_cost_estimate
                                          : 0.0,
          lp.photons_per_sample, lp.tiles_traced, lp.tiles_camera, lp.tiles_paths_only);
      md << line;
      md.flush();
      std::fprintf(stderr, "%s", line);
      if (st.seconds > max_seconds) break;
    }
  }
  std::printf("render_bench: %s\n", (dir / "fixed-cost.md").c_str());
  return 0;
}

int main_impl(int argc, char** argv) {
  std::filesystem::path out_dir = "build/bench/render";
  bool quick = false, reuse = false, conv = false, cyc = false, ratio_sweep = false, limit = false,
       fixed = false, split = false, whole = false;
  double max_seconds = 120.0;
  int ref_spp = 8192;
  std::string only, method_list;
  std::vector<std::filesystem::path> scene_files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--reuse") {
      reuse = true;
    } else if (a == "--convergence") {
      conv = true;
    } else if (a == "--cycles") {
      cyc = true;
    } else if (a == "--ratios") {
      ratio_sweep = true;
    } else if (a == "--point-limit") {
      limit = true;
    } else if (a == "--fixed-cost") {
      fixed = true;
    } else if (a == "--split") {
      split = true;
    } else if (a == "--whole") {
      whole = true;
    } else if (a == "--scene" && i + 1 < argc) {
      scene_files.emplace_back(argv[++i]);
      whole = true;
    } else if (a == "--only" && i + 1 < argc) {
      only = argv[++i];
    } else if (a == "--methods" && i + 1 < argc) {
      method_list = "," + std::string(argv[++i]) + ",";
    } else if (a == "--max-seconds" && i + 1 < argc) {
      max_seconds = std::atof(argv[++i]);
    } else if (a == "--reference-spp" && i + 1 < argc) {
      ref_spp = std::atoi(argv[++i]);
    } else if (a.starts_with("--benchmark_out=")) {
      out_dir = std::filesystem::path(a.substr(16)).parent_path() / "render";
    } else if (!a.starts_with("--benchmark")) {
      std::fprintf(stderr,
                   "usage: render_bench [--out DIR] [--quick] [--only SCENE] [--methods A,B]\n"
                   "                    [--max-seconds S]\n"
                   "                    [--reference-spp N] [--convergence] [--cycles] [--ratios]\n"
                   "                    [--point-limit] [--fixed-cost] [--split] [--whole]\n"
                   "                    [--reuse] [--scene FILE.json ...]\n");
      return 2;
    }
  }
  if (quick) {
    max_seconds = std::min(max_seconds, 10.0);
    ref_spp = std::min(ref_spp, 1024);
  }
  std::filesystem::create_directories(out_dir);
  if (conv) return convergence(out_dir, quick, reuse, ref_spp);
  if (cyc) return cycles(out_dir, quick, reuse, ref_spp);
  if (ratio_sweep) return ratios(out_dir, quick, reuse, ref_spp, only);
  if (limit) return point_limit(out_dir, quick, ref_spp, only);
  if (fixed) return fixed_cost(out_dir, quick, only, max_seconds);
  if (split) return split_sweep(out_dir, quick, reuse, ref_spp, max_seconds, only);
  const int width = quick ? 80 : 160, height = quick ? 60 : 120;
  const std::vector<Method> methods = {
      {"default", CausticMethod::kMis, RenderOptions::kAutoLightPaths, 1},
      {"mis", CausticMethod::kMis, 0.0, 1},
      {"connect", CausticMethod::kConnect, 0.0, 1},
      {"path-trace", CausticMethod::kPathTrace, 0.0, 16},
      {"light-trace", CausticMethod::kPathTrace, 16.0, 1},
  };
  std::vector<Row> rows;
  std::ofstream md(out_dir / "render.md");
  std::vector<BenchScene> list;
  if (scene_files.empty()) list = scenes(width, height, only);
  for (const std::filesystem::path& f : scene_files) {
    list.push_back(render_bench::scene_file(f, width, height));
    if (list.back().point) {
      std::fprintf(stderr, "%s: a point light, which path tracing cannot see: skipped\n",
                   f.c_str());
      list.pop_back();
    }
  }
  for (BenchScene& s : list) {
    if (whole && s.point) continue;  // the photon truth covers the floor alone
    const std::vector<std::uint8_t> mask =
        whole ? std::vector<std::uint8_t>(std::size_t(width) * height, 1)
              : truth::interior_floor_mask(s.world, s.camera, s.floor);
    const Reference ref = make_reference(s, mask, out_dir, reuse, ref_spp, quick);
    std::fprintf(stderr, "%s: reference %s (%.1f s)\n", s.name.c_str(), ref.how.c_str(),
                 ref.seconds);
    const Score noise = score(ref.a, ref, mask);
    md << "\n### " << s.name << " (" << width << " x " << height << ", reference: " << ref.how
       << "; its own rel. noise " << noise.ref_noise << (whole ? "; the whole image" : "")
       << ")\n\n"
       << "| method | spp | seconds | photons | rel. RMSE | rel. mean error |\n"
       << "|---|---|---|---|---|---|\n";
    for (const Method& m : methods) {
      if (s.point && m.caustics == CausticMethod::kPathTrace && m.light_paths == 0.0) continue;
      if (!method_list.empty() && method_list.find("," + m.name + ",") == std::string::npos)
        continue;
      Image last;
      for (int spp = m.first_spp;; spp *= 2) {
        RenderOptions o = scene_options(s);
        o.caustics = m.caustics;
        o.light_paths = m.light_paths;
        // Path tracing, the baseline, is plain: no light images either.
        if (m.caustics == CausticMethod::kPathTrace && m.light_paths == 0.0)
          o.light_image_samples = 0;
        o.samples = spp;
        o.seed = 1000 + std::uint64_t(spp);
        RenderStats st;
        last = render(s.world, s.camera, o, &st);
        Row row{s.name, m.name, spp, st.seconds, score(last, ref, mask), st.light_photons};
        std::fprintf(stderr, "  %-12s %5d spp %8.2f s  rel. RMSE %.4f  mean %+.4f\n",
                     m.name.c_str(), spp, row.seconds, row.s.rel_rmse, row.s.rel_mean);
        char line[256];
        std::snprintf(line, sizeof line, "| %s | %d | %.2f | %llu | %.4f | %+.4f |\n",
                      m.name.c_str(), spp, row.seconds, (unsigned long long)row.photons,
                      row.s.rel_rmse, row.s.rel_mean);
        md << line;
        rows.push_back(row);
        if (st.seconds > max_seconds || spp >= 1 << 16) break;
      }
      write_png(out_dir / (s.name + "-" + m.name + ".png"), last);
    }
    // At equal time: the default against path tracing (area lights) or connections (point).
    const std::string base = s.point ? "connect" : "path-trace";
    md << "\nAt equal time, rel. RMSE of the default / of " << base << ":"
       << equal_time_ratios(rows, s.name, "default", base, {2.0, 5.0, 10.0, 30.0, 60.0, 120.0})
       << "\n";
    md.flush();
  }
  write_csv_and_plot(out_dir / "render.csv", rows,
                     whole ? "relative RMSE over the whole image" : "relative RMSE over the floor");
  std::printf("render_bench: %s, %s\n", (out_dir / "render.csv").c_str(),
              (out_dir / "render.md").c_str());
  return 0;
}

}  // namespace
}  // namespace speclink

int main(int argc, char** argv) { return speclink::main_impl(argc, argv); }
