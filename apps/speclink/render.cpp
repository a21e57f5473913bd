// speclink render --scene S.json: an OpenEXR image (and a PNG beside it) of the scene's camera
// view, with caustics from specular connections (docs/method.md section 2).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <system_error>

#include "cli.h"
#include "load_scene.h"
#include "option_table.h"
#include "progress.h"
#include "render_mpi.h"
#include "speclink/core/parallel.h"
#include "speclink/render/integrator.h"
#include "speclink/render/planner.h"

namespace speclink::cli {
namespace {

// What the command sets besides RenderOptions.
struct CommandOptions {
  std::string scene, out = "render.exr", plan;
  int width = 0, height = 0;  // 0: the scene camera's
  double exposure = 1.0;      // PNG only: no scaling, as write_png
  int threads = 0;            // 0: all cores
  bool force = false, quiet = false;
};

// Every option, once: its name, help and parser, and the field it sets in `o` or `c`, whose
// value there is the default the help states (a default-constructed RenderOptions: the
// library's defaults are the command's).
OptionTable option_table(RenderOptions& o, CommandOptions& c) {
  OptionTable t;
  t.text("--scene", "S.json", &c.scene, "the scene file (docs/scene-format.md)", true);
  t.text("--out", "IMAGE.exr", &c.out,
         "the OpenEXR image (default {default}); the PNG gets the same name");
  t.integer("--samples", "N", &o.samples, 1, 1'000'000,
            "camera samples per pixel (default {default})");
  t.add(
      "--camera-split", "auto|K",
      "K x --samples camera samples per pixel, the extra ones of direct light alone (the "
      "caustics and the environment light stay the --samples ones'), where the camera's own "
      "noise (through glass, in mirrors) is cheaper to lower than the caustics'. auto "
      "(default): the plan's K per planning tile (8 x 8 pixels or more), from the pilot's "
      "variances and costs, 1 without a pilot; 1: none; up to 64",
      [&o](const std::string& s) {
        if (s == "auto") {
          o.camera_split = RenderOptions::kAutoSplit;
          return;
        }
        const double k =
            parse_number_in("--camera-split", s, 1.0, double(RenderOptions::kMaxSplit));
        if (k != std::floor(k))
          throw UsageError("--camera-split: '" + s + "' is not auto or a whole number");
        o.camera_split = int(k);
      },
      [&o] {
        return o.camera_split == RenderOptions::kAutoSplit ? std::string("auto")
                                                           : std::to_string(o.camera_split);
      });
  t.choice("--caustics", &o.caustics,
           "{default} (default: connect, and for sphere and quad lights also path-trace, each "
           "chain weighted by the balance heuristic: path tracing takes over at the caustics' "
           "bright folds, where connections alone are noisy), connect (specular connections to "
           "each light, which also renders caustics of point lights), path-trace (sample "
           "directions and hope to hit a light: noisy, black for point lights) or none");
  t.integer("--mis-paths", "P", &o.mis_paths, 1, 1024,
            "mis: path-traced directions per diffuse vertex for the area lights' chains (default "
            "{default}; a path costs a few rays, a connection search a few hundred)");
  t.integer("--environment-paths", "P", &o.environment_paths, 1, 1024,
            "the scene's environment (sky): cosine-sampled paths per diffuse vertex beside one "
            "sky sample, followed through mirrors and glass for the sky's caustics (default "
            "{default}; 1 without mirror or glass)");
  t.add(
      "--light-paths", "auto|R",
      "light tracing of the caustics on the surfaces the camera sees directly: photons from "
      "each light through mirrors and glass to the surface they land on, added to the pixel "
      "that sees it. auto (default): a short pilot measures the variance per unit of cost of "
      "light tracing and of --caustics per light and 8 x 8-pixel tile, keeps the better there, "
      "and sets the photon count; R: R x samples x pixels photons per light, everywhere; 0: off "
      "(--caustics renders them too)",
      [&o](const std::string& s) {
        o.light_paths = s == "auto" ? RenderOptions::kAutoLightPaths
                                    : parse_number_in("--light-paths", s, 0.0, 1e6);
      },
      [&o] {
        return o.light_paths == RenderOptions::kAutoLightPaths ? std::string("auto")
                                                               : format_number(o.light_paths);
      });
  t.text("--plan", "PLAN.png", &c.plan,
         "also write the plan as a PNG: the render, dimmed, with each tile tinted by who carries "
         "the caustics on the surfaces seen directly there (green: light tracing, orange: "
         "--caustics; mixed for several lights)");
  t.integer("--bounces", "K", &o.max_events, 1, 64,
            "specular events in a caustic chain (default {default}: in and out of glass)");
  t.integer("--seeds", "M", &o.connect_seeds, 1, 100'000,
            "random seeds per connection search (default {default})");
  t.integer("--warm-seeds", "W", &o.warm_random_seeds, 0, 100'000,
            "a search seeded with the previous pixel's solutions runs --warm-seeds random ones "
            "(default {default})");
  t.integer("--focus-seeds", "S", &o.focus_seeds, 0, 100'000,
            "more random seeds for a search that found a chain focusing light by more than 10x "
            "(near a fold or focus, where a twin solution's basin is small; default {default}, "
            "0: off; biased estimator)");
  t.integer("--photon-seeds", "P", &o.photon_seeds, 0, 1024,
            "seeds aimed where up to P of the caustic guide's photons left the last mirror or "
            "glass before landing in the point's guide cell (default {default}, 0: off; biased "
            "estimator): photons followed chains that exist, which random seeds miss on "
            "detailed geometry such as raw scans. After the previous pixel's solutions, only "
            "the photons that left away from those solutions");
  t.integer("--light-image-samples", "M", &o.light_image_samples, 0, 65536,
            "the lights seen through mirrors and glass: chains solved from the eye to M points "
            "of each sphere or quad light per sample per pixel (a point light's once per "
            "chain), weighted against the camera paths that meet the light (default {default}, "
            "0: the camera paths alone)");
  t.integer("--fresnel-seeds", "F", &o.fresnel_seeds, 0, 100'000,
            "random seeds per search of a chain that reflects off glass (default {default}: "
            "those carry the Fresnel factor, a few %)");
  t.choice("--estimator", &o.estimator,
           "{default} (default: each distinct solution of the seeds once) or unbiased (--seeds "
           "independent trials, each solution weighted by 1/p from Bernoulli trials, at most "
           "--max-trials)");
  t.integer("--max-trials", "T", &o.max_trials, 1, 10'000'000,
            "unbiased: Bernoulli trials per solution at most (default {default})");
  t.integer("--depth", "D", &o.max_depth, 0, 1000,
            "specular bounces of a camera path (default {default})");
  t.integer("--diffuse-bounces", "B", &o.diffuse_bounces, 0, 100,
            "indirect diffuse bounces (default {default})");
  t.flag("--no-glass-reflection", &o.glass_reflection,
         "glass only refracts (weight 1 - Fresnel): camera paths do not sample its reflection, "
         "and caustics are not searched through reflections off glass (by default they are, "
         "which costs more searches)",
         false);
  t.add(
      "--sampler", "stratified|random",
      "{default} (default: a pixel's samples spread their jitter and light points evenly over "
      "the pixel and the lights) or random (independent)",
      [&o](const std::string& s) {
        if (s != "stratified" && s != "random")
          throw UsageError("--sampler: '" + s + "' is not stratified or random");
        o.stratified = s == "stratified";
      },
      [&o] { return std::string(o.stratified ? "stratified" : "random"); });
  t.number("--coarse", "F", &o.solve.coarse_until, 0.0, 1.0,
           "point clouds: the solver steps on the splat disks while its residual is above this "
           "fraction of the scene (default {default}), then on the smooth surface; 0: always on "
           "the smooth surface");
  t.integer("--width", "W", &c.width, 1, 16384,
            "override the scene camera's image width (alone: the height follows the scene's "
            "aspect ratio)");
  t.integer("--height", "H", &c.height, 1, 16384,
            "override the scene camera's image height (alone: the width follows)");
  t.positive("--exposure", "E", &c.exposure,
             "PNG only: multiply before the sRGB curve (default {default})");
  t.integer("--seed", "S", &o.seed, 0, 0x7fffffffffffffffL,
            "the random sequence (default {default}); the image is the same for a seed on any "
            "number of threads");
  t.integer("--threads", "T", &c.threads, 0, 4096, "worker threads (default: all cores)");
  t.flag("--force", &c.force, "overwrite existing images");
  t.flag("--quiet", &c.quiet, "no scene log, warning or progress bar (the summary lines stay)");
  return t;
}

constexpr std::string_view kDescription =
    "Renders the scene's camera view: camera paths through mirrors and glass to the first "
    "diffuse surface, lit by direct light and by caustics (light focused through mirrors and "
    "glass), and writes linear RGB as OpenEXR plus an sRGB PNG beside it.";

std::string usage() {
  RenderOptions o;
  CommandOptions c;
  // The description ends with whether this build runs under mpirun.
  const std::string description = std::string(kDescription) +
                                  " Under mpirun -n N it renders over N processes (one machine "
                                  "or a cluster) the image one process renders, bit for bit (" +
                                  std::string(MpiRun::build_support()) + "; docs/rendering.md).";
  return option_table(o, c).usage("render", "", description);
}

// A photon ratio as the planner rounds it (three significant digits).
std::string ratio_text(double r) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", r);
  return buf;
}

std::filesystem::path png_beside(const std::filesystem::path& exr) {
  std::filesystem::path p = exr;
  p.replace_extension(".png");
  return p;
}

}  // namespace

int run_render(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  const MpiRun mpi;  // one process, or one of mpirun's (rank 0 speaks and writes)
  RenderOptions options;
  CommandOptions command;
  option_table(options, command).parse(args);
  if (!args.positionals("render").empty())
    throw UsageError("unexpected argument (see speclink render --help)");
  if (command.scene.empty()) throw UsageError("--scene S.json is required\n" + usage());
  const std::string& scene_path = command.scene;
  const std::string& out = command.out;
  const std::string& plan_png = command.plan;
  const bool force = command.force, quiet = command.quiet || !mpi.root();
  const double exposure_value = command.exposure;
  const int thread_count = command.threads;
  const int width_value = command.width, height_value = command.height;

  const std::filesystem::path exr_path = out;
  if (exr_path.extension() != ".exr")
    throw UsageError("--out: '" + out + "' does not end in .exr (the PNG is written beside it)");
  const std::filesystem::path png_path = png_beside(exr_path);
  if (!plan_png.empty()) {
    if (std::filesystem::path(plan_png).extension() != ".png")
      throw UsageError("--plan: '" + plan_png + "' does not end in .png (the plan is a PNG)");
    if (same_file(plan_png, png_path))
      throw UsageError("--plan: '" + plan_png +
                       "' is the render's own PNG (beside --out); choose another name");
  }
  if (mpi.root()) {
    check_output(exr_path, scene_path, force);
    check_output(png_path, scene_path, force);
    if (!plan_png.empty()) check_output(plan_png, scene_path, force);
  }

  const LoadedScene loaded = load_scene_reporting(scene_path, quiet);
  const World& world = loaded.world;
  if (!world.camera())
    throw Error(scene_path +
                ": no camera to render from (add \"camera\": {\"eye\": ..., "
                "\"look_at\": ...}; see docs/scene-format.md)");
  Camera camera = *world.camera();
  try {
    camera = with_image_size(camera, width_value, height_value);  // one alone keeps the aspect
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("--width / --height: ") + e.what());
  }
  // The image alone takes 12 bytes per pixel (and the EXR and PNG as much again).
  constexpr std::uint64_t kMaxPixels = 8192ull * 8192ull;
  const std::uint64_t pixels = std::uint64_t(camera.width) * std::uint64_t(camera.height);
  if (pixels > kMaxPixels)
    throw UsageError("the image is " + std::to_string(camera.width) + " x " +
                     std::to_string(camera.height) + " = " + grouped(pixels) +
                     " pixels, more than speclink renders (" + grouped(kMaxPixels) +
                     ", 8192 x 8192); lower --width / --height");
  if (loaded.environment) options.environment = make_environment(*loaded.environment);
  if (world.lights().empty() && !options.environment && !quiet)
    std::printf("warning: %s has no lights; only emitters seen directly would show (none)\n",
                scene_path.c_str());

  // What the render will do, so that the user sees what the scene needs and gets.
  const std::vector<std::uint32_t> casters = default_casters(world, TraceOptions{});
  std::string caster_names;
  for (const std::uint32_t id : casters) {
    if (!caster_names.empty()) caster_names += ", ";
    caster_names += object_name(world, id);
  }
  std::printf("render: %d x %d, %d %s samples per pixel, direct light from %zu light%s\n",
              camera.width, camera.height, options.samples,
              options.stratified ? "stratified" : "random", world.lights().size(),
              world.lights().size() == 1 ? "" : "s");
  bool connects =
      options.caustics == CausticMethod::kConnect || options.caustics == CausticMethod::kMis;
  if (options.environment) {
    const char* kinds[] = {"constant", "gradient", "map"};
    std::printf(
        "  environment: %s sky, one sample (%s) and %d cosine path%s per diffuse vertex "
        "(MIS)%s\n",
        kinds[int(options.environment->kind())],
        options.environment->sampling() == Environment::Sampling::kUniform ? "uniform"
                                                                           : "importance",
        casters.empty() ? 1 : options.environment_paths,
        casters.empty() || options.environment_paths == 1 ? "" : "s",
        casters.empty() || options.caustics == CausticMethod::kNone
            ? ""
            : ", its caustics path traced through the casters");
  }
  if (options.caustics == CausticMethod::kNone) {
    std::printf("  caustics: off\n");
  } else if (!casters.empty() && world.lights().empty() && options.environment) {
    std::printf("  caustics: the environment's only (no light)\n");
    connects = false;
  } else if (casters.empty() || world.lights().empty()) {
    std::printf("  caustics: none needed (%s)\n",
                casters.empty() ? "no mirror or glass object" : "no light");
    options.caustics = CausticMethod::kNone;
    connects = false;
  } else if (connects && options.estimator == ConnectEstimator::kUnbiased) {
    std::printf(
        "  caustics: specular connections through %s (up to %d event%s), unbiased: %d trials "
        "per search, 1/p from at most %d Bernoulli trials\n",
        caster_names.c_str(), options.max_events, options.max_events == 1 ? "" : "s",
        options.connect_seeds, options.max_trials);
  } else if (connects) {
    std::printf(
        "  caustics: specular connections through %s (up to %d event%s, %d seeds per search; "
        "%d plus the previous pixel's solutions where it had some)\n",
        caster_names.c_str(), options.max_events, options.max_events == 1 ? "" : "s",
        options.connect_seeds, std::min(options.connect_seeds, options.warm_random_seeds));
    if (options.focus_seeds > 0)
      std::printf("  where a chain focuses light by more than 10x: %d seeds more (--focus-seeds)\n",
                  options.focus_seeds);
    if (options.photon_seeds > 0 && options.guide_photons > 0)
      std::printf(
          "  and seeds at up to %d of the guide's photons that landed in the point's cell, "
          "after the previous pixel's solutions only those that left away from them "
          "(--photon-seeds)\n",
          options.photon_seeds);
    if (options.glass_reflection && any_dielectric(world, casters))
      std::printf("  chains that reflect off glass: %d seeds per search (--fresnel-seeds)\n",
                  options.fresnel_seeds);
  } else {
    std::printf("  caustics: path traced through %s (up to %d event%s)\n", caster_names.c_str(),
                options.max_events, options.max_events == 1 ? "" : "s");
  }
  std::size_t area_lights = 0;
  for (const Light& l : world.lights()) area_lights += l.kind != Light::Kind::kPoint ? 1 : 0;
  if (options.caustics == CausticMethod::kMis && area_lights > 0)
    std::printf(
        "  %zu area light%s: chains also path traced (%d direction%s per diffuse vertex), each "
        "weighted by the balance heuristic (MIS)\n",
        area_lights, area_lights == 1 ? "" : "s", options.mis_paths,
        options.mis_paths == 1 ? "" : "s");
  if (connects && options.solve.coarse_until > 0.0 && world.scene().has_smooth_splats())
    std::printf(
        "  point clouds: solver steps on the splat disks until within %g %% of the scene, "
        "then on the smooth surface\n",
        100.0 * options.solve.coarse_until);

  const ThreadLimit limit(thread_count);
  if (thread_count > max_threads() && !quiet)
    std::printf(
        "warning: --threads %d, but this process may run on %d core%s (its CPU affinity; under "
        "mpirun, see --bind-to): it renders on %d\n",
        thread_count, max_threads(), max_threads() == 1 ? "" : "s", max_threads());
  RenderStats stats;
  RenderPlan plan;
  Image image;
  {
    std::optional<Progress> progress;
    RenderPhase phase = RenderPhase::kLightPaths;
    std::mutex mutex;
    image = mpi.render(
        world, camera, options, &stats,
        [&](RenderPhase p, std::size_t total) {
          if (quiet) return;
          const std::lock_guard<std::mutex> lock(mutex);
          if (!progress || p != phase) {
            progress.reset();
            progress.emplace(
                p == RenderPhase::kLightPaths ? "tracing light paths" : "rendering rows", total);
            phase = p;
          }
          progress->advance();
        },
        &plan);
  }
  if (!mpi.root()) return 0;
  // Photons split at glass into the reflected and the refracted branch (the guide needs where
  // each kind of chain lands), so there can be more landings than photons.
  const bool fresnel_kinds = options.glass_reflection && any_dielectric(world, casters);
  if (connects && options.guide_photons > 0)
    std::printf(
        "  caustic guide: %s photons per light traced in %.2f s, %s landing%s after a specular "
        "chain%s, %s cells marked for %s chain kind%s (event counts%s); %s searches skipped "
        "outside them\n",
        grouped(std::uint64_t(options.guide_photons)).c_str(), stats.guide_seconds,
        grouped(stats.guide_landed).c_str(), stats.guide_landed == 1 ? "" : "s",
        fresnel_kinds ? " (split at glass)" : "", grouped(stats.guide_cells).c_str(),
        grouped(stats.chain_kinds).c_str(), stats.chain_kinds == 1 ? "" : "s",
        fresnel_kinds ? " x reflections off glass" : "", grouped(stats.caustic_skipped).c_str());
  if (plan.piloted)
    std::printf("  pilot: %s photons and %s camera samples in %.2f s\n",
                grouped(plan.pilot_stats.light_photons).c_str(),
                grouped(plan.pilot_camera_samples).c_str(), stats.pilot_seconds);
  if (options.camera_split > 1)
    std::printf(
        "  camera split: %d x --samples camera samples per pixel, the extra %s of direct "
        "light alone (--camera-split)\n",
        options.camera_split, grouped(stats.split_samples).c_str());
  else if (plan.split_tiles > 0)
    std::printf(
        "  camera split: %s of %s tiles take %.3g x --samples camera samples per pixel "
        "on average, the extra %s of direct light alone (--camera-split)\n",
        grouped(plan.split_tiles).c_str(), grouped(plan.split.size()).c_str(),
        1.0 + double(plan.split_extra) / double(plan.split_tiles),
        grouped(stats.split_samples).c_str());
  if (options.camera_split == RenderOptions::kAutoSplit && stats.through_split_pixels > 0)
    std::printf(
        "  camera split: %s pixels that meet rough mirrors or glass (clouds, normal maps) or "
        "lights first take %.3g x --samples on average (up to %d, by their pilot's variance)\n",
        grouped(stats.through_split_pixels).c_str(), plan.through_split, plan.through_split_max);
  for (std::size_t li = 0; li < plan.lights.size(); ++li) {
    const LightPlan& lp = plan.lights[li];
    const std::string name = world.lights()[li].name.empty() ? "light " + std::to_string(li)
                                                             : "'" + world.lights()[li].name + "'";
    if (lp.photons > 0)
      std::printf(
          "  %s on the surfaces the camera sees directly: light tracing, %s photons (%s per "
          "pixel and sample)%s\n",
          name.c_str(), grouped(lp.photons).c_str(), ratio_text(lp.photons_per_sample).c_str(),
          plan.piloted
              ? (", in " + grouped(lp.tiles_traced) + " tiles; " +
                 std::string(to_string(options.caustics)) + " in " + grouped(lp.tiles_camera))
                    .c_str()
              : "");
    else if (plan.piloted)
      std::printf(
          "  %s on the surfaces the camera sees directly: %s (light tracing reached none)\n",
          name.c_str(), std::string(to_string(options.caustics)).c_str());
    if (lp.tiles_paths_only > 0)
      std::printf(
          "  %s: path tracing alone, no connections, in %s tiles (cheaper there for the "
          "same noise)\n",
          name.c_str(), grouped(lp.tiles_paths_only).c_str());
  }
  if (stats.light_photons > 0)
    std::printf("  light tracing: %s photons in %.2f s, %s landed where the camera sees them\n",
                grouped(stats.light_photons).c_str(), stats.light_seconds,
                grouped(stats.light_splats).c_str());
  if (stats.light_image_families > 0)
    std::printf(
        "  lights seen through mirrors and glass: %s chain%s from the eye found in %.2f s; %s "
        "solves, %s splats (--light-image-samples)\n",
        grouped(stats.light_image_families).c_str(), stats.light_image_families == 1 ? "" : "s",
        stats.light_image_seconds, grouped(stats.light_image_solves).c_str(),
        grouped(stats.light_image_splats).c_str());
  if (stats.caustic_focus > 0)
    std::printf("  %s searches ran again with --focus-seeds at a focusing chain\n",
                grouped(stats.caustic_focus).c_str());
  if (stats.caustic_missed > 0)
    std::printf(
        "  %s of the %s path-traced chains were missed by the connections' search, run again "
        "(counted by path tracing alone)\n",
        grouped(stats.caustic_missed).c_str(), grouped(stats.caustic_traced).c_str());
  if (stats.caustic_photon_seeds > 0)
    std::printf("  %s solves seeded by the guide's photons (--photon-seeds)\n",
                grouped(stats.caustic_photon_seeds).c_str());
  if (stats.caustic_capped > 0)
    std::printf("  %s estimates of 1/p reached --max-trials %d (lower bounds: raise it)\n",
                grouped(stats.caustic_capped).c_str(), options.max_trials);
  double sum = 0.0;
  for (const glm::vec3& p : image.pixels) sum += (double(p.x) + p.y + p.z) / 3.0;
  std::printf(
      "rendered in %.2f s on %d thread%s: %s camera samples, %s caustic searches (%s solves), "
      "%s caustic paths%s; mean radiance %.4g\n",
      stats.seconds, max_threads(), max_threads() == 1 ? "" : "s",
      grouped(stats.camera_samples).c_str(), grouped(stats.caustic_searches).c_str(),
      grouped(stats.caustic_solves).c_str(), grouped(stats.caustic_paths).c_str(),
      stats.caustic_traced > 0 ? (" + " + grouped(stats.caustic_traced) + " path traced").c_str()
                               : "",
      image.pixels.empty() ? 0.0 : sum / double(image.pixels.size()));
  write_atomically(exr_path, [&](const std::filesystem::path& p) { write_exr(p, image); });
  write_atomically(png_path,
                   [&](const std::filesystem::path& p) { write_png(p, image, exposure_value); });
  std::printf("wrote %s and %s\n", exr_path.c_str(), png_path.c_str());
  if (!plan_png.empty()) {
    // The render at a third of its brightness, tinted per tile by the share of lights traced.
    Image tinted = image;
    const glm::vec3 traced(0.1f, 0.8f, 0.2f), camera_side(0.9f, 0.5f, 0.1f);
    for (int y = 0; y < tinted.height; ++y)
      for (int x = 0; x < tinted.width; ++x) {
        const std::span<const std::uint8_t> f = plan.coverage.at(x, y);
        float share = 0.0f;
        for (const std::uint8_t v : f) share += v ? 1.0f : 0.0f;
        share = f.empty() ? 0.0f : share / float(f.size());
        const glm::vec3 tint = share * traced + (1.0f - share) * camera_side;
        glm::vec3& p = tinted.at(x, y);
        p = 0.33f * p + 0.25f * tint;
      }
    write_atomically(plan_png,
                     [&](const std::filesystem::path& p) { write_png(p, tinted, exposure_value); });
    std::printf("wrote %s (the plan)\n", plan_png.c_str());
  }
  return 0;
}

}  // namespace speclink::cli
