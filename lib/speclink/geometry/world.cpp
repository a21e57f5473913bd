#include "speclink/geometry/world.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

#include <glm/geometric.hpp>

#include "speclink/core/finite.h"
#include "speclink/geometry/tessellate.h"

namespace speclink {
namespace {

Aabb merge(const Aabb& a, const Aabb& b) {
  return {glm::min(a.min, b.min), glm::max(a.max, b.max)};
}

}  // namespace

double Light::extent() const {
  switch (kind) {
    case Kind::kPoint:
      return 0.0;
    case Kind::kSphere:
      return radius;
    case Kind::kQuad:
      return std::max(glm::length(e1), glm::length(e2));
  }
  return 0.0;
}

std::uint32_t World::add_material(Material material) {
  if (!finite(material.albedo))
    throw std::invalid_argument("material '" + material.name + "': albedo is not finite");
  if (material.kind == Material::Kind::kDielectric &&
      !(std::isfinite(material.ior) && material.ior > 0.0))
    throw std::invalid_argument("material '" + material.name + "': ior must be finite and > 0");
  materials_.push_back(std::move(material));
  return std::uint32_t(materials_.size() - 1);
}

namespace {
// Objects, lights and cameras within kMaxCoordinate (hit_record.h).
void check_range(const Aabb& box, const std::string& what) {
  if (!within_coordinate_range(box.min) || !within_coordinate_range(box.max))
    throw std::invalid_argument(what + " reaches beyond " + kCoordinateRangeText);
}
void check_range(const glm::dvec3& p, const std::string& what) {
  if (!within_coordinate_range(p))
    throw std::invalid_argument(what + " is beyond " + kCoordinateRangeText);
}
}  // namespace

Camera with_image_size(Camera camera, int width, int height) {
  constexpr long kMaxSide = 16384;
  const double aspect = double(camera.width) / double(camera.height);
  const auto follow = [&](double side, const char* which, const char* given, int value) {
    const long v = std::max(1L, std::lround(side));
    if (v > kMaxSide)
      throw std::invalid_argument(std::string("the ") + which + " that keeps the camera's " +
                                  std::to_string(camera.width) + " x " +
                                  std::to_string(camera.height) + " aspect ratio at " + given +
                                  " " + std::to_string(value) + " would be " + std::to_string(v) +
                                  ", more than 16384; give both");
    return int(v);
  };
  if (width > 0 && height <= 0) height = follow(width / aspect, "height", "width", width);
  if (height > 0 && width <= 0) width = follow(height * aspect, "width", "height", height);
  if (width > 0) camera.width = width;
  if (height > 0) camera.height = height;
  return camera;
}

void World::add_light(Light light) {
  const std::string what = "light '" + light.name + "'";
  // Every point the light can be sampled at: the sphere's box, the quad's corners.
  check_range(light.position - glm::dvec3(light.radius), what);
  check_range(light.position + glm::dvec3(light.radius), what);
  for (const glm::dvec3& corner :
       {light.position + light.e1, light.position + light.e2, light.position + light.e1 + light.e2})
    check_range(corner, what);
  lights_.push_back(std::move(light));
}

void World::set_camera(const Camera& camera) {
  check_range(camera.eye, "the camera's eye");
  check_range(camera.look_at, "the camera's look_at");
  camera_ = camera;
}

std::uint32_t World::finish_add(std::uint32_t id, WorldObject object, Sampler sampler) {
  bounds_ = objects_.empty() ? object.bounds : merge(bounds_, object.bounds);
  objects_.push_back(std::move(object));
  samplers_.push_back(std::move(sampler));
  return id;
}

std::uint32_t World::add(AnalyticShape shape, std::uint32_t material_id, std::string name) {
  if (material_id >= materials_.size())
    throw std::invalid_argument("object '" + name + "': material id out of range");
  WorldObject object{std::move(name),
                     WorldObject::Backend::kAnalytic,
                     material_id,
                     shape.bounds(),
                     1,
                     shape.normal_map() != nullptr};
  check_range(object.bounds, "object '" + object.name + "'");
  Sampler sampler;
  sampler.shape = shape;
  const std::uint32_t id = scene_.add(std::move(shape), material_id);
  return finish_add(id, std::move(object), std::move(sampler));
}

std::uint32_t World::add(TriangleMesh mesh, std::uint32_t material_id, std::string name) {
  if (material_id >= materials_.size())
    throw std::invalid_argument("object '" + name + "': material id out of range");
  mesh.check();
  if (mesh.triangles.empty()) throw std::invalid_argument("mesh '" + name + "' has no triangles");
  Aabb box{glm::dvec3(std::numeric_limits<double>::infinity()),
           glm::dvec3(-std::numeric_limits<double>::infinity())};
  for (const auto& p : mesh.positions) box = merge(box, {p, p});
  check_range(box, "mesh '" + name + "'");
  Sampler sampler;
  sampler.points = mesh.positions;
  sampler.triangles = mesh.triangles;
  sampler.area_cdf.reserve(mesh.triangles.size());
  double total = 0.0;
  for (const glm::uvec3& tri : mesh.triangles) {
    const glm::dvec3 a = mesh.positions[tri.x], b = mesh.positions[tri.y],
                     c = mesh.positions[tri.z];
    total += 0.5 * glm::length(glm::cross(b - a, c - a));
    sampler.area_cdf.push_back(total);
  }
  if (!(total > 0.0)) throw std::invalid_argument("mesh '" + name + "' has zero area");
  for (double& a : sampler.area_cdf) a /= total;
  WorldObject object{std::move(name),       WorldObject::Backend::kMesh, material_id, box,
                     mesh.triangles.size(), mesh.normal_map != nullptr};
  const std::uint32_t id = scene_.add(std::move(mesh), material_id);
  return finish_add(id, std::move(object), std::move(sampler));
}

std::uint32_t World::add(SplatCloud splats, std::uint32_t material_id, std::string name) {
  if (material_id >= materials_.size())
    throw std::invalid_argument("object '" + name + "': material id out of range");
  if (splats.empty()) throw std::invalid_argument("cloud '" + name + "' has no splats");
  Aabb box{glm::dvec3(std::numeric_limits<double>::infinity()),
           glm::dvec3(-std::numeric_limits<double>::infinity())};
  Sampler sampler;
  sampler.points.reserve(splats.size());
  for (std::size_t i = 0; i < splats.size(); ++i) {
    const auto& s = splats.splat(i);
    box = merge(box, {s.centre - glm::dvec3(s.radius), s.centre + glm::dvec3(s.radius)});
    sampler.points.push_back(s.centre);
  }
  check_range(box, "cloud '" + name + "'");
  WorldObject object{std::move(name), WorldObject::Backend::kCloud, material_id, box,
                     splats.size()};
  const std::uint32_t id = scene_.add(std::move(splats), material_id);
  return finish_add(id, std::move(object), std::move(sampler));
}

void World::commit() { scene_.commit(); }

double World::scale() const {
  if (objects_.empty()) return 1.0;
  const double d = glm::length(bounds_.max - bounds_.min);
  return d > 0.0 && std::isfinite(d) ? d : 1.0;
}

ObjectGeometry World::geometry(std::uint32_t id) const {
  const Sampler& s = samplers_.at(id);
  return {s.shape ? &*s.shape : nullptr, s.points, s.triangles};
}

glm::dvec3 World::sample_point(std::uint32_t id, double u1, double u2, double u3) const {
  const Sampler& s = samplers_.at(id);
  if (s.shape) return point_on(*s.shape, u1, u2);
  if (!s.triangles.empty()) {
    const auto it = std::lower_bound(s.area_cdf.begin(), s.area_cdf.end(), u1);
    const std::size_t tri = std::min<std::size_t>(it - s.area_cdf.begin(), s.triangles.size() - 1);
    double a = u2, b = u3;
    if (a + b > 1.0) a = 1.0 - a, b = 1.0 - b;
    const glm::uvec3 t = s.triangles[tri];
    return (1.0 - a - b) * s.points[t.x] + a * s.points[t.y] + b * s.points[t.z];
  }
  const std::size_t i =
      std::min<std::size_t>(std::size_t(u1 * double(s.points.size())), s.points.size() - 1);
  return s.points[i];
}

}  // namespace speclink
