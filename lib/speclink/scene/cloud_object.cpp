#include "speclink/scene/cloud_object.h"

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "speclink/cloud/coincident.h"
#include "speclink/cloud/shape_from_normals.h"
#include "speclink/core/format.h"
#include "speclink/core/stopwatch.h"

namespace speclink {
namespace {

// The orientation when none is given: the file's normals as they are, estimates kAuto.
OrientOptions default_orientation(bool from_file) {
  OrientOptions o;
  o.method = from_file ? OrientOptions::Method::kNone : OrientOptions::Method::kAuto;
  return o;
}

[[noreturn]] void step_failed(const char* step, const std::exception& e) {
  throw std::invalid_argument(std::string("cannot ") + step + ": " + e.what());
}

}  // namespace

CloudObject build_cloud_object(PointCloud cloud, const CloudObjectOptions& options) {
  using Normals = CloudObjectOptions::Normals;
  CloudObject out;
  CloudReport& r = out.report;
  r.points = cloud.size();
  if (const Coincident co = find_coincident(cloud.positions); !co.all_distinct()) {
    r.repeats = co.repeats(cloud.size());
    r.most_copies = co.largest;
    r.most_copied = cloud.positions[co.first[co.largest_position]];
  }
  if (options.normals == Normals::kFromFile && !cloud.has_normals())
    throw std::invalid_argument("cannot use the file's normals: the cloud has none");
  const bool from_file = options.normals == Normals::kFromFile ||
                         (options.normals == Normals::kAuto && cloud.has_normals());
  OrientOptions orient = options.orient ? *options.orient : default_orientation(from_file);
  orient.file_from_cloud = options.file_from_cloud;
  r.normals_from_file = from_file;
  r.orient = orient.method;

  Stopwatch clock;
  try {
    if (from_file) {
      std::vector<glm::vec3> normals = std::move(cloud.normals);
      cloud.normals.clear();
      r.orientation = orient_normals(cloud, normals, orient);
      r.orient_seconds = clock.lap();
      ShapeFromNormalsOptions so;
      if (options.shape_k > 0) so.k = options.shape_k;
      r.k = so.k;
      out.estimates = shape_from_normals(cloud, normals, so);
      r.estimate_seconds = clock.lap();
    } else {
      r.method = options.estimate.method;
      r.k = options.estimate.k;
      NormalOptions estimate = options.estimate;
      estimate.file_from_cloud = options.file_from_cloud;  // depth levels in the file's z
      out.estimates = estimate_normals(cloud, estimate);
      r.estimate_seconds = clock.lap();
      r.orientation = orient_normals(cloud, out.estimates, orient);
      r.orient_seconds = clock.lap();
    }
  } catch (const std::invalid_argument& e) {
    step_failed("estimate normals", e);
  }
  double k_sum = 0.0;
  for (std::uint16_t k : out.estimates.k_used) k_sum += k;
  r.mean_k = cloud.empty() ? 0.0 : k_sum / double(cloud.size());
  r.depth_levels = out.estimates.depth_levels;
  r.refit = out.estimates.refit;
  r.status = out.estimates.status_counts();

  out.first_filled = cloud.size();
  if (options.fill_holes) {
    try {
      const HoleFill fill = fill_holes(cloud, out.estimates, *options.fill_holes);
      append(cloud, out.estimates, fill);
      r.fill =
          FillReport{fill.size(), fill.depth, options.fill_holes->gap, fill.spacing, fill.seconds};
    } catch (const std::invalid_argument& e) {
      step_failed("fill holes", e);
    }
    clock.lap();
  }

  if (options.splats) {
    try {
      out.splats = SplatCloud::from_estimates(cloud, out.estimates, *options.splats);
    } catch (const std::invalid_argument& e) {
      step_failed("build splats", e);
    }
    r.splat_options = options.splats;
    r.splats = out.splats.size();
    r.splat_seconds = clock.lap();
  }
  out.cloud = std::move(cloud);
  return out;
}

std::string describe_sizes(double depth_levels, std::size_t refit) {
  std::string text;
  if (depth_levels > 0.0)
    appendf(text,
            depth_levels < 0.01 ? "; depth levels at %.1f %% of seeds"
                                : "; depth levels at %.0f %% of seeds",
            100.0 * depth_levels);
  if (refit > 0) appendf(text, "; %zu refit over more neighbours", refit);
  return text;
}

std::string describe_orientation(OrientOptions::Method requested, const OrientReport& r) {
  using Method = OrientOptions::Method;
  std::string text = "orient " + std::string(to_string(requested));
  if (requested == Method::kNone) return text;
  std::string why;
  if (requested == Method::kAuto) {
    text += ": " + std::string(to_string(r.used));
    if (r.used == Method::kSensor) {
      why = "every scan has one; ";
    } else if (r.view && r.view->is_camera()) {
      why = strf("a camera's view from the origin, %.1f %% of the points hidden; ",
                 100.0 * r.view->hidden);
    } else if (r.view) {
      why = "not a camera's view from the origin: ";
      if (r.view->behind)
        appendf(why, "%zu points behind it; ", r.view->behind);
      else if (r.view->half_angle > 80.0)
        appendf(why, "points %.0f degrees off its axis; ", r.view->half_angle);
      else
        appendf(why, "%.0f %% of the points hidden; ", 100.0 * r.view->hidden);
    }
  }
  appendf(text, " (%s%zu flipped, %zu unoriented)", why.c_str(), r.flipped, r.unoriented);
  return text;
}

std::string describe(const CloudReport& r) {
  std::string text;
  if (r.normals_from_file) {
    appendf(text, "normals from file, shape operators fitted to them (k %d) in %.3f s", r.k,
            r.estimate_seconds);
  } else {
    const bool pca = r.method == NormalOptions::Method::kPca;
    appendf(text, "normals estimated (%s, k %s, mean %.1f%s%s) in %.3f s", pca ? "pca" : "jet",
            r.k ? std::to_string(r.k).c_str() : "auto", r.mean_k,
            describe_sizes(r.depth_levels, r.refit).c_str(), pca ? ", no curvature" : "",
            r.estimate_seconds);
  }
  text += ", " + describe_orientation(r.orient, r.orientation);
  if (r.orient != OrientOptions::Method::kNone) appendf(text, " in %.3f s", r.orient_seconds);
  if (r.repeats)
    appendf(text,
            ", %zu points repeat a position (%zu at (%g, %g, %g)), each position counted once",
            r.repeats, r.most_copies, r.most_copied.x, r.most_copied.y, r.most_copied.z);
  if (r.without_normal()) appendf(text, ", %zu without a normal", r.without_normal());
  if (r.without_curvature()) appendf(text, ", %zu without curvature", r.without_curvature());
  if (r.fill)
    appendf(text,
            ", %zu points filling holes (Poisson depth %d, gap %g spacings of %.3g) in %.3f s",
            r.fill->points, r.fill->depth, r.fill->gap, r.fill->spacing, r.fill->seconds);
  if (r.splat_options)
    appendf(text, ", %zu splats (k %d, radius_scale %g, %s surface) in %.3f s", r.splats,
            r.splat_options->k, r.splat_options->radius_scale,
            r.splat_options->surface == SplatOptions::Surface::kSmooth ? "smooth" : "disks",
            r.splat_seconds);
  return text;
}

}  // namespace speclink
