#include "speclink/geometry/mesh.h"

#include <array>
#include <cmath>
#include <stdexcept>
#include <unordered_map>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "speclink/geometry/normal_map.h"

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
  if (!texcoords.empty() && texcoords.size() != positions.size())
    throw std::invalid_argument("TriangleMesh: texcoords must be empty or one per vertex");
  for (const glm::dvec2& t : texcoords)
    if (!std::isfinite(t.x) || !std::isfinite(t.y))
      throw std::invalid_argument("TriangleMesh: non-finite texture coordinate");
  if (normal_map && (texcoords.empty() || tangents.size() != positions.size()))
    throw std::invalid_argument(
        "TriangleMesh: a normal map needs texture coordinates and tangents (set_normal_map)");
}

void set_normal_map(TriangleMesh& mesh, std::shared_ptr<const NormalMap> map) {
  mesh.tangents.clear();
  mesh.normal_map = nullptr;
  if (!map) return;
  if (mesh.texcoords.size() != mesh.positions.size())
    throw std::invalid_argument("TriangleMesh: a normal map needs texture coordinates");
  mesh.tangents.assign(mesh.positions.size(), glm::dvec3(0.0));
  for (const glm::uvec3& t : mesh.triangles) {
    if (t.x >= mesh.positions.size() || t.y >= mesh.positions.size() ||
        t.z >= mesh.positions.size())
      throw std::invalid_argument("TriangleMesh: vertex index out of range");
    const glm::dvec3 e1 = mesh.positions[t.y] - mesh.positions[t.x];
    const glm::dvec3 e2 = mesh.positions[t.z] - mesh.positions[t.x];
    const glm::dvec2 d1 = mesh.texcoords[t.y] - mesh.texcoords[t.x];
    const glm::dvec2 d2 = mesh.texcoords[t.z] - mesh.texcoords[t.x];
    // dp/ds = (e1 dt2 - e2 dt1) / det, weighted by the texture area |det|.
    const double det = d1.x * d2.y - d2.x * d1.y;
    const glm::dvec3 weighted = (e1 * d2.y - e2 * d1.y) * (det < 0.0 ? -1.0 : 1.0);
    if (det == 0.0) continue;
    for (unsigned v : {t.x, t.y, t.z}) mesh.tangents[v] += weighted;
  }
  mesh.normal_map = std::move(map);
}

TriangleMesh make_mesh(const PointCloud& cloud, std::vector<glm::uvec3> triangles) {
  TriangleMesh mesh;
  mesh.positions = cloud.positions;
  mesh.triangles = std::move(triangles);
  mesh.normals.assign(cloud.normals.begin(), cloud.normals.end());
  return mesh;
}

void compute_vertex_normals(TriangleMesh& mesh, std::span<const std::uint32_t> groups) {
  if (!groups.empty() && groups.size() != mesh.positions.size())
    throw std::invalid_argument("compute_vertex_normals: groups must be empty or one per vertex");
  // Sums per group (the vertex itself without groups), then each vertex takes its group's.
  std::vector<std::uint32_t> group(mesh.positions.size());
  std::size_t count = 0;
  if (groups.empty()) {
    for (std::size_t v = 0; v < group.size(); ++v) group[v] = std::uint32_t(v);
    count = group.size();
  } else {
    std::unordered_map<std::uint32_t, std::uint32_t> dense;
    for (std::size_t v = 0; v < group.size(); ++v)
      group[v] = dense.try_emplace(groups[v], std::uint32_t(dense.size())).first->second;
    count = dense.size();
  }
  std::vector<glm::dvec3> sum(count, glm::dvec3(0.0));
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::dvec3 p0 = mesh.positions[t.x];
    const glm::dvec3 m = glm::cross(mesh.positions[t.y] - p0, mesh.positions[t.z] - p0);
    for (unsigned v : {t.x, t.y, t.z}) sum[group[v]] += m;
  }
  mesh.normals.resize(mesh.positions.size());
  for (std::size_t v = 0; v < group.size(); ++v) {
    const glm::dvec3 n = sum[group[v]];
    const double len = glm::length(n);
    mesh.normals[v] = len > 0.0 ? n / len : glm::dvec3(0.0);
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

namespace {

// The normal map on triangle `tri` at (u, v), over the base normal (value, d/du, d/dv) whose
// side ng already faces; gu, gv: the barycentric gradients.
void map_triangle(const TriangleMesh& mesh, const glm::uvec3& tri, double u, double v,
                  const glm::dvec3& gu, const glm::dvec3& gv, std::array<glm::dvec3, 3> base,
                  HitRecord& hit) {
  const double w = 1.0 - u - v;
  const glm::dvec3 t0 = mesh.tangents[tri.x], t1 = mesh.tangents[tri.y], t2 = mesh.tangents[tri.z];
  const glm::dvec2 s0 = mesh.texcoords[tri.x], s1 = mesh.texcoords[tri.y],
                   s2 = mesh.texcoords[tri.z];
  TangentFrame frame;
  for (int k = 0; k < 3; ++k) frame.normal[k] = base[std::size_t(k)];
  frame.tangent[0] = w * t0 + u * t1 + v * t2;
  frame.tangent[1] = t1 - t0;
  frame.tangent[2] = t2 - t0;
  frame.st[0] = w * s0 + u * s1 + v * s2;
  frame.st[1] = s1 - s0;
  frame.st[2] = s2 - s0;
  // +t's side: cross(dp/ds, dp/dt) = m / det (m the winding normal), against the base normal.
  const glm::dvec3 m = glm::cross(mesh.positions[tri.y] - mesh.positions[tri.x],
                                  mesh.positions[tri.z] - mesh.positions[tri.x]);
  const double det = frame.st[1].x * frame.st[2].y - frame.st[2].x * frame.st[1].y;
  frame.handedness = det * glm::dot(m, base[0]) < 0.0 ? -1.0 : 1.0;
  glm::dvec3 n[3];
  if (!map_normal(*mesh.normal_map, frame, n)) return;
  hit.ns = n[0];
  hit.dn_dp = tangent_shape_operator(glm::outerProduct(n[1], gu) + glm::outerProduct(n[2], gv), 1.0,
                                     hit.ns, hit.ng);
}

}  // namespace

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
  const auto flat = [&] {
    hit.ns = hit.ng;
    if (mesh.normal_map)
      map_triangle(mesh, tri, u, v, glm::cross(e2, m) / m2, glm::cross(m, e1) / m2,
                   {hit.ng, glm::dvec3(0.0), glm::dvec3(0.0)}, hit);
  };
  if (mesh.normals.empty()) {
    flat();
    return;
  }
  const glm::dvec3 n0 = mesh.normals[tri.x], n1 = mesh.normals[tri.y], n2 = mesh.normals[tri.z];
  const glm::dvec3 big_n = (1.0 - u - v) * n0 + u * n1 + v * n2;
  const double len = glm::length(big_n);
  if (!(len > 0.0)) {  // opposite vertex normals cancel: fall back to flat
    flat();
    return;
  }
  hit.ns = big_n / len;
  if (glm::dot(hit.ng, hit.ns) < 0.0) hit.ng = -hit.ng;
  // Barycentric gradients on the triangle's plane: grad u = (e2 x m) / |m|^2, grad v =
  // (m x e1) / |m|^2, so that grad u . e1 = 1, grad u . e2 = 0, ...
  const glm::dvec3 gu = glm::cross(e2, m) / m2, gv = glm::cross(m, e1) / m2;
  const glm::dmat3 jac = glm::outerProduct(n1 - n0, gu) + glm::outerProduct(n2 - n0, gv);
  hit.dn_dp = tangent_shape_operator(jac, len, hit.ns, hit.ng);
  if (mesh.normal_map) map_triangle(mesh, tri, u, v, gu, gv, {big_n, n1 - n0, n2 - n0}, hit);
}

}  // namespace speclink
