#include "speclink/scene/scene_file.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include "speclink/core/error.h"
#include "speclink/core/format.h"
#include "speclink/core/stopwatch.h"
#include "speclink/geometry/mesh.h"
#include "speclink/io/cloud_io.h"
#include "speclink/io/file_bytes.h"
#include "speclink/io/obj.h"
#include "speclink/io/ply.h"
#include "speclink/io/xyz.h"
#include "speclink/scene/cloud_object.h"
#include "speclink/scene/json_node.h"
#include "speclink/scene/normal_map_json.h"

namespace speclink {
namespace {

using scene_json::Json;
using scene_json::Node;
using scene_json::resolve;
using scene_json::show;
using scene_json::type_name;

// --- transforms

struct Affine {
  glm::dmat3 linear{1.0};
  glm::dvec3 offset{0.0};

  glm::dvec3 point(const glm::dvec3& p) const { return linear * p + offset; }
  Affine then(const Affine& next) const {  // next after this
    return {next.linear * linear, next.linear * offset + next.offset};
  }
  bool identity() const { return linear == glm::dmat3(1.0) && offset == glm::dvec3(0.0); }
};

glm::dmat3 rotation(glm::dvec3 axis, double degrees) {
  axis = glm::normalize(axis);
  const double a = degrees * (3.14159265358979323846 / 180.0);
  const double c = std::cos(a), s = std::sin(a), t = 1.0 - c;
  const double x = axis.x, y = axis.y, z = axis.z;
  // Rodrigues, column-major (glm): columns are the images of the basis vectors.
  return glm::dmat3(t * x * x + c, t * x * y + s * z, t * x * z - s * y,  //
                    t * x * y - s * z, t * y * y + c, t * y * z + s * x,  //
                    t * x * z + s * y, t * y * z - s * x, t * z * z + c);
}

Affine parse_transform(const Node& node) {
  node.object({"translate", "rotate", "scale", "matrix"});
  Affine m;
  if (const auto mat = node.get("matrix")) {
    std::vector<double> v;
    const Json& j = mat->json();
    if (j.is_array() && j.size() == 4 && j[0].is_array()) {
      for (std::size_t r = 0; r < 4; ++r) {
        const std::vector<double> row = (*mat)[r].numbers(4);
        v.insert(v.end(), row.begin(), row.end());
      }
    } else if (j.is_array() && j.size() == 16) {
      v = mat->numbers(16);
    } else {
      mat->fail("expected a 4x4 matrix (4 rows of 4 numbers, or 16 numbers row-major), got " +
                show(j));
    }
    if (v[12] != 0.0 || v[13] != 0.0 || v[14] != 0.0 || v[15] != 1.0)
      mat->fail("expected an affine matrix with last row [0, 0, 0, 1]");
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m.linear[c][r] = v[r * 4 + c];
      m.offset[r] = v[r * 4 + 3];
    }
  }
  if (const auto s = node.get("scale")) {
    glm::dvec3 k;
    if (s->json().is_number())
      k = glm::dvec3(s->number());
    else
      k = s->vec3();
    if (k.x == 0.0 || k.y == 0.0 || k.z == 0.0)
      s->fail("expected non-zero scale factors, got " + show(s->json()));
    Affine sm;
    sm.linear = glm::dmat3(k.x, 0, 0, 0, k.y, 0, 0, 0, k.z);
    m = m.then(sm);
  }
  if (const auto r = node.get("rotate")) {
    r->object({"axis", "degrees"});
    Affine rm;
    rm.linear = rotation((*r)["axis"].direction(), (*r)["degrees"].number());
    m = m.then(rm);
  }
  if (const auto t = node.get("translate")) {
    Affine tm;
    tm.offset = t->position();
    m = m.then(tm);
  }
  // Singular: |det| tiny relative to the product of the column lengths.
  const double det = glm::determinant(m.linear);
  const double scale =
      glm::length(m.linear[0]) * glm::length(m.linear[1]) * glm::length(m.linear[2]);
  if (!(std::abs(det) > 1e-12 * scale) || !std::isfinite(det))
    node.fail(strf("the transform is singular (determinant %g)", det));
  return m;
}

// --- materials

struct Materials {
  std::map<std::string, std::uint32_t> id;
};

void parse_materials(const Node& node, World& world, Materials& out) {
  if (!node.json().is_object()) node.fail("expected an object of named materials");
  for (const auto& item : node.json().items()) {
    const std::string& name = item.key();
    const Node m = node[name];
    if (name.empty()) m.fail("expected a non-empty material name");
    m.object({"type", "albedo", "ior"});
    Material mat;
    mat.name = name;
    mat.kind = m["type"].choice<Material::Kind>();
    mat.albedo = glm::dvec3(mat.kind == Material::Kind::kDiffuse ? 0.8 : 1.0);
    if (const auto a = m.get("albedo")) mat.albedo = a->colour(0.0, 1.0);
    if (const auto ior = m.get("ior")) {
      if (mat.kind != Material::Kind::kDielectric)
        ior->fail("'ior' applies only to dielectric materials");
      mat.ior = ior->positive();
      if (mat.ior > 10.0) ior->fail("expected an ior in (0, 10], got " + show(ior->json()));
    }
    out.id[name] = world.add_material(mat);
  }
}

// --- objects

// Composes an analytic shape's own map with the object's transform.
AnalyticShape transformed(const AnalyticShape& s, const Affine& t, const Node& node) {
  try {
    return AnalyticShape(s.kind(), t.linear * s.linear(), t.linear * s.offset() + t.offset);
  } catch (const std::invalid_argument& e) {
    node.fail(std::string("cannot build the shape: ") + e.what());
  }
}

AnalyticShape parse_analytic(const Node& o, const std::string& type) {
  auto attempt = [&](auto&& build) {
    try {
      return build();
    } catch (const std::invalid_argument& e) {
      o.fail(std::string("cannot build the ") + type + ": " + e.what());
    }
  };
  if (type == "sphere") {
    const glm::dvec3 c = o["center"].position();
    const double r = o["radius"].positive();
    return attempt([&] { return AnalyticShape::sphere(c, r); });
  }
  if (type == "quad" || type == "plane") {
    const bool by_corner = o.has("corner") || o.has("e1") || o.has("e2");
    const bool by_centre = o.has("center") || o.has("size");
    if (by_corner && by_centre) o.fail("give either corner, e1, e2 or center, size, not both");
    if (!by_corner && !by_centre) o.fail("missing key 'corner' (or 'center' and 'size')");
    glm::dvec3 corner, e1, e2;
    if (by_corner) {
      corner = o["corner"].position();
      e1 = o["e1"].direction();
      e2 = o["e2"].direction();
      if (!(glm::length(glm::cross(e1, e2)) > 1e-12 * glm::length(e1) * glm::length(e2)))
        o["e2"].fail("e1 and e2 are parallel: the quad has no area");
    } else {
      const glm::dvec3 c = o["center"].position();
      const Node size = o["size"];
      const std::vector<double> wh = size.numbers(2);
      if (!(wh[0] > 0.0 && wh[1] > 0.0))
        size.fail("expected two positive numbers [w, h], got " + show(size.json()));
      e1 = {wh[0], 0.0, 0.0};
      e2 = {0.0, wh[1], 0.0};
      corner = c - 0.5 * (e1 + e2);
    }
    return attempt([&] { return AnalyticShape::quad(corner, e1, e2); });
  }
  if (type == "disk") {
    const glm::dvec3 c = o["center"].position();
    const glm::dvec3 n = o["normal"].direction();
    const double r = o["radius"].positive();
    return attempt([&] { return AnalyticShape::disk(c, n, r); });
  }
  // cylinder
  const glm::dvec3 c = o["center"].position();
  const glm::dvec3 axis = o["axis"].direction();
  const double r = o["radius"].positive();
  const double hh = o["half_height"].positive();
  return attempt([&] { return AnalyticShape::cylinder(c, axis, r, hh); });
}

// Rethrows a reader's error at the object's "file" key, keeping the reader's message.
[[noreturn]] void reader_failed(const Node& file_node, const std::filesystem::path& path,
                                const std::exception& e) {
  file_node.fail("cannot read '" + path.string() + "': " + e.what());
}

void transform_normals(std::span<glm::vec3> normals, const glm::dmat3& normal_matrix) {
  for (glm::vec3& n : normals) {
    const glm::dvec3 m = normal_matrix * glm::dvec3(n);
    const double len = glm::length(m);
    n = len > 0.0 && std::isfinite(len) ? glm::vec3(m / len) : glm::vec3(0.0f);
  }
}

std::string build_mesh(const Node& o, const Affine& t, const std::filesystem::path& base,
                       World& world, std::uint32_t material, const std::string& name) {
  const Node file = o["file"];
  const std::filesystem::path path = resolve(file, base);
  const bool smooth = o.has("smooth") ? o["smooth"].boolean() : true;
  std::optional<scene_json::ParsedNormalMap> normal_map;
  if (const auto nm = o.get("normal_map")) normal_map = scene_json::parse_normal_map(*nm, base);
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext != ".obj" && ext != ".ply")
    file.fail("unknown mesh format '" + ext + "', expected .obj or .ply");
  TriangleMesh mesh;
  std::vector<std::uint32_t> source_position;  // OBJ: vertices split from one position
  std::string source;
  try {
    if (ext == ".obj") {
      ObjInfo info;
      ObjMesh obj = read_obj(path, &info);
      mesh.positions = std::move(obj.positions);
      mesh.triangles = std::move(obj.triangles);
      mesh.normals = std::move(obj.normals);
      mesh.texcoords = std::move(obj.texcoords);
      source_position = std::move(obj.source_position);
      source = strf("OBJ, %zu faces", info.faces);
      if (info.split_vertices) source += strf(", %zu vertices split", info.split_vertices);
      if (info.normals_ignored) source += ", normals on some corners only: ignored";
      if (info.texcoords_ignored) source += ", texture coordinates on some corners only: ignored";
    } else if (ext == ".ply") {
      std::vector<glm::uvec3> triangles;
      const PointCloud cloud = read_ply(path, {}, nullptr, &triangles);
      if (cloud.nonfinite_dropped)
        throw Error(strf("%zu non-finite vertices", cloud.nonfinite_dropped));
      if (triangles.empty()) throw Error("the PLY file has no faces");
      mesh = make_mesh(cloud, std::move(triangles));
      source = "PLY";
    }
  } catch (const std::exception& e) {
    reader_failed(file, path, e);
  }
  const bool had_normals = !mesh.normals.empty();
  // Transform: positions affinely, normals by the inverse transpose; a mirroring transform
  // reverses the winding so that winding and normals keep agreeing.
  const glm::dmat3 nm = glm::transpose(glm::inverse(t.linear));
  for (glm::dvec3& p : mesh.positions) p = t.point(p);
  for (glm::dvec3& n : mesh.normals) {
    const glm::dvec3 m = nm * n;
    const double len = glm::length(m);
    n = len > 0.0 ? m / len : glm::dvec3(0.0);
  }
  if (glm::determinant(t.linear) < 0.0)
    for (glm::uvec3& tri : mesh.triangles) std::swap(tri.y, tri.z);
  std::string normals;
  if (!smooth) {
    mesh.normals.clear();
    normals = "flat";
  } else if (had_normals) {
    normals = "normals from file";
  } else {
    compute_vertex_normals(mesh, source_position);
    normals = "normals computed (smooth)";
  }
  if (normal_map) {
    if (mesh.texcoords.empty())
      o["normal_map"].fail("'" + path.filename().string() +
                           "' has no texture coordinates (vt on every face corner), which a "
                           "normal map needs");
    try {
      set_normal_map(mesh, normal_map->map);
    } catch (const std::invalid_argument& e) {
      o["normal_map"].fail(e.what());
    }
    normals += ", " + normal_map->text;
  }
  const std::size_t tris = mesh.triangles.size(), verts = mesh.positions.size();
  try {
    world.add(std::move(mesh), material, name);
  } catch (const std::invalid_argument& e) {
    o.fail(std::string("cannot add the mesh: ") + e.what());
  }
  return strf("mesh, %zu triangles, %zu vertices (%s: %s), %s", tris, verts,
              path.filename().string().c_str(), source.c_str(), normals.c_str());
}

void transform_cloud(PointCloud& cloud, const Affine& t) {
  if (t.identity()) return;
  for (glm::dvec3& p : cloud.positions) p = t.point(p);
  const glm::dmat3 nm = glm::transpose(glm::inverse(t.linear));
  transform_normals(cloud.normals, nm);
  // Sensors: origins affinely; directions (surface -> sensor) by the linear part, which keeps
  // the sign of n . d for normals transformed by the inverse transpose; the orientation only
  // when the linear part is a rotation times a positive uniform scale.
  const double det = glm::determinant(t.linear);
  const double s = std::cbrt(det);
  const glm::dmat3 r = t.linear / s;
  const glm::dmat3 rtr = glm::transpose(r) * r;
  double off = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) off = std::max(off, std::abs(rtr[c][k] - (c == k ? 1.0 : 0.0)));
  const bool similarity = det > 0.0 && off < 1e-9;
  for (Scan& scan : cloud.scans) {
    scan.sensor.origin = t.point(scan.sensor.origin);
    const glm::dvec3 d = t.linear * scan.sensor.direction;
    if (glm::length(d) > 0.0) scan.sensor.direction = glm::normalize(d);
    if (similarity) scan.sensor.orientation = glm::quat_cast(r) * scan.sensor.orientation;
  }
}

std::string build_cloud(const Node& o, const Affine& t, const std::filesystem::path& base,
                        World& world, std::uint32_t material, const std::string& name) {
  const Node file = o["file"];
  const std::filesystem::path path = resolve(file, base);

  // Options first, so that a typo fails before a long read.
  ReadOptions read_options;
  if (const auto cols = o.get("columns")) {  // a text file's columns (io/xyz.h)
    cols->array();
    std::string list;
    for (std::size_t i = 0; i < cols->size(); ++i) list += (*cols)[i].string() + ",";
    try {
      read_options.columns = parse_column_names(list);
    } catch (const std::invalid_argument& e) {
      cols->fail(std::string("expected column names: ") + e.what());
    }
  }
  CloudObjectOptions options;
  std::string source = "auto";
  NormalOptions::Method method = NormalOptions::Method::kJet;
  std::optional<OrientOptions::Method> orient;
  std::optional<glm::dvec3> viewpoint;
  std::optional<Node> normals_node = o.get("normals");
  int k = 0;
  if (normals_node) {
    const Node& nn = *normals_node;
    nn.object({"source", "method", "k", "orient", "viewpoint"});
    if (const auto s = nn.get("source")) source = s->choice({"auto", "file", "estimate"});
    if (const auto m = nn.get("method")) {
      if (source == "file") m->fail("'method' applies only when normals are estimated");
      method = m->choice<NormalOptions::Method>();
    }
    if (const auto kk = nn.get("k")) {
      k = int(kk->integer(0, 65535));
      if (k > 0 && k < 3) kk->fail(strf("expected 0 (automatic) or at least 3, got %d", k));
    }
    if (const auto ori = nn.get("orient")) orient = ori->choice<OrientOptions::Method>();
    if (const auto vp = nn.get("viewpoint")) {
      if (orient != OrientOptions::Method::kViewpoint)
        vp->fail("'viewpoint' needs \"orient\": \"viewpoint\"");
      viewpoint = vp->vec3();
    }
    if (orient == OrientOptions::Method::kViewpoint && !viewpoint)
      nn.fail("missing key 'viewpoint' for orient viewpoint");
  }
  options.normals = source == "file"       ? CloudObjectOptions::Normals::kFromFile
                    : source == "estimate" ? CloudObjectOptions::Normals::kEstimate
                                           : CloudObjectOptions::Normals::kAuto;
  options.estimate.method = method;
  options.estimate.k = k;
  options.shape_k = k;
  if (orient) {
    OrientOptions oo;
    oo.method = *orient;
    if (viewpoint) oo.viewpoint = *viewpoint;
    options.orient = oo;
  }
  SplatOptions splat_options;
  if (const auto sp = o.get("splats")) {
    sp->object({"k", "radius_scale", "surface"});
    if (const auto sf = sp->get("surface")) {
      const std::string v = sf->string();
      if (v == "smooth") {
        splat_options.surface = SplatOptions::Surface::kSmooth;
      } else if (v == "disks") {
        splat_options.surface = SplatOptions::Surface::kDisks;
      } else {
        sf->fail("expected \"smooth\" or \"disks\", got " + show(sf->json()));
      }
    }
    if (const auto kk = sp->get("k")) splat_options.k = int(kk->integer(1, 256));
    if (const auto rs = sp->get("radius_scale")) {
      splat_options.radius_scale = rs->positive();
      if (splat_options.radius_scale > 100.0)
        rs->fail("expected a radius_scale in (0, 100], got " + show(rs->json()));
    }
  }
  options.splats = splat_options;

  // fill_holes: true, false, or {"depth": D, "gap": G} (cloud/hole_fill.h).
  if (const auto fh = o.get("fill_holes")) {
    if (fh->json().is_object()) {
      fh->object({"depth", "gap"});
      HoleFillOptions fo;
      if (const auto d = fh->get("depth")) {
        fo.depth = int(d->integer(0, 10));
        if (fo.depth >= 1 && fo.depth < 5)
          d->fail(strf("expected 0 (automatic) or a depth in 5..10, got %d", fo.depth));
      }
      if (const auto g = fh->get("gap")) fo.gap = g->in_range(0.5, 100.0, "a gap in [0.5, 100]");
      options.fill_holes = fo;
    } else if (fh->boolean()) {
      options.fill_holes = HoleFillOptions{};
    }
  }

  // crop: a box in scene coordinates (after the transform).
  std::optional<Node> crop_node = o.get("crop");
  glm::dvec3 crop_lo(0.0), crop_hi(0.0);
  if (crop_node) {
    crop_node->object({"min", "max"});
    crop_lo = (*crop_node)["min"].vec3();
    crop_hi = (*crop_node)["max"].vec3();
    for (int a = 0; a < 3; ++a)
      if (!(crop_lo[a] < crop_hi[a]))
        (*crop_node)["max"].fail(strf("expected max > min in every coordinate, got %g <= %g in %c",
                                      crop_hi[a], crop_lo[a], "xyz"[a]));
  }

  PointCloud cloud;
  SourceInfo read_info;
  try {
    cloud = read_cloud(path, read_options, &read_info);
  } catch (const std::exception& e) {
    reader_failed(file, path, e);
  }
  if (cloud.size() < 3)
    file.fail(strf("'%s' has %zu finite points, expected at least 3", path.string().c_str(),
                   cloud.size()));
  transform_cloud(cloud, t);
  const std::size_t read_points = cloud.size();
  if (crop_node) {
    crop(cloud, crop_lo, crop_hi);
    if (cloud.size() < 3)
      crop_node->fail(
          strf("keeps %zu of the %zu points of '%s' (in scene coordinates, after the "
               "transform), expected at least 3",
               cloud.size(), read_points, path.filename().string().c_str()));
  }
  if (source == "file" && !cloud.has_normals())
    (*normals_node)["source"].fail("'" + path.filename().string() + "' has no normals");
  if (orient == OrientOptions::Method::kSensor && !knows_sensors(cloud))
    (*normals_node)["orient"].fail("'" + path.filename().string() +
                                   "' has no sensor poses for every scan; use outward, mst or "
                                   "viewpoint");

  // kAuto tests PCL's default pose in the file's frame.
  const glm::dmat3 inv = glm::inverse(t.linear);
  options.file_from_cloud = glm::dmat4(inv);
  options.file_from_cloud[3] = glm::dvec4(-(inv * t.offset), 1.0);
  std::string text = strf("cloud, %zu points (%s", cloud.size(), path.filename().string().c_str());
  if (cloud.nonfinite_dropped) text += strf(", %zu non-finite dropped", cloud.nonfinite_dropped);
  if (crop_node) text += strf(", cropped from %zu", read_points);
  CloudObject object;
  try {
    object = build_cloud_object(std::move(cloud), options);
  } catch (const std::invalid_argument& e) {
    o.fail(e.what());
  }
  try {
    world.add(std::move(object.splats), material, name);
  } catch (const std::invalid_argument& e) {
    o.fail(std::string("cannot add the cloud: ") + e.what());
  }
  text += "), " + describe(object.report);
  for (const std::string& w : read_info.warnings) text += "; warning: " + w;
  if (read_info.warnings_dropped) text += strf("; %zu more warnings", read_info.warnings_dropped);
  return text;
}

void parse_objects(const Node& node, const std::filesystem::path& base, const Materials& materials,
                   World& world, std::vector<std::string>& log) {
  node.array();
  if (node.size() == 0) node.fail("expected at least one object");
  std::set<std::string> names;
  for (std::size_t i = 0; i < node.size(); ++i) {
    const Stopwatch clock;
    const Node o = node[i];
    if (!o.json().is_object()) o.fail("expected an object, got " + type_name(o.json()));
    const std::string type =
        o["type"].choice({"sphere", "quad", "plane", "disk", "cylinder", "mesh", "cloud"});
    static const std::map<std::string, std::vector<std::string_view>> kKeys = {
        {"sphere", {"name", "type", "material", "transform", "center", "radius"}},
        {"quad",
         {"name", "type", "material", "transform", "corner", "e1", "e2", "center", "size",
          "normal_map"}},
        {"plane",
         {"name", "type", "material", "transform", "corner", "e1", "e2", "center", "size",
          "normal_map"}},
        {"disk", {"name", "type", "material", "transform", "center", "normal", "radius"}},
        {"cylinder",
         {"name", "type", "material", "transform", "center", "axis", "radius", "half_height"}},
        {"mesh", {"name", "type", "material", "transform", "file", "smooth", "normal_map"}},
        {"cloud",
         {"name", "type", "material", "transform", "file", "columns", "normals", "splats", "crop",
          "fill_holes"}},
    };
    o.object(kKeys.at(type));
    std::string name = o.has("name") ? o["name"].string() : type + " " + std::to_string(i);
    if (name.empty()) o["name"].fail("expected a non-empty name");
    if (!names.insert(name).second) o["name"].fail("duplicate object name '" + name + "'");
    const Node mat = o["material"];
    const std::string mat_name = mat.string();
    const auto it = materials.id.find(mat_name);
    if (it == materials.id.end()) {
      std::string known;
      for (const auto& [n, id] : materials.id) known += (known.empty() ? "'" : ", '") + n + "'";
      mat.fail("unknown material '" + mat_name + "'" +
               (known.empty() ? std::string(", no materials defined") : ", expected " + known));
    }
    const std::uint32_t material = it->second;
    const Affine t = o.has("transform") ? parse_transform(o["transform"]) : Affine{};
    std::string summary;
    if (type == "mesh") {
      summary = build_mesh(o, t, base, world, material, name);
    } else if (type == "cloud") {
      summary = build_cloud(o, t, base, world, material, name);
    } else {
      AnalyticShape shape = transformed(parse_analytic(o, type), t, o);
      summary = type + " (analytic)";
      if (const auto nm = o.get("normal_map")) {
        const scene_json::ParsedNormalMap parsed = scene_json::parse_normal_map(*nm, base);
        shape = shape.with_normal_map(parsed.map);
        summary += ", " + parsed.text;
      }
      try {
        world.add(shape, material, name);
      } catch (const std::invalid_argument& e) {
        o.fail(std::string("cannot add the shape: ") + e.what());
      }
    }
    const Material& m = world.material(material);
    log.push_back(strf("object %zu '%s' (material '%s', %s): %s; %.3f s", i, name.c_str(),
                       m.name.c_str(), std::string(to_string(m.kind)).c_str(), summary.c_str(),
                       clock.seconds()));
  }
}

void parse_lights(const Node& node, World& world) {
  node.array();
  for (std::size_t i = 0; i < node.size(); ++i) {
    const Node l = node[i];
    if (!l.json().is_object()) l.fail("expected an object, got " + type_name(l.json()));
    const std::string type = l["type"].choice({"point", "sphere", "quad"});
    constexpr double kMaxEmission = 1e12;
    Light light;
    if (type == "point") {
      l.object({"type", "name", "position", "intensity"});
      light.kind = Light::Kind::kPoint;
      light.position = l["position"].position();
      if (l.has("intensity")) light.emission = l["intensity"].colour(0.0, kMaxEmission);
    } else if (type == "sphere") {
      l.object({"type", "name", "center", "radius", "radiance"});
      light.kind = Light::Kind::kSphere;
      light.position = l["center"].position();
      light.radius = l["radius"].positive();
      if (l.has("radiance")) light.emission = l["radiance"].colour(0.0, kMaxEmission);
    } else {
      l.object({"type", "name", "corner", "e1", "e2", "radiance"});
      light.kind = Light::Kind::kQuad;
      light.position = l["corner"].position();
      light.e1 = l["e1"].direction();
      light.e2 = l["e2"].direction();
      if (!(glm::length(glm::cross(light.e1, light.e2)) >
            1e-12 * glm::length(light.e1) * glm::length(light.e2)))
        l["e2"].fail("e1 and e2 are parallel: the light has no area");
      if (l.has("radiance")) light.emission = l["radiance"].colour(0.0, kMaxEmission);
    }
    light.name = l.has("name") ? l["name"].string() : type + " light " + std::to_string(i);
    world.add_light(light);
  }
}

EnvironmentSpec parse_environment(const Node& e, const std::filesystem::path& base,
                                  const std::string& file) {
  if (!e.json().is_object()) e.fail("expected an object, got " + type_name(e.json()));
  const std::string type = e["type"].choice({"constant", "gradient", "map"});
  constexpr double kMaxRadiance = 1e12;
  EnvironmentSpec spec;
  if (type == "constant") {
    e.object({"type", "radiance"});
    spec.kind = EnvironmentSpec::Kind::kConstant;
    spec.radiance = e["radiance"].colour(0.0, kMaxRadiance);
  } else if (type == "gradient") {
    e.object({"type", "zenith", "horizon", "ground"});
    spec.kind = EnvironmentSpec::Kind::kGradient;
    spec.zenith = e["zenith"].colour(0.0, kMaxRadiance);
    spec.horizon = e["horizon"].colour(0.0, kMaxRadiance);
    spec.ground = e.has("ground") ? e["ground"].colour(0.0, kMaxRadiance) : spec.horizon;
  } else {
    e.object({"type", "file", "scale", "rotate", "sampling"});
    spec.kind = EnvironmentSpec::Kind::kMap;
    const Node f = e["file"];
    spec.file = resolve(f, base);
    spec.file_key = f.path();
    spec.scene_file = file;
    if (e.has("scale"))
      spec.scale = e["scale"].in_range(1e-12, kMaxRadiance, "a scale in (0, 1e12]");
    if (e.has("rotate"))
      spec.rotate_deg = e["rotate"].in_range(-360.0, 360.0, "degrees in [-360, 360]");
    if (e.has("sampling"))
      spec.sampling = e["sampling"].choice({"importance", "uniform"}) == "uniform"
                          ? EnvironmentSpec::Sampling::kUniform
                          : EnvironmentSpec::Sampling::kImportance;
  }
  return spec;
}

void parse_camera(const Node& c, World& world) {
  c.object({"eye", "look_at", "up", "fov", "width", "height"});
  Camera cam;
  cam.up = {0.0, 0.0, 1.0};
  cam.eye = c["eye"].position();
  cam.look_at = c["look_at"].position();
  if (c.has("up")) cam.up = c["up"].direction();
  if (c.has("fov")) {
    cam.fov_deg = c["fov"].number();
    if (!(cam.fov_deg > 0.0 && cam.fov_deg < 180.0))
      c["fov"].fail("expected a vertical field of view in (0, 180) degrees, got " +
                    show(c["fov"].json()));
  }
  if (c.has("width")) cam.width = int(c["width"].integer(1, 16384));
  if (c.has("height")) cam.height = int(c["height"].integer(1, 16384));
  const glm::dvec3 view = cam.look_at - cam.eye;
  if (!(glm::length(view) > 0.0)) c.fail("eye and look_at coincide");
  if (!(glm::length(glm::cross(glm::normalize(view), glm::normalize(cam.up))) > 1e-9))
    c[c.has("up") ? "up" : "look_at"].fail("up is parallel to the view direction");
  world.set_camera(cam);
}

LoadedScene load(std::string_view text, const std::filesystem::path& base,
                 const std::string& file) {
  const Stopwatch clock;
  const Json doc = scene_json::parse_json(text, file);
  const Node root(doc, "", file);
  root.object({"description", "materials", "objects", "lights", "environment", "camera"});
  if (root.has("description")) root["description"].string();
  LoadedScene out;
  Materials materials;
  if (root.has("materials")) parse_materials(root["materials"], out.world, materials);
  parse_objects(root["objects"], base, materials, out.world, out.log);
  if (root.has("lights")) parse_lights(root["lights"], out.world);
  if (root.has("environment")) out.environment = parse_environment(root["environment"], base, file);
  if (root.has("camera")) parse_camera(root["camera"], out.world);
  out.world.commit();
  const World& w = out.world;
  const auto count = [](std::size_t n, const char* noun) {
    return strf("%zu %s%s", n, noun, n == 1 ? "" : "s");
  };
  const char* env = !out.environment                                            ? ""
                    : out.environment->kind == EnvironmentSpec::Kind::kConstant ? " + constant sky"
                    : out.environment->kind == EnvironmentSpec::Kind::kGradient ? " + gradient sky"
                                                                                : " + sky map";
  out.log.push_back(strf("scene: %s, %s, %s%s, %s, scale %.3g, loaded in %.3f s",
                         count(w.object_count(), "object").c_str(),
                         count(w.materials().size(), "material").c_str(),
                         count(w.lights().size(), "light").c_str(), env,
                         w.camera() ? "camera" : "no camera", w.scale(), clock.seconds()));
  return out;
}

}  // namespace

LoadedScene load_scene(const std::filesystem::path& path) {
  const FileBytes bytes(path);
  return load(bytes.view(), path.parent_path(), path.string());
}

LoadedScene load_scene_string(std::string_view json, const std::filesystem::path& base_dir,
                              std::string_view name) {
  return load(json, base_dir, std::string(name));
}

}  // namespace speclink
