// `speclink render` as a user runs it: the EXR and the PNG beside it, caustics that light the
// glass ball's shadow, what the command says it built, and bad command lines and scenes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_run.h"
#include "speclink/render/image.h"
#include "speclink/render/integrator.h"
#include "test_paths.h"

namespace speclink {
namespace {

void write_text(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// A glass ball 1.2 above a floor, seen from the side and below it so that the focused light
// in its shadow is in view; 40 x 30 pixels.
constexpr const char* kBallScene = R"({
  "materials": {"glass": {"type": "dielectric", "ior": 1.5},
                "floor": {"type": "diffuse", "albedo": 0.8}},
  "objects": [
    {"name": "ball", "type": "sphere", "material": "glass", "center": [0, 0, 2.2], "radius": 1},
    {"name": "floor", "type": "plane", "material": "floor", "center": [0, 0, 0], "size": [10, 10]}
  ],
  "lights": [{"type": "point", "position": [0.3, 0.2, 5], "intensity": 50}],
  "camera": {"eye": [0, -5, 1.5], "look_at": [0, 0, 0.4], "up": [0, 0, 1], "fov": 45,
             "width": 40, "height": 30}
})";

double total(const Image& im) {
  double s = 0.0;
  for (const glm::vec3& p : im.pixels) s += double(p.x) + p.y + p.z;
  return s;
}

// The default caustics (mis) under a sphere light: connections plus path-traced chains weighed
// by MIS, and the command says so; with --caustics connect neither.
TEST(CliRender, MisAlsoPathTracesTheChainsOfAreaLights) {
  const auto dir = test::scratch_dir();
  const auto scene = dir / "ball-sphere-light.json";
  std::string text = kBallScene;
  const std::string point = R"({"type": "point", "position": [0.3, 0.2, 5], "intensity": 50})";
  ASSERT_NE(text.find(point), std::string::npos);
  text.replace(text.find(point), point.size(),
               R"({"type": "sphere", "center": [0.3, 0.2, 5], "radius": 0.5, "radiance": 64})");
  write_text(scene, text);
  // The camera-side techniques on every diffuse point (no light tracing of the floor).
  const std::string base =
      "render --scene " + quoted(scene) + " --samples 4 --light-paths 0 --out ";
  const CliRun mis = run(base + quoted(dir / "m.exr"));
  ASSERT_EQ(mis.exit_code, 0) << mis.out;
  EXPECT_TRUE(contains(mis.out, "caustics: specular connections through ball")) << mis.out;
  EXPECT_TRUE(contains(mis.out,
                       "1 area light: chains also path traced (64 directions per diffuse "
                       "vertex), each weighted by the balance heuristic (MIS)"))
      << mis.out;
  EXPECT_TRUE(contains(mis.out, " path traced; mean radiance")) << mis.out;
  // Each path-traced chain's search runs again; with one random seed and no photon or focus
  // seeds some miss it, and the summary counts them.
  const CliRun few = run(base + quoted(dir / "f.exr") +
                         " --seeds 1 --warm-seeds 1 --photon-seeds 0 --focus-seeds 0");
  ASSERT_EQ(few.exit_code, 0) << few.out;
  EXPECT_TRUE(contains(few.out, " path-traced chains were missed by the connections' search"))
      << few.out;
  const CliRun connect = run(base + quoted(dir / "c.exr") + " --caustics connect");
  ASSERT_EQ(connect.exit_code, 0) << connect.out;
  EXPECT_FALSE(contains(connect.out, "area light")) << connect.out;
  EXPECT_FALSE(contains(connect.out, "path traced")) << connect.out;
}

// The usage text comes from the command's one table of options: every option in the synopsis
// has its paragraph, in the same order, and every line fits 96 columns.
TEST(CliRender, HelpListsEveryOptionOnce) {
  const CliRun help = run("render --help");
  ASSERT_EQ(help.exit_code, 0) << help.out;
  std::vector<std::string> synopsis, paragraphs;
  std::istringstream lines(help.out);
  bool in_synopsis = true;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_LE(line.size(), 96u) << line;
    if (in_synopsis && !line.starts_with("usage: ") && !line.starts_with("      "))
      in_synopsis = false;
    if (in_synopsis) {
      for (std::size_t at = line.find("--"); at != std::string::npos; at = line.find("--", at + 2))
        synopsis.push_back(line.substr(at, line.find_first_of(" ]", at) - at));
    } else if (line.starts_with("  --")) {
      paragraphs.push_back(line.substr(2, line.find(' ', 2) - 2));
    }
  }
  EXPECT_EQ(synopsis, paragraphs) << help.out;
  EXPECT_GE(synopsis.size(), 25u);
  for (const char* o : {"--caustics", "--light-paths", "--estimator", "--threads"})
    EXPECT_NE(std::find(synopsis.begin(), synopsis.end(), o), synopsis.end()) << o;
}

// The command's defaults are a default-constructed RenderOptions': `--help` states them, and
// a render without options uses them. A default changed in the library shows here.
TEST(CliRender, DefaultsAreTheLibrarys) {
  const RenderOptions d;
  const CliRun help = run("render --help");
  ASSERT_EQ(help.exit_code, 0) << help.out;
  const auto number = [&](const std::string& anchor) {
    const std::string text = stated_default(help.out, anchor);
    return text.empty() ? std::nan("") : std::stod(text);
  };
  EXPECT_EQ(number("\n  --samples "), d.samples) << help.out;
  EXPECT_EQ(number("\n  --mis-paths "), d.mis_paths) << help.out;
  EXPECT_EQ(number("\n  --environment-paths "), d.environment_paths) << help.out;
  EXPECT_EQ(number("\n  --bounces "), d.max_events) << help.out;
  EXPECT_EQ(number("\n  --seeds "), d.connect_seeds) << help.out;
  EXPECT_EQ(number("\n  --warm-seeds "), d.warm_random_seeds) << help.out;
  EXPECT_EQ(number("\n  --focus-seeds "), d.focus_seeds) << help.out;
  EXPECT_EQ(number("\n  --photon-seeds "), d.photon_seeds) << help.out;
  EXPECT_EQ(number("\n  --fresnel-seeds "), d.fresnel_seeds) << help.out;
  EXPECT_EQ(number("\n  --max-trials "), d.max_trials) << help.out;
  EXPECT_EQ(number("\n  --depth "), d.max_depth) << help.out;
  EXPECT_EQ(number("\n  --diffuse-bounces "), d.diffuse_bounces) << help.out;
  EXPECT_EQ(number("\n  --coarse "), d.solve.coarse_until) << help.out;
  EXPECT_EQ(marked_choice(help.out, "--caustics"), to_string(d.caustics)) << help.out;
  EXPECT_EQ(marked_choice(help.out, "--estimator"), to_string(d.estimator)) << help.out;
  EXPECT_EQ(marked_choice(help.out, "--sampler"), d.stratified ? "stratified" : "random")
      << help.out;
  // The command only has --no-glass-reflection, and says reflections are searched by default.
  EXPECT_TRUE(d.glass_reflection);
  EXPECT_TRUE(contains(squeezed(help.out), "off glass (by default they are")) << help.out;

  // Without options: what the render says it does is d's.
  ASSERT_EQ(d.caustics, CausticMethod::kMis);
  ASSERT_EQ(d.estimator, ConnectEstimator::kBiased);
  const auto dir = test::scratch_dir();
  const auto scene = dir / "ball.json";
  write_text(scene, kBallScene);
  const CliRun r = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "d.exr") +
                       " --width 8 --height 6");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string s = d.stratified ? "stratified" : "random";
  EXPECT_TRUE(contains(
      r.out, "render: 8 x 6, " + std::to_string(d.samples) + " " + s + " samples per pixel"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "(up to " + std::to_string(d.max_events) + " events, " +
                                  std::to_string(d.connect_seeds) + " seeds per search; " +
                                  std::to_string(std::min(d.connect_seeds, d.warm_random_seeds)) +
                                  " plus the previous pixel's"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "by more than 10x: " + std::to_string(d.focus_seeds) + " seeds more"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "seeds at up to " + std::to_string(d.photon_seeds) + " of the guide"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "chains that reflect off glass: " + std::to_string(d.fresnel_seeds) +
                                  " seeds per search"))
      << r.out;
}

// A sphere light seen in a mirror ball: the light images solve its image from the eye and say
// so; --light-image-samples 0 leaves it to the camera paths, which at 2 samples per pixel mostly
// miss it.
TEST(CliRender, TheLightSeenInAMirrorIsSolvedFromTheEye) {
  const auto dir = test::scratch_dir();
  const auto scene = dir / "mirror.json";
  write_text(scene, R"({
  "materials": {"chrome": {"type": "mirror", "albedo": 0.8}},
  "objects": [{"name": "ball", "type": "sphere", "material": "chrome", "center": [0, 0, 0],
               "radius": 1}],
  "lights": [{"type": "sphere", "center": [1.6, -3, 1.4], "radius": 0.05, "radiance": 400}],
  "camera": {"eye": [0, -5, 0], "look_at": [0, 0, 0], "up": [0, 0, 1], "fov": 30,
             "width": 24, "height": 18}
})");
  const std::string args = "render --scene " + quoted(scene) + " --samples 2 --out ";
  const CliRun with = run(args + quoted(dir / "with.exr"));
  ASSERT_EQ(with.exit_code, 0) << with.out;
  EXPECT_TRUE(contains(with.out, "lights seen through mirrors and glass: 1 chain from the eye"))
      << with.out;
  const CliRun without = run(args + quoted(dir / "without.exr") + " --light-image-samples 0");
  ASSERT_EQ(without.exit_code, 0) << without.out;
  EXPECT_FALSE(contains(without.out, "lights seen through mirrors and glass")) << without.out;
  // The light's image in the ball, summed over the pixels: the camera paths alone at 16,384
  // samples per pixel (about 8,000 of them land on it: 1 % noise) agree with the light images
  // at 2.
  const CliRun many = run("render --scene " + quoted(scene) + " --samples 16384 --out " +
                          quoted(dir / "many.exr") + " --light-image-samples 0");
  ASSERT_EQ(many.exit_code, 0) << many.out;
  const double light_images = total(read_exr(dir / "with.exr"));
  const double camera = total(read_exr(dir / "many.exr"));
  EXPECT_GT(camera, 3.0);  // over three channels of a white light
  EXPECT_NEAR(light_images, camera, 0.05 * camera);
  const CliRun bad = run(args + quoted(dir / "bad.exr") + " --light-image-samples -1");
  EXPECT_NE(bad.exit_code, 0);
}

TEST(CliRender, WritesExrAndPngAndConnectionsAddTheCaustic) {
  const auto dir = test::scratch_dir();
  const auto scene = dir / "ball.json";
  write_text(scene, kBallScene);
  // Without Fresnel sampling the camera paths are the same with and without caustics; the
  // connections on every diffuse point (no light tracing of the floor).
  const CliRun r = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "c.exr") +
                       " --samples 2 --no-glass-reflection --light-paths 0");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "render: 40 x 30, 2 stratified samples per pixel")) << r.out;
  EXPECT_TRUE(contains(r.out, "caustics: specular connections through ball")) << r.out;
  EXPECT_TRUE(contains(r.out, "caustic guide:")) << r.out;
  // The ball focuses the light under it: some searches look again there.
  EXPECT_TRUE(contains(r.out, "where a chain focuses light by more than 10x: 32 seeds more"))
      << r.out;
  EXPECT_TRUE(contains(r.out, "searches ran again with --focus-seeds at a focusing chain"))
      << r.out;
  // Searches also aim at the guide's photons.
  EXPECT_TRUE(contains(r.out, "and seeds at up to " + std::to_string(RenderOptions{}.photon_seeds) +
                                  " of the guide's photons that landed in the point's cell, "
                                  "after the previous pixel's solutions only those that left "
                                  "away from them (--photon-seeds)"))
      << r.out;
  EXPECT_TRUE(contains(r.out, " solves seeded by the guide's photons (--photon-seeds)")) << r.out;
  EXPECT_TRUE(contains(r.out, "wrote " + (dir / "c.exr").string())) << r.out;
  const Image c = read_exr(dir / "c.exr");
  ASSERT_EQ(c.width, 40);
  ASSERT_EQ(c.height, 30);
  for (const glm::vec3& p : c.pixels) {
    ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
    ASSERT_GE(std::min({p.x, p.y, p.z}), 0.0f);
  }
  EXPECT_TRUE(read_text(dir / "c.png").starts_with("\x89PNG"));
  EXPECT_EQ(temp_files(dir), std::vector<std::string>{});

  const CliRun none = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "n.exr") +
                          " --samples 2 --caustics none --width 20");
  ASSERT_EQ(none.exit_code, 0) << none.out;
  EXPECT_TRUE(contains(none.out, "caustics: off")) << none.out;
  const Image n = read_exr(dir / "n.exr");
  EXPECT_EQ(n.width, 20);
  EXPECT_EQ(n.height, 15);  // the scene's 4:3 kept
  // The same view at full width without caustics: darker (the shadow stays black).
  const CliRun none_full =
      run("render --scene " + quoted(scene) + " --out " + quoted(dir / "nf.exr") +
          " --samples 2 --caustics none --no-glass-reflection");
  ASSERT_EQ(none_full.exit_code, 0) << none_full.out;
  const Image nf = read_exr(dir / "nf.exr");
  EXPECT_GT(total(c), 1.1 * total(nf));
  // Caustics only add light: no pixel darker than without them.
  for (std::size_t i = 0; i < c.pixels.size(); ++i) ASSERT_GE(c.pixels[i].x, nf.pixels[i].x) << i;

  // Independent samples: another image of the same scene, about as bright.
  const CliRun random = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "r.exr") +
                            " --samples 2 --no-glass-reflection --light-paths 0 --sampler random");
  ASSERT_EQ(random.exit_code, 0) << random.out;
  EXPECT_TRUE(contains(random.out, "2 random samples per pixel")) << random.out;
  const Image rim = read_exr(dir / "r.exr");
  EXPECT_NE(rim.pixels, c.pixels);
  EXPECT_NEAR(total(rim), total(c), 0.1 * total(c));

  // A fixed camera split: 2 x 2 extra samples of direct light per pixel, said so; about as
  // bright.
  const CliRun split = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "s.exr") +
                           " --samples 2 --no-glass-reflection --light-paths 0 --camera-split 3");
  ASSERT_EQ(split.exit_code, 0) << split.out;
  EXPECT_TRUE(contains(split.out,
                       "camera split: 3 x --samples camera samples per pixel, the extra 4,800 of "
                       "direct light alone (--camera-split)"))
      << split.out;
  EXPECT_NEAR(total(read_exr(dir / "s.exr")), total(c), 0.1 * total(c));
}

// A scene with a sky map: the glass ball shows it, the command says what it does with it, and
// a map that cannot be read is named at its key.
TEST(CliRender, EnvironmentMapLightsTheScene) {
  const auto dir = test::scratch_dir();
  Image sky(32, 16);
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 32; ++x) sky.at(x, y) = glm::vec3(y < 8 ? 0.4f : 0.1f);
  sky.at(5, 3) = glm::vec3(500.0f);
  write_exr(dir / "sky.exr", sky);
  std::string text = kBallScene;
  const std::string camera = R"("camera":)";
  text.insert(text.find(camera), R"("environment": {"type": "map", "file": "sky.exr"}, )");
  write_text(dir / "sky.json", text);
  const CliRun r = run("render --scene " + quoted(dir / "sky.json") + " --samples 2 --out " +
                       quoted(dir / "sky.exr.out.exr"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "1 light + sky map")) << r.out;
  EXPECT_TRUE(contains(r.out,
                       "environment: map sky, one sample (importance) and 8 cosine "
                       "paths per diffuse vertex (MIS), its caustics path traced"))
      << r.out;
  const Image im = read_exr(dir / "sky.exr.out.exr");
  // The top row looks over the ball at the sky (0.4 above the horizon).
  EXPECT_NEAR(im.at(0, 0).x, 0.4f, 1e-6f);
  write_text(dir / "missing.json", std::string(text).replace(text.find("sky.exr"), 7, "no.exr"));
  const CliRun missing =
      run("render --scene " + quoted(dir / "missing.json") + " --out " + quoted(dir / "m.exr"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_TRUE(contains(missing.out, "missing.json: /environment/file: cannot read '" +
                                        (dir / "no.exr").string() + "'"))
      << missing.out;
}

// More --threads than the process may run on (its CPU affinity; mpirun binds processes to a
// core): rendered on what it has, and said so.
TEST(CliRender, SaysWhenItHasFewerCoresThanThreadsAsked) {
  const auto dir = test::scratch_dir();
  const auto scene = dir / "ball.json";
  write_text(scene, kBallScene);
  const CliRun r = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "t.exr") +
                       " --samples 1 --width 8 --threads 4096");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "warning: --threads 4096, but this process may run on ")) << r.out;
  const CliRun one = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "o.exr") +
                         " --samples 1 --width 8 --threads 1");
  ASSERT_EQ(one.exit_code, 0) << one.out;
  EXPECT_FALSE(contains(one.out, "warning: --threads")) << one.out;
}

TEST(CliRender, RefusesToOverwriteWithoutForce) {
  const auto dir = test::scratch_dir();
  const auto scene = dir / "ball.json";
  write_text(scene, kBallScene);
  const auto png = dir / "out.png";
  write_text(png, "keep me\n");
  const std::string base =
      "render --scene " + quoted(scene) + " --out " + quoted(dir / "out.exr") + " --samples 1";
  const CliRun refused = run(base);
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_TRUE(contains(refused.out, png.string() + " exists; pass --force")) << refused.out;
  EXPECT_EQ(read_text(png), "keep me\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "out.exr"));  // refused before rendering
  const CliRun forced = run(base + " --force --quiet");
  ASSERT_EQ(forced.exit_code, 0) << forced.out;
  EXPECT_TRUE(read_text(png).starts_with("\x89PNG"));
  const CliRun over_scene = run("render --scene " + quoted(scene) + " --out " + quoted(scene));
  EXPECT_EQ(over_scene.exit_code, 2);
  EXPECT_EQ(read_text(scene), kBallScene);
}

TEST(CliRender, BadCommandLinesAndScenes) {
  const auto dir = test::scratch_dir();
  const auto scene = dir / "ball.json";
  write_text(scene, kBallScene);
  const std::string base = "render --scene " + quoted(scene) + " --out " + quoted(dir / "x.exr");
  struct Case {
    std::string args, message;
  };
  for (const Case& c :
       {Case{" --caustics photons",
             "--caustics: 'photons' is not mis, connect, path-trace or none"},
        Case{" --samples 0", "--samples: '0' is not an integer in [1,"},
        Case{" --width -3", "--width"},
        Case{" --exposure nan", "--exposure: 'nan' is not a positive number"},
        Case{" --seeds", "--seeds"},
        Case{" --estimator fair", "--estimator: 'fair' is not biased or unbiased"},
        Case{" --sampler sobol", "--sampler: 'sobol' is not stratified or random"},
        Case{" --coarse 2", "--coarse: '2' is not a number in [0, 1]"},
        Case{" --coarse -0.1", "--coarse: '-0.1' is not a number in [0, 1]"},
        Case{" --seeds 0", "--seeds: '0' is not an integer in [1,"},
        Case{" --mis-paths 0", "--mis-paths: '0' is not an integer in [1, 1024]"},
        Case{" --environment-paths 2000",
             "--environment-paths: '2000' is not an integer in [1, 1024]"},
        Case{" --photon-seeds -1", "--photon-seeds: '-1' is not an integer in [0, 1024]"},
        Case{" --camera-split 0", "--camera-split: '0' is not a number in [1, 64]"},
        Case{" --camera-split 65", "--camera-split: '65' is not a number in [1, 64]"},
        Case{" --camera-split 2.5", "--camera-split: '2.5' is not auto or a whole number"},
        Case{" --plan " + quoted(dir / "x.png"), "is the render's own PNG (beside --out)"},
        Case{" --plan " + quoted(dir / "plan.txt"), "does not end in .png (the plan is a PNG)"},
        Case{" --width 16384 --height 16384",
             "the image is 16384 x 16384 = 268,435,456 pixels, more than "
             "speclink renders (67,108,864, 8192 x 8192)"}}) {
    SCOPED_TRACE(c.args);
    const CliRun r = run(base + c.args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_TRUE(contains(r.out, c.message)) << r.out;
  }
  // An output directory that does not exist is named before any work.
  const CliRun no_dir =
      run("render --scene " + quoted(scene) + " --out " + quoted(dir / "none" / "x.exr"));
  EXPECT_EQ(no_dir.exit_code, 1);
  EXPECT_TRUE(contains(no_dir.out, "does not exist")) << no_dir.out;
  EXPECT_FALSE(contains(no_dir.out, "rendered in")) << no_dir.out;
  const CliRun png_out = run("render --scene " + quoted(scene) + " --out " + quoted(dir / "x.png"));
  EXPECT_EQ(png_out.exit_code, 2);
  EXPECT_TRUE(contains(png_out.out, "does not end in .exr")) << png_out.out;
  const CliRun no_scene = run("render");
  EXPECT_EQ(no_scene.exit_code, 2);
  EXPECT_TRUE(contains(no_scene.out, "--scene S.json is required")) << no_scene.out;

  // A scene without a camera names itself and what is missing.
  const auto blind = dir / "blind.json";
  write_text(blind, R"({"materials": {"chalk": {"type": "diffuse"}},
    "objects": [{"type": "sphere", "material": "chalk", "center": [0, 0, 1], "radius": 1}],
    "lights": [{"type": "point", "position": [0, 0, 5]}]})");
  const CliRun r = run("render --scene " + quoted(blind) + " --out " + quoted(dir / "b.exr"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.out, blind.string() + ": no camera to render from")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "b.exr"));

  // Nothing specular: nothing to connect through, said so, and still an image.
  const auto chalk = dir / "chalk.json";
  write_text(chalk, R"({"materials": {"chalk": {"type": "diffuse"}},
    "objects": [{"type": "sphere", "material": "chalk", "center": [0, 0, 1], "radius": 1}],
    "lights": [{"type": "point", "position": [0, 0, 5]}],
    "camera": {"eye": [0, -5, 2], "look_at": [0, 0, 1], "width": 8, "height": 8}})");
  const CliRun d = run("render --scene " + quoted(chalk) + " --out " + quoted(dir / "d.exr"));
  ASSERT_EQ(d.exit_code, 0) << d.out;
  EXPECT_TRUE(contains(d.out, "caustics: none needed (no mirror or glass object)")) << d.out;
  EXPECT_GT(total(read_exr(dir / "d.exr")), 0.0);
}

}  // namespace
}  // namespace speclink
