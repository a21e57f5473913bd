// The connection solvers side by side (issue 5): for each scene (glass sphere, mirror ring,
// glass layer on a mirror, plus two hard variants) in each representation (analytic, mesh,
// point cloud), and for the thesis's bundled scenes (data/scenes: normal-mapped mirror and glass
// planes, the Cornell box, the mirror torus) as their files build them, random seeds aimed at the
// casters are solved by lm (with its model step, the default, and without it) and by the thesis's
// gd (at three step caps: 0.1 as in the thesis, 1 and 10), single-threaded. Reports success among
// seeds whose path reaches a caster, median / 95th-percentile iterations, microseconds per
// successful solve, final residuals, and how far the point-cloud and mesh solutions lie from the
// analytic ones. Writes connect.csv, connect.md and (with matplotlib) connect.png.
//
// Not a Google Benchmark program (each row is a sweep, not a kernel); it accepts and ignores
// --benchmark_* flags so that scripts/run_benchmarks.sh can run it with the others.
//   connect_bench [--out DIR] [--seeds N] [--gd-seeds N] [--quick] [--only NAME,...] [--max-step
//   RAD]
//                 [--no-surface-step]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <glm/geometric.hpp>

#include "connect/connect_scenes.h"
#include "speclink/connect/search.h"
#include "speclink/core/rng.h"
#include "speclink/render/integrator.h"
#include "speclink/scene/scene_file.h"

namespace speclink {
namespace {

using test::ConnectScene;
using test::Representation;

struct Row {
  std::string scene, rep, solver;
  int seeds = 0, valid = 0, converged = 0;
  double success = 0.0;
  int median_it = 0, p95_it = 0;      // iterations (steps taken)
  int median_eval = 0, p95_eval = 0;  // evaluations (traces after the seed's)
  double within6 =
      0.0;  // share of converged solves taking <= 6 iterations (median <= 6 iff >= 0.5)
  double us_per_success = 0.0, us_per_solve = 0.0;
  double median_residual = 0.0, max_residual = 0.0;  // relative to the length scale
  int solutions = 0;
  double vertex_dist_median = -1.0, vertex_dist_max = -1.0, spacing = 0.0;
  double build_seconds = 0.0;
};

int percentile(std::vector<int> v, double q) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Run {
  Row row;
  std::vector<Solution> solutions;
};

Run run(const ConnectScene& s, SolveOptions options, const std::string& solver_name, int seeds,
        int repeats) {
  SpecularTracer tracer(s.world);
  SolveWorkspace ws;
  options.trace.max_events = s.max_events;
  Rng rng(12345);
  // Seeds first, so that the timed loop is the solver alone.
  std::vector<glm::dvec3> dirs;
  while (int(dirs.size()) < seeds)
    if (auto d = sample_seed(s.world, s.x0, s.casters, rng)) dirs.push_back(*d);
  Run out;
  Row& row = out.row;
  row.scene = s.name.substr(0, s.name.find('/'));
  row.rep = s.name.substr(s.name.find('/') + 1);
  row.solver = solver_name;
  row.seeds = seeds;
  std::vector<int> its, evals;
  std::vector<double> residuals;
  std::vector<Connection> results;
  results.reserve(seeds);
  // The fastest of `repeats` passes over the same seeds (these machines are shared and noisy).
  double seconds = 1e300;
  for (int rep = 0; rep < repeats; ++rep) {
    results.clear();
    const auto t0 = std::chrono::steady_clock::now();
    for (const glm::dvec3& d : dirs)
      results.push_back(solve_connection(tracer, s.x0, s.target, d, options, ws));
    seconds = std::min(
        seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  for (Connection& c : results) {
    if (!c.seed_on_caster) continue;
    ++row.valid;
    if (!c.converged()) continue;
    ++row.converged;
    its.push_back(c.iterations);
    evals.push_back(c.evaluations);
    residuals.push_back(c.residual / c.length_scale);
    bool merged = false;
    for (Solution& sol : out.solutions)
      if (same_solution(sol.connection, c, 1e-4)) {
        ++sol.found;
        merged = true;
        break;
      }
    if (!merged) out.solutions.push_back({c, 1});
  }
  row.success = row.valid ? double(row.converged) / row.valid : 0.0;
  row.median_it = percentile(its, 0.5);
  row.p95_it = percentile(its, 0.95);
  row.within6 = its.empty()
                    ? 0.0
                    : double(std::count_if(its.begin(), its.end(), [](int k) { return k <= 6; })) /
                          double(its.size());
  row.median_eval = percentile(evals, 0.5);
  row.p95_eval = percentile(evals, 0.95);
  row.us_per_solve = 1e6 * seconds / seeds;
  row.us_per_success = row.converged ? 1e6 * seconds / row.converged : 0.0;
  row.median_residual = median(residuals);
  row.max_residual =
      residuals.empty() ? 0.0 : *std::max_element(residuals.begin(), residuals.end());
  row.solutions = int(out.solutions.size());
  return out;
}

// Distance between the vertices of matching solutions (same objects and events; nearest
// direction) of a representation and the analytic scene.
void compare(const std::vector<Solution>& analytic, const std::vector<Solution>& other, Row& row) {
  std::vector<double> d;
  for (const Solution& a : analytic) {
    if (a.found < 3) continue;  // rare solutions may be missed by either
    double best = -1.0;
    for (const Solution& o : other) {
      const Connection &ca = a.connection, &co = o.connection;
      if (ca.vertices.size() != co.vertices.size()) continue;
      bool same = true;
      for (std::size_t i = 0; i < ca.vertices.size(); ++i)
        same &= ca.vertices[i].object_id == co.vertices[i].object_id &&
                ca.vertices[i].event == co.vertices[i].event;
      if (!same) continue;
      double m = 0.0;
      for (std::size_t i = 0; i < ca.vertices.size(); ++i)
        m = std::max(m, glm::length(ca.vertices[i].p - co.vertices[i].p));
      if (best < 0.0 || m < best) best = m;
    }
    if (best >= 0.0) d.push_back(best);
  }
  if (d.empty()) return;
  row.vertex_dist_median = median(d);
  row.vertex_dist_max = *std::max_element(d.begin(), d.end());
}

// The bundled scenes of the thesis (data/scenes): from a floor point to the light's centre,
// seeds aimed at the scene's specular objects. The examples of docs/scene-format.md.
struct FileScene {
  const char* name;  // the row's scene
  const char* file;  // in data/scenes, without ".json"
  const char* rep;   // what the casters are
  glm::dvec3 x0;
  int max_events;
};
constexpr FileScene kFileScenes[] = {
    {"gaussian-mirror-plane", "gaussian-mirror-plane", "quad+map", {0.1, -0.3, 0.0}, 1},
    {"fractal-mirror-plane", "fractal-mirror-plane", "quad+map", {0.1, -0.3, 0.0}, 1},
    {"gaussian-glass-plane", "gaussian-glass-plane", "quad+map", {0.15, -0.1, 0.0}, 1},
    {"fractal-glass-plane", "fractal-glass-plane", "quad+map", {0.15, -0.1, 0.0}, 1},
    {"cornell-box-glass", "cornell-box", "mesh", {0.75, -0.55, 0.0}, 2},
    {"cornell-box-mirror", "cornell-box", "mesh", {-0.1, 0.0, 0.0}, 1},
    {"torus-mirror", "torus-mirror", "mesh", {0.2, 0.1, 0.0}, 1},
};

ConnectScene load_file_scene(const FileScene& f) {
  ConnectScene s;
  s.name = std::string(f.name) + "/" + f.rep;
  LoadedScene loaded = load_scene(SPECLINK_DATA_DIR "/scenes/" + std::string(f.file) + ".json");
  s.world = std::move(loaded.world);
  s.x0 = f.x0;
  s.target = s.world.lights().at(0).centre();
  s.max_events = f.max_events;
  TraceOptions trace;
  trace.max_events = f.max_events;
  s.casters = default_casters(s.world, trace);
  return s;
}

// Whether `name` contains one of the comma-separated parts of `only`.
bool selected(const std::string& name, const std::string& only) {
  std::size_t start = 0;
  while (start <= only.size()) {
    const std::size_t comma = std::min(only.find(',', start), only.size());
    const std::string part = only.substr(start, comma - start);
    if (!part.empty() && name.find(part) != std::string::npos) return true;
    start = comma + 1;
  }
  return false;
}

int main_impl(int argc, char** argv) {
  std::filesystem::path out_dir = "build/bench/connect";
  // gd runs the first gd_seeds of lm's seeds (same sampler and generator): by default all of
  // them, so that the Targets section compares success on the same seeds.
  int seeds = 2000, gd_seeds = 2000;
  double max_step = SolveOptions{}.max_step;
  bool surface_step = SolveOptions{}.surface_step;
  // Run only scenes whose name (e.g. "glass-sphere/analytic") contains one of these
  // comma-separated parts.
  std::string only;
  test::SceneDetail detail;
  detail.cloud_density = 1e4;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--seeds" && i + 1 < argc) {
      seeds = std::atoi(argv[++i]);
    } else if (a == "--gd-seeds" && i + 1 < argc) {
      gd_seeds = std::atoi(argv[++i]);
    } else if (a == "--max-step" && i + 1 < argc) {
      max_step = std::atof(argv[++i]);
    } else if (a == "--no-surface-step") {
      surface_step = false;
    } else if (a == "--only" && i + 1 < argc) {
      only = argv[++i];
    } else if (a == "--quick") {
      seeds = 300, gd_seeds = 40, detail.cloud_density = 3e3;
    } else if (a.starts_with("--benchmark_out=")) {
      out_dir = std::filesystem::path(a.substr(16)).parent_path() / "connect";
    } else if (a.starts_with("--benchmark")) {
      // Google Benchmark flags from scripts/run_benchmarks.sh: not ours.
    } else {
      std::fprintf(stderr,
                   "usage: connect_bench [--out DIR] [--seeds N] [--gd-seeds N] [--quick] [--only "
                   "NAME] [--max-step RAD] [--no-surface-step]\n");
      return 2;
    }
  }
  std::filesystem::create_directories(out_dir);

  using Builder = ConnectScene (*)(Representation, const test::SceneDetail&);
  struct SceneKind {
    Builder build;
    bool all_reps;
  };
  const SceneKind kinds[] = {
      {[](Representation r, const test::SceneDetail& d) { return test::glass_sphere(r, d); }, true},
      {[](Representation r, const test::SceneDetail& d) { return test::mirror_ring(r, d); }, true},
      {[](Representation r, const test::SceneDetail& d) { return test::slab_mirror(r, d); }, true},
      {[](Representation r, const test::SceneDetail& d) { return test::glass_sphere(r, d, 1.5); },
       false},
      {[](Representation r, const test::SceneDetail& d) {
         return test::mirror_ring(r, d, {-1.6, 0.4, 1.6});
       },
       false},
  };
  std::vector<Row> rows;
  // One scene's rows: lm (with and without its model step; clouds also with coarse disks) on
  // `seeds` seeds and gd at three step caps on the first gd_seeds of the same seeds. The
  // analytic lm row's solutions are kept for the other representations' vertex distances.
  const auto solve_rows = [&](const ConnectScene& s, Representation rep, double build,
                              std::vector<Solution>& analytic_solutions) {
    double spacing = 0.0;
    if (rep == Representation::kCloud) spacing = 1.0 / std::sqrt(detail.cloud_density);
    std::fprintf(stderr, "%s: built in %.2f s\n", s.name.c_str(), build);
    struct Config {
      const char* name;
      SolverKind kind;
      double beta_max;
      int seeds;
      double coarse_until = 0.0;
      bool model_step = true;
    };
    // Clouds: lm also with the renderer's coarse iterations on the disks
    // (RenderOptions::solve.coarse_until).
    for (const Config& cfg : {Config{"lm", SolverKind::kLm, 1.0, seeds},
                              Config{"lm(no model step)", SolverKind::kLm, 1.0, seeds, 0.0, false},
                              Config{"lm(coarse disks)", SolverKind::kLm, 1.0, seeds,
                                     RenderOptions{}.solve.coarse_until},
                              Config{"gd(beta_max=0.1)", SolverKind::kGd, 0.1, gd_seeds},
                              Config{"gd(beta_max=1)", SolverKind::kGd, 1.0, gd_seeds},
                              Config{"gd(beta_max=10)", SolverKind::kGd, 10.0, gd_seeds}}) {
      if (cfg.coarse_until > 0.0 && rep != Representation::kCloud) continue;
      SolveOptions o;
      o.solver = cfg.kind;
      o.beta_max = cfg.beta_max;
      o.max_step = max_step;
      o.surface_step = surface_step;
      o.coarse_until = cfg.coarse_until;
      o.model_step = cfg.model_step;
      Run r = run(s, o, cfg.name, cfg.seeds, cfg.kind == SolverKind::kLm ? 5 : 1);
      r.row.spacing = spacing;
      r.row.build_seconds = build;
      if (cfg.kind == SolverKind::kLm) {
        if (rep == Representation::kAnalytic)
          analytic_solutions = r.solutions;
        else
          compare(analytic_solutions, r.solutions, r.row);
      }
      const Row& w = r.row;
      std::fprintf(stderr,
                   "  %-16s success %5.1f%% (%d/%d)  it median %4d p95 %4d (%3.0f%% <= 6)"
                   "  %8.2f us/success  residual %.1e  solutions %d\n",
                   w.solver.c_str(), 100.0 * w.success, w.converged, w.valid, w.median_it, w.p95_it,
                   100.0 * w.within6, w.us_per_success, w.median_residual, w.solutions);
      rows.push_back(r.row);
    }
  };
  for (const SceneKind& kind : kinds) {
    std::vector<Solution> analytic_solutions;
    for (Representation rep :
         {Representation::kAnalytic, Representation::kMesh, Representation::kCloud}) {
      if (!kind.all_reps && rep != Representation::kAnalytic) continue;
      const auto b0 = std::chrono::steady_clock::now();
      if (!only.empty()) {  // the scene's name without building its cloud or mesh
        const std::string name = kind.build(Representation::kAnalytic, detail).name;
        if (!selected(name.substr(0, name.find('/') + 1) + to_string(rep), only)) continue;
      }
      const ConnectScene s = kind.build(rep, detail);
      solve_rows(s, rep,
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count(),
                 analytic_solutions);
    }
  }
  // The bundled scenes, as their files describe them (no other representation to compare).
  for (const FileScene& f : kFileScenes) {
    if (!only.empty() && !selected(std::string(f.name) + "/" + f.rep, only)) continue;
    const auto b0 = std::chrono::steady_clock::now();
    const ConnectScene s = load_file_scene(f);
    std::vector<Solution> unused;
    solve_rows(s, Representation::kAnalytic,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - b0).count(),
               unused);
  }

  std::ofstream csv(out_dir / "connect.csv");
  csv << "scene,representation,solver,seeds,valid_seeds,converged,success_rate,median_iterations,"
         "p95_iterations,share_within_6,median_evaluations,p95_evaluations,us_per_success,us_per_"
         "solve,median_"
         "residual_rel,max_residual_rel,"
         "solutions,vertex_dist_median,vertex_dist_max,splat_spacing,build_seconds\n";
  for (const Row& r : rows) {
    char line[512];
    std::snprintf(
        line, sizeof line,
        "%s,%s,%s,%d,%d,%d,%.4f,%d,%d,%.4f,%d,%d,%.3f,%.3f,%.3e,%.3e,%d,%.3e,%.3e,%.3e,%.3f\n",
        r.scene.c_str(), r.rep.c_str(), r.solver.c_str(), r.seeds, r.valid, r.converged, r.success,
        r.median_it, r.p95_it, r.within6, r.median_eval, r.p95_eval, r.us_per_success,
        r.us_per_solve, r.median_residual, r.max_residual, r.solutions, r.vertex_dist_median,
        r.vertex_dist_max, r.spacing, r.build_seconds);
    csv << line;
  }
  csv.close();
  std::ofstream md(out_dir / "connect.md");
  md << "| scene | repr. | solver | success | iterations median / p95 (share <= 6) | traces median "
        "/ p95 | "
        "us / success | solves/s | residual (rel.) | solutions | vertex dist. to analytic "
        "(median / max) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    char line[512];
    char dist[96] = "";
    if (r.vertex_dist_median >= 0.0)
      std::snprintf(dist, sizeof dist, "%.1e / %.1e%s", r.vertex_dist_median, r.vertex_dist_max,
                    r.spacing > 0
                        ? (" (spacing " + std::to_string(r.spacing).substr(0, 6) + ")").c_str()
                        : "");
    std::snprintf(line, sizeof line,
                  "| %s | %s | %s | %.1f%% (%d/%d) | %d / %d (%.0f%%) | %d / %d | %.2f | %.0f | "
                  "%.1e | %d | %s |\n",
                  r.scene.c_str(), r.rep.c_str(), r.solver.c_str(), 100.0 * r.success, r.converged,
                  r.valid, r.median_it, r.p95_it, 100.0 * r.within6, r.median_eval, r.p95_eval,
                  r.us_per_success, r.us_per_success > 0 ? 1e6 / r.us_per_success : 0.0,
                  r.median_residual, r.solutions, dist);
    md << line;
  }
  // The targets, checked on this run (success as rates: the same seeds when gd_seeds
  // == seeds, the default).
  md << "\n## Targets\n\n";
  for (const Row& lm : rows) {
    if (lm.solver != "lm") continue;
    std::string gd_part;
    for (const Row& gd : rows) {
      if (gd.scene != lm.scene || gd.rep != lm.rep || !gd.solver.starts_with("gd")) continue;
      char buf[160];
      if (gd.converged == 0) {
        std::snprintf(buf, sizeof buf, "%s%s converged from none of its %d seeds",
                      gd_part.empty() ? "" : "; ", gd.solver.c_str(), gd.valid);
        gd_part += buf;
        continue;
      }
      std::snprintf(
          buf, sizeof buf,
          "%s%s %.1fx fewer iterations (%.1fx fewer traces) at %.1f%% (lm's success %s)",
          gd_part.empty() ? "" : "; ", gd.solver.c_str(),
          double(gd.median_it) / std::max(1, lm.median_it),
          double(gd.median_eval) / std::max(1, lm.median_eval), 100.0 * gd.success,
          lm.converged * gd.valid >= gd.converged * lm.valid ? "equal or better" : "LOWER");
      gd_part += buf;
    }
    std::string plain;  // the same solver without its model step
    for (const Row& r : rows)
      if (r.scene == lm.scene && r.rep == lm.rep && r.solver == "lm(no model step)")
        plain = " (without the model step: " + std::to_string(r.median_it) + " iterations, " +
                std::to_string(r.median_eval) + " traces)";
    char line[1024];
    std::snprintf(line, sizeof line,
                  "- %s/%s: lm median %d iterations (%d traces)%s, success %.1f%%, %.0f "
                  "solves/s; vs %s\n",
                  lm.scene.c_str(), lm.rep.c_str(), lm.median_it, lm.median_eval, plain.c_str(),
                  100.0 * lm.success, lm.us_per_success > 0 ? 1e6 / lm.us_per_success : 0.0,
                  gd_part.c_str());
    md << line;
  }
  // The thesis (section 8, "Normal-mapped reflective plane"): about 20 steps on the gaussian
  // plane; on the fractal one most of 100 tries per ray fail.
  md << "\n## Against the thesis (normal-mapped reflective planes)\n\n";
  for (const Row& r : rows) {
    if (r.scene != "gaussian-mirror-plane" && r.scene != "fractal-mirror-plane") continue;
    if (r.solver != "lm" && r.solver != "gd(beta_max=0.1)") continue;
    char line[512];
    std::snprintf(line, sizeof line,
                  "- %s, %s: success %.1f%% of %d seeds on the plane (100 tries find a "
                  "solution with probability %.1f%%), median %d iterations (thesis: %s)\n",
                  r.scene.c_str(), r.solver.c_str(), 100.0 * r.success, r.valid,
                  100.0 * (1.0 - std::pow(1.0 - r.success, 100.0)), r.median_it,
                  r.scene == "gaussian-mirror-plane" ? "about 20 steps on average"
                                                     : "most of 100 tries per ray fail");
    md << line;
  }
  md.close();
  std::printf("connect_bench: %s, %s\n", (out_dir / "connect.csv").c_str(),
              (out_dir / "connect.md").c_str());
  const std::string plot = "/usr/bin/python3 " SPECLINK_SOURCE_DIR "/scripts/plot_connect.py " +
                           (out_dir / "connect.csv").string() + " " +
                           (out_dir / "connect.png").string();
  if (std::system(plot.c_str()) != 0)
    std::fprintf(stderr, "connect_bench: plot failed (matplotlib?)\n");
  return 0;
}

}  // namespace
}  // namespace speclink

int main(int argc, char** argv) { return speclink::main_impl(argc, argv); }
