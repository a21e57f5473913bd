// speclink normals IN -o OUT.ply: normals and curvature for a cloud, written as binary PLY.
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli.h"
#include "option_table.h"
#include "speclink/core/format.h"
#include "speclink/core/parallel.h"
#include "speclink/core/stopwatch.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/xyz.h"
#include "speclink/scene/cloud_object.h"

namespace speclink::cli {
namespace {

// The command's own settings beside NormalOptions.
struct CommandOptions {
  std::string out, orient;  // orient "": auto, or viewpoint when --viewpoint is given
  std::string k = "auto";   // as given, for the summary line
  std::optional<glm::dvec3> viewpoint;
  int threads = 0;  // all cores
  bool fill = false, ascii = false, force = false;
  ReadOptions read;
};

// Every option, once: name, help, parser and the field it sets.
OptionTable option_table(NormalOptions& o, CommandOptions& c) {
  OptionTable t;
  t.text("-o", "OUT.ply", &c.out, "the output PLY", true);
  t.add(
      "--k", "N|auto",
      "neighbourhood size including the point, or auto (default): chosen per point from local "
      "noise, curvature and density",
      [&o, &c](const std::string& s) {
        c.k = s;
        if (s == "auto") return;
        try {
          o.k = int(parse_int("--k", s, 3, 65535));
        } catch (const UsageError& e) {
          throw UsageError(std::string(e.what()) + " or auto");
        }
      },
      [] { return std::string("auto"); });
  t.add(
      "--radius", "R", "leave out neighbours farther than R (default: no limit)",
      [&o](const std::string& s) {
        char* end = nullptr;
        o.radius = std::strtod(s.c_str(), &end);
        if (s.empty() || *end != 0 || !(o.radius > 0) || !std::isfinite(o.radius))
          throw UsageError("--radius: '" + s +
                           "', expected a distance > 0 (leave --radius out for no limit)");
      },
      [] { return std::string(); });
  t.add(
      "--method", enum_choices<NormalOptions::Method>(),
      "{default} (default: PCA refined by a quadric fit, with curvature) or pca",
      [&o](const std::string& s) {
        const auto m = parse_enum<NormalOptions::Method>(s);
        if (!m) throw UsageError("--method: '" + s + "', expected pca or jet");
        o.method = *m;
      },
      [&o] { return std::string(to_string(o.method)); });
  t.add(
      "--orient", "auto|sensor|viewpoint|mst|outward|none",
      "auto (default): towards the sensors when the input knows them (Stanford scans, .conf, a "
      "PCD VIEWPOINT other than PCL's default, any organized PCD); else towards the origin when "
      "the cloud is a camera's view from there (every point in front of PCL's default pose, "
      "z > 0, and one surface per line of sight); else outward. The output says which it used. "
      "sensor: towards the sensors (an error if there are none); viewpoint: towards the point "
      "--viewpoint gives; mst: Hoppe et al.'s "
      "propagation over a spanning tree; outward (for closed objects: mst, then each connected "
      "piece turned to face away from its centroid); none. The same names as a scene file's "
      "\"orient\"",
      [&c](const std::string& s) {
        if (s != "auto" && s != "sensor" && s != "viewpoint" && s != "mst" && s != "outward" &&
            s != "none")
          throw UsageError("--orient: '" + s +
                           "', expected auto, sensor, viewpoint, mst, outward or none");
        c.orient = s;
      },
      [] { return std::string("auto"); });
  t.add(
      "--viewpoint", "x,y,z", "orient towards this point (implies --orient viewpoint)",
      [&c](const std::string& s) { c.viewpoint = parse_point("--viewpoint", s); },
      [] { return std::string(); });
  t.integer("--threads", "N", &c.threads, 0, 4096,
            "threads (default: all cores); results do not depend on it (the Poisson step of "
            "--fill-holes always runs on one thread for that)");
  add_columns_option(t, c.read, "name the columns of a text input (as `speclink info --columns`)");
  t.flag("--fill-holes", &c.fill,
         "for scans of closed objects: append points where the scans saw nothing (Poisson "
         "surface of the oriented cloud, cloud/hole_fill.h), flagged filled=1 (input points: 0); "
         "needs an orientation (not --orient none)");
  t.flag("--ascii", &c.ascii, "write ascii PLY instead of binary");
  t.flag("--force", &c.force, "overwrite OUT if it exists");
  return t;
}

constexpr std::string_view kDescription =
    "Estimates a normal, surface variation and principal curvatures per point and writes PLY: "
    "x y z nx ny nz curvature k1 k2 valid status (+ the input's other properties), points in "
    "input order (non-finite input points are dropped and counted). Values an estimate lacks "
    "are NaN: nx ny nz and curvature where valid = 0, k1 k2 where status is not 0 (and with "
    "--method pca). Points at one position count as one neighbour and share one estimate.";

constexpr std::string_view kStatusCodes =
    "  status codes: 0 ok, 1 too few neighbours, 2 coincident points, 3 collinear,\n"
    "  4 ill-conditioned fit (PCA normal kept, no curvature)\n";

std::string usage() {
  NormalOptions o;
  CommandOptions c;
  return option_table(o, c).usage("normals", "IN", kDescription) + std::string(kStatusCodes);
}

// The output: input positions and properties, the estimates replacing any same-named ones;
// with hole filling, a `filled` flag for the points from index `first_filled` on. What an
// estimate lacks is NaN, never a zero that reads as a value (curvature 0 reads as flat).
PointCloud output_cloud(PointCloud in, const SurfaceEstimates& e,
                        std::optional<std::size_t> first_filled) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  PointCloud out;
  out.positions = std::move(in.positions);
  out.position_type = in.position_type;
  out.normals = e.normal;
  out.normal_type = ScalarType::kFloat32;
  for (std::size_t i = 0; i < out.normals.size(); ++i)
    if (!has_normal(e.status[i])) out.normals[i] = glm::vec3(kNaN);
  const std::size_t n = e.size();
  auto add = [&](const char* name, ScalarType type, auto value) {
    Channel c{name, type, std::vector<double>(n)};
    for (std::size_t i = 0; i < n; ++i) c.values[i] = double(value(i));
    out.channels.push_back(std::move(c));
  };
  auto curved = [&](std::size_t i) {
    return e.has_curvature() && e.status[i] == EstimateStatus::kOk;
  };
  add("curvature", ScalarType::kFloat32,
      [&](std::size_t i) { return has_normal(e.status[i]) ? e.variation[i] : kNaN; });
  add("k1", ScalarType::kFloat32, [&](std::size_t i) { return curved(i) ? e.k1[i] : kNaN; });
  add("k2", ScalarType::kFloat32, [&](std::size_t i) { return curved(i) ? e.k2[i] : kNaN; });
  add("valid", ScalarType::kUInt8, [&](std::size_t i) { return has_normal(e.status[i]) ? 1 : 0; });
  add("status", ScalarType::kUInt8, [&](std::size_t i) { return int(e.status[i]); });
  if (first_filled)
    add("filled", ScalarType::kUInt8, [&](std::size_t i) { return i >= *first_filled ? 1 : 0; });
  for (Channel& c : in.channels)
    if (!out.find_channel(c.name)) out.channels.push_back(std::move(c));
  return out;
}

}  // namespace

int run_normals(Args& args) {
  if (args.flag("--help") || args.flag("-h")) {
    std::fputs(usage().c_str(), stdout);
    return 0;
  }
  NormalOptions options;
  CommandOptions command;
  option_table(options, command).parse(args);
  const auto inputs = args.positionals("normals");
  if (inputs.size() != 1) throw UsageError("expected one input file\n" + usage());
  if (command.out.empty()) throw UsageError("-o OUT.ply is required");
  const std::string& out_path = command.out;
  const std::string& k_text = command.k;
  const std::string method(to_string(options.method));
  const bool has_viewpoint = command.viewpoint.has_value();
  std::string orient = command.orient;  // "": auto, or viewpoint with --viewpoint
  if (orient.empty()) orient = has_viewpoint ? "viewpoint" : "auto";
  const int threads = command.threads;
  const bool fill = command.fill, ascii = command.ascii, force = command.force;
  const ReadOptions& read_options = command.read;
  if (fill && orient == "none")
    throw UsageError(
        "--fill-holes needs oriented normals; use --orient auto, sensor, viewpoint, mst or "
        "outward");
  if (orient == "viewpoint" && !has_viewpoint)
    throw UsageError(
        "--orient viewpoint needs --viewpoint x,y,z (towards the sensors: --orient "
        "sensor)");
  if (has_viewpoint && orient != "viewpoint")
    throw UsageError("--viewpoint goes with --orient viewpoint, not --orient " + orient);
  const std::filesystem::path in_path = inputs[0], out = out_path;
  std::string out_ext = out.extension().string();
  for (char& ch : out_ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  if (out_ext != ".ply")
    throw UsageError("-o: '" + out_path + "' does not end in .ply (normals writes PLY)");
  check_output(out, in_path, force, "the input file");

  const ThreadLimit limit(threads);
  Stopwatch clock;
  SourceInfo source;
  PointCloud cloud = read_cloud(in_path, read_options, &source);
  const double read_s = clock.lap();
  for (const std::string& w : source.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (source.warnings_dropped)
    std::fprintf(stderr, "warning: ... and %zu more\n", source.warnings_dropped);
  // What of the input the estimates replace in the output (output_cloud).
  std::string replaced = cloud.has_normals() ? "normals" : "";
  for (const char* name : {"curvature", "k1", "k2", "valid", "status", "filled"})
    if (cloud.find_channel(name) && (fill || std::string_view(name) != "filled"))
      replaced += (replaced.empty() ? "" : ", ") + std::string(name);
  if (cloud.empty()) throw Error(in_path.string() + ": no finite points to estimate normals for");

  CloudObjectOptions object_options;
  object_options.normals = CloudObjectOptions::Normals::kEstimate;
  object_options.estimate = options;
  OrientOptions orient_options;
  if (orient == "auto") {
    orient_options.method = OrientOptions::Method::kAuto;
  } else if (orient == "viewpoint") {
    orient_options.method = OrientOptions::Method::kViewpoint;
    orient_options.viewpoint = *command.viewpoint;
  } else if (orient == "sensor") {
    if (!knows_sensors(cloud))
      throw UsageError(in_path.string() +
                       " has no sensor pose; give --orient viewpoint --viewpoint x,y,z or use "
                       "--orient mst");
    orient_options.method = OrientOptions::Method::kSensor;
  } else if (orient == "mst") {
    orient_options.method = OrientOptions::Method::kMst;
  } else if (orient == "outward") {
    orient_options.method = OrientOptions::Method::kOutward;
  } else {
    orient_options.method = OrientOptions::Method::kNone;
  }
  object_options.orient = orient_options;
  if (fill) {
    HoleFillOptions fo;
    // PCL's Poisson splits its work by thread count, and its surface (so the filled points)
    // changes with it; on one thread the output is the same whatever --threads says.
    fo.threads = 1;
    object_options.fill_holes = fo;
  }
  const std::size_t dropped = cloud.nonfinite_dropped;
  CloudObject object;
  try {
    object = build_cloud_object(std::move(cloud), object_options);
  } catch (const std::invalid_argument& x) {
    throw Error(in_path.string() + ": " + x.what());
  }
  clock.lap();
  const CloudReport& report = object.report;
  std::string notes;
  if (report.repeats)
    notes += strf(
        ", %s points repeat a position (%s at (%g, %g, %g)): each position counted "
        "once",
        grouped(report.repeats).c_str(), grouped(report.most_copies).c_str(), report.most_copied.x,
        report.most_copied.y, report.most_copied.z);
  if (report.fill)
    notes += strf(", %s points filling holes (Poisson depth %d, %.3f s)",
                  grouped(report.fill->points).c_str(), report.fill->depth, report.fill->seconds);
  if (!replaced.empty())
    std::printf("normals: %s's own %s replaced by the estimates (not in %s)\n",
                in_path.string().c_str(), replaced.c_str(), out.string().c_str());
  write_ply(out,
            output_cloud(std::move(object.cloud), object.estimates,
                         fill ? std::optional<std::size_t>(object.first_filled) : std::nullopt),
            ascii ? PlyEncoding::kAscii : PlyEncoding::kBinaryLittleEndian);
  const double write_s = clock.lap();

  const auto& counts = report.status;
  std::size_t invalid = 0;
  for (std::size_t s = 1; s < counts.size(); ++s) invalid += counts[s];
  std::printf(
      "normals: %s points (%s non-finite dropped), %s k=%s (mean %.1f%s), %s, "
      "%s not ok [few %s, coincident %s, collinear %s, "
      "ill-conditioned %s]%s | "
      "read %.3f s, tree + estimate %.3f s, orient %.3f s, write %.3f s -> %s\n",
      grouped(report.points).c_str(), grouped(dropped).c_str(), method.c_str(), k_text.c_str(),
      report.mean_k, describe_sizes(report.depth_levels, report.refit).c_str(),
      describe_orientation(orient_options.method, report.orientation).c_str(),
      grouped(invalid).c_str(), grouped(counts[1]).c_str(), grouped(counts[2]).c_str(),
      grouped(counts[3]).c_str(), grouped(counts[4]).c_str(), notes.c_str(), read_s,
      report.estimate_seconds, report.orient_seconds, write_s, out.string().c_str());
  return 0;
}

}  // namespace speclink::cli
