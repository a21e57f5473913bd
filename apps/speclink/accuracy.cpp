// speclink accuracy: the PCA-curvature accuracy test. Samples analytic surfaces with known
// normals and curvatures, sweeps neighbourhood size and method (speclink pca, jet, and PCL's
// NormalEstimationOMP as a baseline in the same run), and reports error against time. With
// --scans, the same on the raw Stanford scans against the zipper reconstruction's normals.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli.h"
#include "option_table.h"
#include "progress.h"
#include "speclink/cloud/error_metrics.h"
#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/pcl_baseline.h"
#include "speclink/cloud/reference_surface.h"
#include "speclink/cloud/surface_samples.h"
#include "speclink/core/parallel.h"
#include "speclink/core/stopwatch.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/file_bytes.h"
#include "speclink/io/ply.h"

namespace speclink::cli {
namespace {

// What the command reads from its options.
struct CommandOptions {
  std::string out = "accuracy";
  std::string surfaces = "plane,sphere,cylinder,torus,paraboloid,saddle";
  std::string noise = "0,0.125,0.6,1.2", density = "uniform,nonuniform";
  std::string k = "8,16,32,64,128,256,auto", methods = "pca,jet,pcl";
  int n = 10000, threads = 0;  // threads 0: all cores
  std::uint64_t seed = 1;
  std::string scans, reference;
  bool force = false;
};

// Every option, once: name, help, parser and the field it sets (whose value there is the
// default the help states).
OptionTable option_table(CommandOptions& c) {
  OptionTable t;
  t.text("-o", "DIR", &c.out,
         "output folder (default {default}): accuracy.csv, accuracy.md, accuracy.png");
  t.text("--surfaces", "LIST", &c.surfaces, "{default} (default: all)");
  t.text("--noise", "LIST", &c.noise,
         "Gaussian noise in percent of the bounding-box diagonal (default {default})");
  t.text("--density", "LIST", &c.density, "{default} (default: both)");
  t.text("--k", "LIST", &c.k,
         "neighbourhood sizes, 'auto' for speclink's scale selection (default {default})");
  t.text("--methods", "LIST", &c.methods,
         "{default} (default: all; pcl = PCL NormalEstimationOMP)");
  t.integer("--n", "N", &c.n, 16, 100'000'000, "points per surface (default {default})");
  t.integer("--threads", "N", &c.threads, 0, 4096, "threads for every method (default: all cores)");
  t.integer("--seed", "S", &c.seed, 0, 0x7fffffffffffffffL,
            "the samples' random seed (default {default})");
  t.text("--scans", "CONF", &c.scans,
         "a Stanford .conf: also score each raw scan against --reference");
  t.text("--reference", "MESH.ply", &c.reference,
         "the reconstruction whose vertex normals the scans are scored against");
  t.join_previous();
  t.flag("--force", &c.force, "overwrite existing outputs");
  return t;
}

std::string usage() {
  CommandOptions c;
  return option_table(c).usage(
      "accuracy", "", "Normal and curvature accuracy on analytic surfaces, error against time.");
}

// A comma-separated list of option `option`: empty for "", a usage error for an empty item
// ("a,,b", "a,"), as the other commands' lists.
std::vector<std::string> split_list(const char* option, const std::string& s) {
  std::vector<std::string> out;
  if (s.empty()) return out;
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t comma = std::min(s.find(',', start), s.size());
    if (comma == start) throw UsageError(std::string(option) + ": '" + s + "' has an empty item");
    out.push_back(s.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

// An entry of --k: a neighbourhood size in 3..65535, or "auto" (0).
int k_value(const std::string& k) {
  if (k == "auto") return 0;
  try {
    return int(parse_int("--k", k, 3, 65535));
  } catch (const UsageError& e) {
    throw UsageError(std::string(e.what()) + " or auto");
  }
}

Surface surface_by_name(const std::string& name) {
  if (name == "plane") return Surface::plane();
  if (name == "sphere") return Surface::sphere();
  if (name == "cylinder") return Surface::cylinder();
  if (name == "torus") return Surface::torus();
  if (name == "paraboloid") return Surface::paraboloid();
  if (name == "saddle") return Surface::saddle();
  throw UsageError("--surfaces: unknown surface '" + name +
                   "', expected plane, sphere, cylinder, torus, paraboloid or saddle");
}

struct Row {
  std::string surface, density, method, k;
  double noise_pct = 0;
  std::size_t n = 0;
  double mean_k = 0;                                // neighbours used on average
  ErrorStats normal;                                // degrees
  std::optional<ErrorStats> mean_curv, gauss_curv;  // relative to the largest true |k|
  double us_per_point = 0;
};

struct Truth {
  std::vector<glm::dvec3> normal;
  std::vector<double> k1, k2;        // empty: no curvature truth (scans)
  std::vector<std::uint8_t> scored;  // empty: every point; else 0 = no truth here
  double flat_scale = 1.0;           // curvature scale where the truth is flat (1 / diagonal)
};

// One method's output over a cloud.
struct Estimate {
  std::vector<glm::vec3> normal;
  std::vector<std::uint8_t> valid;
  std::optional<SurfaceEstimates> jet;  // speclink's estimates (curvature when kJet)
  double seconds = 0;                   // tree + estimation
  double mean_k = 0;
};

Estimate estimate(const PointCloud& cloud, const std::string& method, int k, int threads,
                  double tree_seconds, const KdTree& tree) {
  Estimate e;
  if (method == "pcl") {
    PclNormals p = pcl_normals(cloud, k, threads);
    e.valid.resize(p.normal.size());
    for (std::size_t i = 0; i < e.valid.size(); ++i)
      e.valid[i] = std::isfinite(p.normal[i].x + p.normal[i].y + p.normal[i].z);
    e.normal = std::move(p.normal);
    e.seconds = p.tree_seconds + p.estimate_seconds;
    e.mean_k = k;
    return e;
  }
  NormalOptions options;
  options.method = method == "pca" ? NormalOptions::Method::kPca : NormalOptions::Method::kJet;
  options.k = k;
  const Stopwatch clock;
  SurfaceEstimates s = estimate_normals(cloud, options, &tree);
  e.seconds = tree_seconds + clock.seconds();
  e.valid.resize(s.size());
  double ksum = 0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    e.valid[i] = has_normal(s.status[i]);
    ksum += s.k_used[i];
  }
  e.mean_k = s.size() ? ksum / double(s.size()) : 0;
  e.normal = s.normal;
  e.jet = std::move(s);
  return e;
}

// Per-point errors of an estimate, appended to the pools (so that scans can be pooled).
struct ErrorPool {
  std::vector<double> angle, mean_curv, gauss_curv;
  std::vector<std::uint8_t> angle_valid, curv_valid;
  bool has_curvature = false;

  void add(const Truth& truth, const Estimate& e) {
    const std::size_t n = e.normal.size();
    const bool curv = e.jet && e.jet->has_curvature() && !truth.k1.empty();
    has_curvature |= curv;
    for (std::size_t i = 0; i < n; ++i) {
      if (!truth.scored.empty() && !truth.scored[i]) continue;
      angle.push_back(unoriented_angle_deg(glm::dvec3(e.normal[i]), truth.normal[i]));
      angle_valid.push_back(e.valid[i]);
      if (!curv) continue;
      const SurfaceEstimates& j = *e.jet;
      curv_valid.push_back(j.status[i] == EstimateStatus::kOk);
      const double kref =
          std::max({std::abs(truth.k1[i]), std::abs(truth.k2[i]), truth.flat_scale});
      // Curvature signs follow the normal: bring the estimate to the truth's orientation.
      const double sign = glm::dot(glm::dvec3(e.normal[i]), truth.normal[i]) < 0 ? -1.0 : 1.0;
      mean_curv.push_back((sign * j.mean_curvature(i) - 0.5 * (truth.k1[i] + truth.k2[i])) / kref);
      gauss_curv.push_back((j.gaussian_curvature(i) - truth.k1[i] * truth.k2[i]) / (kref * kref));
    }
  }
  void fill(Row& row) const {
    row.normal = error_stats(angle, angle_valid);
    if (has_curvature) {
      row.mean_curv = error_stats(mean_curv, curv_valid);
      row.gauss_curv = error_stats(gauss_curv, curv_valid);
    }
  }
};

std::string fmt(double v, const char* f = "%.4g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

// Both tables are written through write_text_atomically (io/file_bytes.h): a failed write (a full
// disk) throws naming the file and leaves no partial one.
void write_csv(const std::filesystem::path& path, const std::vector<Row>& rows) {
  std::ostringstream f;
  f << "surface,density,noise_pct,method,k,mean_k,n,normal_rms_deg,normal_mean_deg,"
       "normal_p95_deg,normal_max_deg,invalid,mean_curv_rel_rms,mean_curv_rel_p95,gauss_curv_rel_"
       "rms,"
       "us_per_point\n";
  for (const Row& r : rows) {
    f << r.surface << ',' << r.density << ',' << r.noise_pct << ',' << r.method << ',' << r.k << ','
      << fmt(r.mean_k) << ',' << r.n << ',' << fmt(r.normal.rms, "%.6g") << ','
      << fmt(r.normal.mean, "%.6g") << ',' << fmt(r.normal.p95, "%.6g") << ','
      << fmt(r.normal.max, "%.6g") << ',' << r.normal.invalid << ','
      << (r.mean_curv ? fmt(r.mean_curv->rms, "%.6g") : "") << ','
      << (r.mean_curv ? fmt(r.mean_curv->p95, "%.6g") : "") << ','
      << (r.gauss_curv ? fmt(r.gauss_curv->rms, "%.6g") : "") << ',' << fmt(r.us_per_point, "%.4g")
      << '\n';
  }
  write_text_atomically(path, f.str());
}

void write_markdown(const std::filesystem::path& path, const std::vector<Row>& rows, int threads) {
  std::ostringstream f;
  f << "# speclink accuracy\n\n"
    << threads << " threads. Normal errors are unoriented angles in "
    << "degrees; curvature errors are relative to the largest true principal curvature "
    << "(1/diagonal where the surface is flat); time is tree + estimation per point.\n\n";
  f << "| surface | density | noise % | method | k | mean k | normal RMS deg | normal mean deg "
       "| normal p95 deg | invalid | H rel RMS | K rel RMS | us/point |\n";
  f << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows)
    f << "| " << r.surface << " | " << r.density << " | " << r.noise_pct << " | " << r.method
      << " | " << r.k << " | " << fmt(r.mean_k, "%.1f") << " | " << fmt(r.normal.rms) << " | "
      << fmt(r.normal.mean) << " | " << fmt(r.normal.p95) << " | " << r.normal.invalid << " | "
      << (r.mean_curv ? fmt(r.mean_curv->rms) : "-") << " | "
      << (r.gauss_curv ? fmt(r.gauss_curv->rms) : "-") << " | " << fmt(r.us_per_point, "%.3g")
      << " |\n";
  write_text_atomically(path, f.str());
}

// Runs python3 (Debian's, which carries python3-matplotlib; a python3 earlier on PATH may not)
// with `args`, its output on stderr (or, quiet, nowhere); its exit status, -1 if it could not be
// started, -2 if a signal ended it.
int run_python(std::vector<std::string> args, bool quiet = false) {
  const std::string python =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  args.insert(args.begin(), python);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (quiet) {
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  } else {
    posix_spawn_file_actions_adddup2(&actions, STDERR_FILENO, STDOUT_FILENO);
  }
  std::fflush(stdout);
  pid_t pid = 0;
  const int spawned = ::posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  int status = 0;
  if (spawned != 0 || ::waitpid(pid, &status, 0) != pid) return -1;
  if (WIFSIGNALED(status)) return -2;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The plot (scripts/plot_accuracy.py): error against time per point, a panel per surface and
// noise level, drawn into a temporary file beside `png` and renamed into place. False (with
// the reason in `why`) where there is nothing to draw it with (no script, no python3 with
// matplotlib); throws Error naming `png` if the script fails otherwise (a full disk), leaving
// no partial file.
bool write_plot(const std::filesystem::path& csv, const std::filesystem::path& png,
                std::string& why) {
  const std::filesystem::path script =
      std::filesystem::path(SPECLINK_SCRIPTS_DIR) / "plot_accuracy.py";
  if (!std::filesystem::exists(script)) {
    why = script.string() + " not found";
    return false;
  }
  if (run_python({"-c", "import matplotlib"}, true) != 0) {
    why = "python3 with matplotlib not found";
    return false;
  }
  const std::filesystem::path temp = png.parent_path() / ("." + png.filename().string() + "." +
                                                          std::to_string(::getpid()) + ".png");
  const int status = run_python({script.string(), csv.string(), temp.string()});
  std::error_code ec;
  if (status != 0 || !std::filesystem::exists(temp, ec)) {
    std::filesystem::remove(temp, ec);
    const std::string how =
        status == -2   ? "was killed by a signal"
        : status == -1 ? "could not be run"
                       : "failed (exit status " + std::to_string(status) + ", its message above)";
    throw Error(png.string() + ": " + script.filename().string() + " " + how + "; " +
                csv.filename().string() + " and the table are written");
  }
  std::filesystem::rename(temp, png, ec);
  if (ec) {
    std::filesystem::remove(temp, ec);
    throw Error("cannot write " + png.string() + " (" + ec.message() + ")");
  }
  return true;
}

// The raw scans of a .conf, each with the reconstruction's interpolated normals as the truth
// where it lies within 1 mm of the reconstruction. Loaded before the synthetic sweep, so that a
// bad --scans or --reference fails at once.
struct ScanSet {
  std::vector<PointCloud> scans;
  std::vector<Truth> truths;
  std::vector<KdTree> trees;
  std::vector<double> tree_seconds;
};

// Both files exist and can be read (naming every one that cannot), --reference is a PLY mesh
// and --scans a .conf; UsageError / Error otherwise.
void check_scan_inputs(const std::filesystem::path& conf, const std::filesystem::path& reference) {
  if (conf.extension() != ".conf")
    throw UsageError("--scans: '" + conf.string() + "' is not a Stanford .conf file");
  if (reference.extension() != ".ply")
    throw UsageError("--reference: '" + reference.string() + "' is not a PLY mesh (.ply)");
  std::string problems;
  for (const auto& [option, p] :
       {std::pair{"--scans", conf}, std::pair{"--reference", reference}}) {
    std::error_code ec;
    std::string problem;
    if (!std::filesystem::exists(p, ec))
      problem = "no such file";
    else if (std::filesystem::is_directory(p, ec))
      problem = "is a directory, expected a file";
    else if (::access(p.c_str(), R_OK) != 0)
      problem = std::string("cannot read (") + std::strerror(errno) + ")";
    if (problem.empty()) continue;
    if (!problems.empty()) problems += "; ";
    problems += std::string(option) + " " + p.string() + ": " + problem;
  }
  if (!problems.empty()) throw Error(problems);
}

ScanSet load_scans(const std::filesystem::path& conf, const std::filesystem::path& reference) {
  std::vector<glm::uvec3> triangles;
  PointCloud mesh = read_ply(reference, {}, nullptr, &triangles);
  if (triangles.empty()) throw Error(reference.string() + ": no faces, expected a triangle mesh");
  const ReferenceSurface surface(std::move(mesh.positions), std::move(triangles), 0.001);
  const PointCloud merged = read_cloud(conf);
  ScanSet set;
  set.scans.resize(merged.scans.size());
  set.truths.resize(merged.scans.size());
  for (std::size_t i = 0; i < merged.size(); ++i) {
    const std::size_t s = merged.scan_index(i);
    const auto c = surface.closest(merged.positions[i]);
    set.scans[s].positions.push_back(merged.positions[i]);
    set.truths[s].normal.push_back(c ? c->normal : glm::dvec3(0, 0, 1));
    set.truths[s].scored.push_back(c.has_value());
  }
  for (const PointCloud& s : set.scans) {
    const Stopwatch clock;
    set.trees.emplace_back(s.positions);
    set.tree_seconds.push_back(clock.seconds());
  }
  return set;
}

// Each scan is estimated on its own (as a user would), errors pooled over the scored points.
void run_scans(const ScanSet& set, const std::vector<std::string>& methods,
               const std::vector<std::string>& ks, int threads, std::vector<Row>& rows) {
  Progress progress("accuracy scans", methods.size() * ks.size());
  for (const std::string& method : methods)
    for (const std::string& k : ks) {
      progress.advance(method + " k=" + k);
      if (method == "pcl" && k == "auto") continue;
      Row row{"bunny-scans", "raw", method, k};
      ErrorPool pool;
      double seconds = 0, ksum = 0;
      for (std::size_t s = 0; s < set.scans.size(); ++s) {
        const Estimate e =
            estimate(set.scans[s], method, k_value(k), threads, set.tree_seconds[s], set.trees[s]);
        pool.add(set.truths[s], e);
        seconds += e.seconds;
        ksum += e.mean_k * double(set.scans[s].size());
        row.n += set.scans[s].size();
      }
      pool.fill(row);
      row.us_per_point = 1e6 * seconds / double(row.n);
      row.mean_k = ksum / double(row.n);
      rows.push_back(std::move(row));
    }
}

}  // namespace

int run_accuracy(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  CommandOptions c;
  option_table(c).parse(args);
  if (!args.positionals("accuracy").empty()) throw UsageError("accuracy takes no file arguments");
  const std::filesystem::path out_dir = c.out;
  const auto surfaces = split_list("--surfaces", c.surfaces);
  const auto noises = split_list("--noise", c.noise);
  const auto densities = split_list("--density", c.density);
  const auto ks = split_list("--k", c.k);
  const auto methods = split_list("--methods", c.methods);
  const auto n = std::size_t(c.n);
  const int threads = c.threads;
  const std::uint64_t seed = c.seed;
  const std::string& scans = c.scans;
  const std::string& reference = c.reference;
  const bool force = c.force;
  if (scans.empty() != reference.empty()) throw UsageError("--scans and --reference go together");
  for (const std::string& m : methods)
    if (m != "pca" && m != "jet" && m != "pcl")
      throw UsageError("--methods: unknown method '" + m + "', expected pca, jet or pcl");
  for (const std::string& k : ks) k_value(k);
  std::vector<Surface> surface_list;
  for (const std::string& s : surfaces) surface_list.push_back(surface_by_name(s));
  std::vector<double> noise_list;
  for (const std::string& s : noises) {
    noise_list.push_back(parse_number_in("--noise", s, 0.0, 50.0));
  }
  for (const std::string& d : densities)
    if (d != "uniform" && d != "nonuniform")
      throw UsageError("--density: unknown '" + d + "', expected uniform or nonuniform");
  // Every row is a method at a k (PCL has no 'auto'), on each sampled surface and on the scans.
  const std::string nothing = "nothing to compute: ";
  if (methods.empty()) throw UsageError(nothing + "--methods lists no method");
  if (ks.empty()) throw UsageError(nothing + "--k lists no neighbourhood size");
  bool any_pair = false;
  for (const std::string& m : methods)
    for (const std::string& k : ks) any_pair |= !(m == "pcl" && k == "auto");
  if (!any_pair)
    throw UsageError(nothing +
                     "--methods pcl takes only a fixed k and --k lists only auto; add one, e.g. "
                     "--k 16,auto");
  if (scans.empty()) {
    if (surfaces.empty()) throw UsageError(nothing + "--surfaces lists no surface");
    if (noises.empty()) throw UsageError(nothing + "--noise lists no noise level");
    if (densities.empty()) throw UsageError(nothing + "--density lists no density");
  }

  if (!scans.empty()) check_scan_inputs(scans, reference);

  std::error_code ec;
  if (std::filesystem::exists(out_dir, ec) && !std::filesystem::is_directory(out_dir, ec))
    throw Error("-o " + out_dir.string() + ": exists and is not a directory (-o names a folder)");
  // The folders this run makes (-o a/b/c where only a exists: b and c) are removed again if the
  // run fails before writing into them.
  std::filesystem::path first_made;
  for (std::filesystem::path p = out_dir; !p.empty() && !std::filesystem::exists(p, ec);
       p = p.parent_path()) {
    first_made = p;
    if (p == p.parent_path()) break;
  }
  std::filesystem::create_directories(out_dir, ec);
  if (ec)
    throw Error("-o " + out_dir.string() + ": cannot create the folder (" + ec.message() + ")");
  struct RemoveIfEmpty {
    std::filesystem::path dir, top;  // remove dir and its parents up to top while empty
    ~RemoveIfEmpty() {
      if (top.empty()) return;
      std::error_code e;
      for (std::filesystem::path p = dir; !p.empty(); p = p.parent_path()) {
        if (!std::filesystem::is_empty(p, e) || e || !std::filesystem::remove(p, e)) return;
        if (p == top || p == p.parent_path()) return;
      }
    }
  } cleanup{out_dir, first_made};
  const auto csv = out_dir / "accuracy.csv", md = out_dir / "accuracy.md",
             png = out_dir / "accuracy.png";
  for (const auto& p : {csv, md, png}) check_output(p, {}, force);
  const std::optional<ScanSet> scan_set =
      scans.empty() ? std::nullopt : std::optional<ScanSet>(load_scans(scans, reference));

  const ThreadLimit limit(threads);
  const int used_threads = max_threads();
  std::vector<Row> rows;
  Progress progress("accuracy", surface_list.size() * noise_list.size() * densities.size());
  for (std::size_t si = 0; si < surface_list.size(); ++si)
    for (const double noise : noise_list)
      for (const std::string& density : densities) {
        progress.advance(surfaces[si] + " " + fmt(noise) + "% " + density);
        Truth truth;
        const PointCloud cloud =
            sample_surface(surface_list[si], n, noise / 100.0,
                           density == "uniform" ? Density::kUniform : Density::kNonUniform, seed,
                           &truth.normal, &truth.k1, &truth.k2);
        truth.flat_scale = 1.0 / surface_bounds(surface_list[si]).diagonal();
        const Stopwatch clock;
        const KdTree tree(cloud.positions);
        const double tree_seconds = clock.seconds();
        for (const std::string& method : methods)
          for (const std::string& k : ks) {
            if (method == "pcl" && k == "auto") continue;
            const Estimate e =
                estimate(cloud, method, k_value(k), used_threads, tree_seconds, tree);
            Row r{surfaces[si], density, method, k, noise, cloud.size(), e.mean_k};
            ErrorPool pool;
            pool.add(truth, e);
            pool.fill(r);
            r.us_per_point = 1e6 * e.seconds / double(cloud.size());
            rows.push_back(std::move(r));
          }
      }
  progress.finish();
  if (scan_set) run_scans(*scan_set, methods, ks, used_threads, rows);

  write_csv(csv, rows);
  write_markdown(md, rows, used_threads);
  std::string why;
  const bool plotted = write_plot(csv, png, why);
  std::printf("accuracy: %zu rows, %d threads\n  %s\n  %s\n  %s%s%s\n", rows.size(), used_threads,
              csv.string().c_str(), md.string().c_str(), plotted ? png.string().c_str() : "",
              plotted ? "" : "(no plot: ", plotted ? "" : (why + ")").c_str());
  return 0;
}

}  // namespace speclink::cli
