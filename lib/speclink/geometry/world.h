// A scene as the connection solver and the renderer see it: the Embree scene (geometry/scene.h)
// plus what the hit record's ids point to: per-object descriptions (name, backend, material,
// bounds, enough geometry to draw seed points), materials, lights and an optional camera.
// scene/scene_file.h builds one from JSON; tests and benchmarks build them in code.
//
// Object ids are the Scene's (HitRecord::object_id); material ids index `materials`.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/geometry/analytic.h"
#include "speclink/geometry/material.h"
#include "speclink/geometry/scene.h"

namespace speclink {

struct Light {
  enum class Kind : std::uint8_t { kPoint, kSphere, kQuad };
  Kind kind = Kind::kPoint;
  glm::dvec3 position{0.0};     // point: position; sphere: centre; quad: corner
  double radius = 0.0;          // sphere
  glm::dvec3 e1{0.0}, e2{0.0};  // quad: edges from the corner, emits on the cross(e1, e2) side
  // Point: radiant intensity (W/sr); sphere and quad: emitted radiance.
  glm::dvec3 emission{1.0};
  std::string name;

  // A characteristic size: the radius, the quad's longer edge, 0 for a point.
  double extent() const;
  // The position of a point light, the centre of a sphere or quad: what a connection to the
  // light as a whole aims at.
  glm::dvec3 centre() const { return kind == Kind::kQuad ? position + 0.5 * (e1 + e2) : position; }
};

struct Camera {
  glm::dvec3 eye{0.0, 0.0, 5.0};
  glm::dvec3 look_at{0.0};
  glm::dvec3 up{0.0, 1.0, 0.0};
  double fov_deg = 40.0;  // vertical
  int width = 512, height = 512;
};

// `camera` at another image size: width and height as given, or one of them 0 to follow the
// other at the camera's aspect ratio (the field of view is vertical: the same picture at
// another resolution), both 0 for the camera's own. Throws std::invalid_argument when the
// side that follows would be above 16384 (the renderers' limit on a side).
Camera with_image_size(Camera camera, int width, int height);

// What an object's seed points are drawn from, borrowed from the World (valid while it lives),
// for drawing the scene (speclink view): the analytic shape, or a mesh's vertices and triangles,
// or a cloud's splat centres (points without triangles).
struct ObjectGeometry {
  const AnalyticShape* shape = nullptr;
  std::span<const glm::dvec3> points;
  std::span<const glm::uvec3> triangles;
};

struct WorldObject {
  enum class Backend : std::uint8_t { kAnalytic, kMesh, kCloud };
  std::string name;
  Backend backend = Backend::kAnalytic;
  std::uint32_t material_id = 0;
  Aabb bounds;
  std::size_t primitive_count = 1;  // triangles, splats, 1 for an analytic shape
  bool normal_mapped = false;       // a shape or mesh with a normal map (geometry/normal_map.h)
  // Normals that vary below a pixel: a point cloud's (a raw scan's noise) or a normal map's.
  bool rough() const { return backend == Backend::kCloud || normal_mapped; }
};

class World {
 public:
  World() = default;

  // Materials: their index is the material id. Throws std::invalid_argument for a dielectric
  // with a non-finite or non-positive ior, or non-finite albedo.
  std::uint32_t add_material(Material material);
  // Objects: the returned id is the Scene's object id (0, 1, ...). Throws std::invalid_argument
  // for a material id out of range (and what Scene::add throws).
  std::uint32_t add(AnalyticShape shape, std::uint32_t material_id, std::string name = {});
  std::uint32_t add(TriangleMesh mesh, std::uint32_t material_id, std::string name = {});
  std::uint32_t add(SplatCloud splats, std::uint32_t material_id, std::string name = {});
  // Throw std::invalid_argument for a position beyond kMaxCoordinate (hit_record.h), as add
  // does for an object whose bounds reach beyond it.
  void add_light(Light light);
  void set_camera(const Camera& camera);

  // Builds the BVH; required before tracing and before bounds()/scale() are final.
  void commit();

  const Scene& scene() const { return scene_; }
  std::size_t object_count() const { return objects_.size(); }
  const WorldObject& object(std::uint32_t id) const { return objects_[id]; }
  const std::vector<Material>& materials() const { return materials_; }
  const Material& material(std::uint32_t id) const { return materials_[id]; }
  const Material& material_of(const HitRecord& hit) const { return materials_[hit.material_id]; }
  const std::vector<Light>& lights() const { return lights_; }
  const std::optional<Camera>& camera() const { return camera_; }

  // Union of the object bounds (lights and camera excluded).
  const Aabb& bounds() const { return bounds_; }
  // The scene's length scale: the diagonal of bounds() (1 for an empty world). Tolerances of
  // the solver are relative to it (docs/method.md section 1.4).
  double scale() const;

  // A point on object `id` from three uniform numbers in [0, 1): uniform over the local
  // parameter domain for analytic shapes, area-weighted over triangles for meshes, a random
  // splat centre for clouds. Used to seed connections (docs/method.md section 1.4).
  glm::dvec3 sample_point(std::uint32_t id, double u1, double u2, double u3) const;
  // Object `id`'s geometry (ObjectGeometry); throws std::out_of_range for an unknown id.
  ObjectGeometry geometry(std::uint32_t id) const;

 private:
  struct Sampler {
    std::optional<AnalyticShape> shape;
    std::vector<glm::dvec3> points;  // mesh vertices (with `triangles`) or splat centres
    std::vector<glm::uvec3> triangles;
    std::vector<double> area_cdf;  // meshes: running triangle area, normalized to 1
  };
  std::uint32_t finish_add(std::uint32_t id, WorldObject object, Sampler sampler);

  Scene scene_;
  std::vector<Material> materials_;
  std::vector<WorldObject> objects_;
  std::vector<Sampler> samplers_;
  std::vector<Light> lights_;
  std::optional<Camera> camera_;
  Aabb bounds_;
};

}  // namespace speclink
