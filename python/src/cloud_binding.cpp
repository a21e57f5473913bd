// Clouds, their normals and the KD-tree: speclink.read_cloud, speclink.Cloud,
// speclink.estimate_normals and speclink.KdTree (cloud/point_cloud.h, io/cloud_io.h,
// cloud/normals.h, cloud/orientation.h, cloud/kd_tree.h).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "arrays.h"
#include "bindings.h"
#include "speclink/cloud/kd_tree.h"
#include "speclink/cloud/normals.h"
#include "speclink/cloud/orientation.h"
#include "speclink/cloud/point_cloud.h"
#include "speclink/core/parallel.h"
#include "speclink/core/stopwatch.h"
#include "speclink/io/cloud_io.h"

namespace speclink::python {
namespace {

// A cloud and what its reader said about the file (empty for a cloud made from arrays).
struct Cloud {
  PointCloud cloud;
  SourceInfo source;
};

py::array vec3(const glm::dvec3& v) {
  return py::array_t<double>(std::vector<py::ssize_t>{3}, &v.x);
}

py::dict source_dict(const SourceInfo& s) {
  py::dict d;
  d["format"] = s.format;
  d["encoding"] = s.encoding;
  d["points_in_file"] = s.points_in_file;
  d["other_elements"] = s.other_elements;
  d["scans_merged"] = s.scans_merged;
  d["columns"] = s.columns;
  d["warnings"] = s.warnings;
  d["warnings_dropped"] = s.warnings_dropped;
  return d;
}

Cloud make_cloud(py::handle positions, py::handle normals) {
  Cloud c;
  c.cloud.positions = points_from(positions, "positions", true);
  c.cloud.position_type = ScalarType::kFloat64;
  if (!normals.is_none()) {
    const std::vector<glm::dvec3> n = points_from(normals, "normals", true);
    if (n.size() != c.cloud.size())
      throw py::value_error("normals: " + std::to_string(n.size()) + " rows for " +
                            std::to_string(c.cloud.size()) + " positions");
    c.cloud.normals.assign(n.begin(), n.end());
  }
  return c;
}

OrientOptions::Method orient_method(const std::string& name) {
  using M = OrientOptions::Method;
  for (M m : {M::kAuto, M::kSensor, M::kViewpoint, M::kMst, M::kOutward, M::kNone})
    if (to_string(m) == name) return m;
  throw py::value_error("orient: '" + name +
                        "', expected 'auto', 'sensor', 'mst', 'outward', 'none' or a viewpoint "
                        "(x, y, z)");
}

// What an estimate lacks becomes NaN, as `speclink normals` writes it: a zero curvature or
// normal would read as a value (SurfaceEstimates keeps zeros and a status instead).
void mark_missing(SurfaceEstimates& e) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < e.size(); ++i) {
    if (!has_normal(e.status[i])) {
      e.normal[i] = glm::vec3(kNaN);
      e.variation[i] = kNaN;
    }
    if (e.has_curvature() && e.status[i] != EstimateStatus::kOk) {
      e.k1[i] = e.k2[i] = kNaN;
      e.dir1[i] = glm::vec3(kNaN);
      e.shape[i].fill(kNaN);
    }
  }
}

py::dict estimate(py::handle source, int k, const std::string& method, const std::string& orient,
                  std::optional<py::object> viewpoint, double radius, int orient_k, int threads) {
  NormalOptions options;
  if (method == "jet")
    options.method = NormalOptions::Method::kJet;
  else if (method == "pca")
    options.method = NormalOptions::Method::kPca;
  else
    throw py::value_error("method: '" + method + "', expected 'jet' or 'pca'");
  options.k = k;
  options.radius = radius;
  OrientOptions orient_options;
  orient_options.method = orient_method(orient);
  orient_options.k = orient_k;
  if (orient_options.method == OrientOptions::Method::kViewpoint) {
    if (!viewpoint) throw py::value_error("orient: 'viewpoint' needs the point (x, y, z)");
    orient_options.viewpoint = point_from(*viewpoint, "orient");
  }

  // The points: a Cloud's own (its sensors orient them) or an array's.
  PointCloud arrays_cloud;
  const PointCloud* cloud = &arrays_cloud;
  if (py::isinstance<Cloud>(source)) {
    cloud = &source.cast<const Cloud&>().cloud;
    if (cloud->empty()) throw py::value_error("points: the cloud has no points");
  } else {
    arrays_cloud.positions = points_from(source, "points");
  }
  if (orient_options.method == OrientOptions::Method::kSensor && !knows_sensors(*cloud))
    throw py::value_error(
        "orient: 'sensor', but the points have no sensor pose (a Cloud read from a file that "
        "records one has); give a viewpoint orient=(x, y, z) or orient='mst'");

  SurfaceEstimates e;
  OrientReport report;
  double estimate_s = 0.0, orient_s = 0.0;
  {
    py::gil_scoped_release release;
    const ThreadLimit limit(threads);
    Stopwatch clock;
    e = estimate_normals(*cloud, options);
    estimate_s = clock.lap();
    report = orient_normals(*cloud, e, orient_options);
    orient_s = clock.lap();
    mark_missing(e);
  }
  const auto n = py::ssize_t(e.size());
  double k_sum = 0.0;
  for (std::uint16_t ki : e.k_used) k_sum += ki;
  py::dict out;
  out["method"] = method;
  out["counts"] = e.status_counts();
  out["mean_k"] = n ? k_sum / double(n) : 0.0;
  out["depth_levels"] = e.depth_levels;
  out["refit"] = e.refit;
  out["orient"] = std::string(to_string(report.used));
  out["flipped"] = report.flipped;
  out["unoriented"] = report.unoriented;
  out["components"] = report.components;
  out["estimate_seconds"] = estimate_s;
  out["orient_seconds"] = orient_s;
  out["normal"] = give<float>(std::move(e.normal), {n, 3});
  out["variation"] = give<float>(std::move(e.variation), {n});
  out["status"] = give<std::uint8_t>(std::move(e.status), {n});
  out["k_used"] = give<std::uint16_t>(std::move(e.k_used), {n});
  const bool curved = !e.k1.empty();
  out["k1"] = curved ? py::object(give<float>(std::move(e.k1), {n})) : py::none();
  out["k2"] = curved ? py::object(give<float>(std::move(e.k2), {n})) : py::none();
  out["dir1"] = curved ? py::object(give<float>(std::move(e.dir1), {n, 3})) : py::none();
  out["shape"] = curved ? py::object(give<float>(std::move(e.shape), {n, 6})) : py::none();
  return out;
}

py::tuple knn(const KdTree& tree, py::handle queries, py::handle k_in) {
  const int k = int(whole_from(k_in, "k", 1, std::numeric_limits<int>::max()));
  if (tree.empty()) throw py::value_error("knn: the tree has no points");
  bool single = false;
  const std::vector<glm::dvec3> q = points_from(queries, "queries", true, true, &single);
  NeighbourTable table;
  {
    py::gil_scoped_release release;
    tree.knn_batch(q, k, table);
    for (float& d : table.dist2) d = std::sqrt(d);  // +inf in unused slots stays +inf
  }
  // A finite query fills its row (k <= size() neighbours exist) unless its squared distances
  // overflow the float distances (a query some 1e19 from the points): refused, not returned with
  // empty slots that would read as point 4294967295 at distance inf.
  for (std::size_t i = 0; i < table.rows(); ++i)
    if (table.count[i] < table.k)
      throw py::value_error("queries row " + std::to_string(i) +
                            ": too far from the tree's points for its float distances (found " +
                            std::to_string(table.count[i]) + " of " + std::to_string(table.k) +
                            " neighbours)");
  const auto rows = py::ssize_t(q.size()), cols = py::ssize_t(table.k);
  std::vector<py::ssize_t> shape =
      single ? std::vector<py::ssize_t>{cols} : std::vector<py::ssize_t>{rows, cols};
  return py::make_tuple(give<std::uint32_t>(std::move(table.index), shape),
                        give<float>(std::move(table.dist2), shape));
}

}  // namespace

void bind_cloud(py::module_& m) {
  py::class_<Sensor>(m, "Sensor",
                     "Where the sensor that captured a scan was, in the cloud's frame.")
      .def_property_readonly(
          "kind", [](const Sensor& s) { return std::string(to_string(s.kind)); },
          "'point' (a camera at origin), 'direction' (looking along -direction) or 'none'")
      .def_property_readonly("origin", [](const Sensor& s) { return vec3(s.origin); })
      .def_property_readonly(
          "orientation",
          [](const Sensor& s) {
            const double q[4] = {s.orientation.w, s.orientation.x, s.orientation.y,
                                 s.orientation.z};
            return py::array_t<double>(std::vector<py::ssize_t>{4}, q);
          },
          "sensor frame -> cloud frame as a quaternion (w, x, y, z)")
      .def_property_readonly("direction", [](const Sensor& s) { return vec3(s.direction); })
      .def("__repr__",
           [](const Sensor& s) { return "Sensor(kind='" + std::string(to_string(s.kind)) + "')"; });

  py::class_<Scan>(m, "Scan", "One input scan of a (possibly merged) cloud.")
      .def_readonly("source", &Scan::source)
      .def_readonly("sensor", &Scan::sensor)
      .def_readonly("point_count", &Scan::point_count)
      .def("__repr__", [](const Scan& s) {
        return "Scan('" + s.source + "', " + std::to_string(s.point_count) + " points)";
      });

  py::class_<Cloud, std::shared_ptr<Cloud>>(m, "Cloud")
      .def(py::init([](py::handle positions, py::handle normals) {
             return std::make_shared<Cloud>(make_cloud(positions, normals));
           }),
           py::arg("positions"), py::arg("normals") = py::none())
      .def("__len__", [](const Cloud& c) { return c.cloud.size(); })
      .def_property_readonly(
          "positions",
          [](py::object self) {
            const PointCloud& c = self.cast<const Cloud&>().cloud;
            return view<double>(c.positions.data(), {py::ssize_t(c.size()), 3}, self);
          })
      .def_property_readonly(
          "normals",
          [](py::object self) -> py::object {
            const PointCloud& c = self.cast<const Cloud&>().cloud;
            if (!c.has_normals()) return py::none();
            return view<float>(c.normals.data(), {py::ssize_t(c.size()), 3}, self);
          })
      .def_property_readonly("channels",
                             [](py::object self) {
                               const PointCloud& c = self.cast<const Cloud&>().cloud;
                               py::dict d;
                               for (const Channel& ch : c.channels)
                                 d[py::str(ch.name)] = view<double>(
                                     ch.values.data(), {py::ssize_t(ch.values.size())}, self);
                               return d;
                             })
      .def_property_readonly("channel_types",
                             [](const Cloud& c) {
                               py::dict d;
                               for (const Channel& ch : c.cloud.channels)
                                 d[py::str(ch.name)] = std::string(to_string(ch.type));
                               return d;
                             })
      .def_property_readonly("grid",
                             [](py::object self) -> py::object {
                               const Grid& g = self.cast<const Cloud&>().cloud.grid;
                               if (g.empty()) return py::none();
                               return view<std::int32_t>(
                                   g.cell_point.data(),
                                   {py::ssize_t(g.height), py::ssize_t(g.width)}, self);
                             })
      .def_property_readonly("scans", [](const Cloud& c) { return c.cloud.scans; })
      .def_property_readonly("sensors",
                             [](const Cloud& c) {
                               std::vector<Sensor> s;
                               for (const Scan& scan : c.cloud.scans) s.push_back(scan.sensor);
                               return s;
                             })
      .def_property_readonly("scan_of_point",
                             [](py::object self) -> py::object {
                               const PointCloud& c = self.cast<const Cloud&>().cloud;
                               if (c.scan_of_point.empty()) return py::none();
                               return view<std::uint16_t>(c.scan_of_point.data(),
                                                          {py::ssize_t(c.size())}, self);
                             })
      .def_property_readonly("nonfinite_dropped",
                             [](const Cloud& c) { return c.cloud.nonfinite_dropped; })
      .def_property_readonly(
          "position_type",
          [](const Cloud& c) { return std::string(to_string(c.cloud.position_type)); })
      .def_property_readonly("source", [](const Cloud& c) { return source_dict(c.source); })
      .def("bounds", [](const Cloud& c) -> py::object {
        const Bounds b = compute_bounds(c.cloud);
        if (!b.valid) return py::none();
        return py::make_tuple(vec3(b.min), vec3(b.max));
      });

  m.def(
      "read_cloud",
      [](const std::string& path, bool reject_nonfinite, std::vector<std::string> columns) {
        ReadOptions options;
        options.reject_nonfinite = reject_nonfinite;
        options.columns = std::move(columns);
        auto c = std::make_shared<Cloud>();
        {
          py::gil_scoped_release release;
          c->cloud = read_cloud(path, options, &c->source);
        }
        return c;
      },
      py::arg("path"), py::arg("reject_nonfinite") = false,
      py::arg("columns") = std::vector<std::string>{});

  m.def("estimate_normals", &estimate, py::arg("points"), py::arg("k"), py::arg("method"),
        py::arg("orient"), py::arg("viewpoint"), py::arg("radius"), py::arg("orient_k"),
        py::arg("threads"));

  py::class_<KdTree>(m, "KdTree")
      .def(py::init([](py::handle points, py::handle leaf_size_in) {
             const int leaf_size = int(whole_from(leaf_size_in, "leaf_size", 1, 1 << 20));
             // A Cloud (read_cloud) as estimate_normals takes it: its positions.
             std::vector<glm::dvec3> p = py::isinstance<Cloud>(points)
                                             ? points.cast<const Cloud&>().cloud.positions
                                             : points_from(points, "points");
             py::gil_scoped_release release;
             return std::make_unique<KdTree>(p, leaf_size);
           }),
           py::arg("points"), py::arg("leaf_size") = KdTree::kDefaultLeafSize)
      .def("__len__", &KdTree::size)
      .def_property_readonly("centre", [](const KdTree& t) { return vec3(t.centre()); })
      .def("knn", &knn, py::arg("queries"), py::arg("k"));
}

}  // namespace speclink::python
