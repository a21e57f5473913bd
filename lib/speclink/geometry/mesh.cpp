#include "speclink/geometry/mesh.h"

#include <cmath>
#include <stdexcept>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

namespace speclink {

void TriangleMesh::check() const {
  for (const glm::dvec3& p : positions)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw std::invalid_argument("TriangleMesh: non-finite vertex position");
  for (const glm::uvec3& t : triangles)
    if (t.x >= positions.size() || t.y >= positions.size() || t.z >= positions.size())
      throw std::invalid_argument("TriangleMesh: vertex index out of range");
  if (!normals.empty() && normals.size() != positions.size())
    throw std::invalid_argument("TriangleMesh: normals must be empty or one per vertex");
}

TriangleMesh make_mesh(const PointCloud& cloud, std::vector<glm::uvec3> triangles) {
  TriangleMesh mesh;
  mesh.positions = cloud.positions;
  mesh.triangles = std::move(triangles);
  mesh.normals.assign(cloud.normals.begin(), cloud.normals.end());
  return mesh;
}

void compute_vertex_normals(TriangleMesh& mesh) {
  mesh.normals.assign(mesh.positions.size(), glm::dvec3(0.0));
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 p0 = mesh.positions[t.x];
    const glm::dvec3 m = glm::cross(mesh.positions[t.y] - p0, mesh.positions[t.z] - p0);
    for (unsigned v : {t.x, t.y, t.z}) mesh.normals[v] += m;
  }
  for (glm::dvec3& n : mesh.normals) {
    const double len = glm::length(n);
    n = len > 0.0 ? n / len : glm::dvec3(0.0);
  }
}

TriangleHit intersect_triangle(const TriangleMesh& mesh, std::uint32_t prim, const Ray& ray) {
  const glm::uvec3 tri = mesh.triangles[prim];
  const glm::dvec3 p0 = mesh.positions[tri.x];
  const glm::dvec3 e1 = mesh.positions[tri.y] - p0, e2 = mesh.positions[tri.z] - p0;
  TriangleHit h;
  const glm::dvec3 pv = glm::cross(ray.dir, e2);
  const double det = glm::dot(e1, pv);
  if (det == 0.0) return h;
  const double inv = 1.0 / det;
  const glm::dvec3 s = ray.origin - p0;
  h.u = glm::dot(s, pv) * inv;
  const glm::dvec3 qv = glm::cross(s, e1);
  h.v = glm::dot(ray.dir, qv) * inv;
  h.t = glm::dot(e2, qv) * inv;
  h.inside = std::isfinite(h.t) && h.u >= 0.0 && h.v >= 0.0 && h.u + h.v <= 1.0;
  return h;
}

std::optional<HitRecord> intersect_brute_force(const TriangleMesh& mesh, const Ray& ray) {
  std::optional<HitRecord> best;
  double best_t = ray.tfar;
  for (std::uint32_t i = 0; i < mesh.triangles.size(); ++i) {
    const TriangleHit h = intersect_triangle(mesh, i, ray);
    if (!h.inside || !(h.t > ray.tnear && h.t < best_t)) continue;
    best_t = h.t;
    best.emplace();
    best->t = h.t;
    shade_triangle(mesh, i, h.u, h.v, *best);
    best->p = ray.origin + h.t * ray.dir;
  }
  return best;
}

void shade_triangle(const TriangleMesh& mesh, std::uint32_t prim, double u, double v,
                    HitRecord& hit) {
  const glm::uvec3 tri = mesh.triangles[prim];
  const glm::dvec3 p0 = mesh.positions[tri.x];
  const glm::dvec3 e1 = mesh.positions[tri.y] - p0, e2 = mesh.positions[tri.z] - p0;
  hit.prim_id = prim;
  hit.p = p0 + u * e1 + v * e2;
  const glm::dvec3 m = glm::cross(e1, e2);
  const double m2 = glm::dot(m, m);
  hit.dn_dp = glm::dmat3(0.0);
  if (!(m2 > 0.0)) {
    hit.ng = hit.ns = glm::dvec3(0.0);
    return;
  }
  hit.ng = m / std::sqrt(m2);
  if (mesh.normals.empty()) {
    hit.ns = hit.ng;
    return;
  }
  const glm::dvec3 n0 = mesh.normals[tri.x], n1 = mesh.normals[tri.y], n2 = mesh.normals[tri.z];
  const glm::dvec3 big_n = (1.0 - u - v) * n0 + u * n1 + v * n2;
  const double len = glm::length(big_n);
  if (!(len > 0.0)) {  // opposite vertex normals cancel: fall back to flat
    hit.ns = hit.ng;
    return;
  }
  hit.ns = big_n / len;
  if (glm::dot(hit.ng, hit.ns) < 0.0) hit.ng = -hit.ng;
  // Barycentric gradients on the triangle's plane: grad u = (e2 x m) / |m|^2, grad v =
  // (m x e1) / |m|^2, so that grad u . e1 = 1, grad u . e2 = 0, ...
  const glm::dvec3 gu = glm::cross(e2, m) / m2, gv = glm::cross(m, e1) / m2;
  const glm::dmat3 jac = glm::outerProduct(n1 - n0, gu) + glm::outerProduct(n2 - n0, gv);
  hit.dn_dp = tangent_shape_operator(jac, len, hit.ns, hit.ng);
}

}  // namespace speclink
