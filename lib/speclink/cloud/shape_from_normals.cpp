#include "speclink/cloud/shape_from_normals.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/cloud/local_fit.h"
#include "speclink/core/parallel.h"

namespace speclink {
namespace {

bool usable(const glm::vec3& n) {
  return std::isfinite(n.x) && std::isfinite(n.y) && std::isfinite(n.z) &&
         (n.x != 0.0f || n.y != 0.0f || n.z != 0.0f);
}

// A right-handed tangent frame (t1, t2, n) for unit n.
void tangent_frame(const glm::dvec3& n, glm::dvec3& t1, glm::dvec3& t2) {
  const glm::dvec3 a = std::abs(n.x) < 0.6   ? glm::dvec3(1, 0, 0)
                       : std::abs(n.y) < 0.6 ? glm::dvec3(0, 1, 0)
                                             : glm::dvec3(0, 0, 1);
  t1 = glm::normalize(a - n * glm::dot(a, n));
  t2 = glm::cross(n, t1);
}

}  // namespace

SurfaceEstimates shape_from_normals(const PointCloud& cloud, std::span<const glm::vec3> normals,
                                    const ShapeFromNormalsOptions& options, const KdTree* tree) {
  const std::size_t n = cloud.size();
  if (normals.size() != n)
    throw std::invalid_argument("shape_from_normals: " + std::to_string(normals.size()) +
                                " normals for " + std::to_string(n) + " points");
  if (options.k < 3 || options.k > 65535)
    throw std::invalid_argument("shape_from_normals: k must be in 3..65535, got " +
                                std::to_string(options.k));
  KdTree own;
  if (!tree) {
    own = KdTree(cloud.positions);
    tree = &own;
  }
  if (tree->size() != n) throw std::invalid_argument("shape_from_normals: tree size mismatch");

  SurfaceEstimates out;
  out.method = NormalOptions::Method::kJet;
  out.normal.assign(n, glm::vec3(0.0f));
  out.variation.assign(n, 0.0f);
  out.k1.assign(n, 0.0f);
  out.k2.assign(n, 0.0f);
  out.dir1.assign(n, glm::vec3(0.0f));
  out.shape.assign(n, {});
  out.status.assign(n, EstimateStatus::kTooFewNeighbours);
  out.k_used.assign(n, 0);
  if (n == 0) return out;

  NeighbourTable knn;
  tree->knn_self(options.k - 1, SelfMatch::kExclude, knn);
  const auto& pos = cloud.positions;

  parallel_for(n, 1024, [&](std::size_t begin, std::size_t end) {
    std::vector<glm::dvec3> offsets;
    for (std::size_t i = begin; i < end; ++i) {
      if (!usable(normals[i])) continue;
      const glm::dvec3 ni = glm::normalize(glm::dvec3(normals[i]));
      out.normal[i] = glm::vec3(ni);
      out.status[i] = EstimateStatus::kIllConditionedFit;
      glm::dvec3 t1, t2;
      tangent_frame(ni, t1, t2);

      const auto neighbours = knn.indices(i);
      offsets.assign(1, glm::dvec3(0.0));
      double h2 = 0.0;
      for (std::uint32_t j : neighbours) {
        const glm::dvec3 d = pos[j] - pos[i];
        offsets.push_back(d);
        h2 = std::max(h2, glm::dot(d, d));
      }
      out.variation[i] = static_cast<float>(fit_pca(offsets).variation);
      if (!(h2 > 0.0)) continue;
      const double h = std::sqrt(h2);

      // Normal equations of v = S2 u over x = (a, b, c), S2 = [[a, b], [b, c]], with the
      // tangent offsets u scaled by 1 / h so that the conditioning test is scale-free.
      SymMat3 m;
      glm::dvec3 rhs(0.0);
      std::uint16_t used = 1;
      for (std::size_t e = 0; e < neighbours.size(); ++e) {
        const std::uint32_t j = neighbours[e];
        if (!usable(normals[j])) continue;
        glm::dvec3 nj = glm::normalize(glm::dvec3(normals[j]));
        if (glm::dot(nj, ni) < 0.0) nj = -nj;
        const glm::dvec3 dp = offsets[e + 1] / h, dn = nj - ni;
        const double u1 = glm::dot(dp, t1), u2 = glm::dot(dp, t2);
        const double v1 = glm::dot(dn, t1), v2 = glm::dot(dn, t2);
        // Rows (u1, u2, 0) -> v1 and (0, u1, u2) -> v2.
        m.xx += u1 * u1;
        m.xy += u1 * u2;
        m.yy += u2 * u2 + u1 * u1;
        m.yz += u1 * u2;
        m.zz += u2 * u2;
        rhs += glm::dvec3(u1 * v1, u2 * v1 + u1 * v2, u2 * v2);
        ++used;
      }
      out.k_used[i] = used;
      if (used < 3) continue;
      const SymEigen3 eig = sym_eigen3(m);
      const double top = eig.values[2];
      if (!(top > 0.0) || !(eig.values[0] > options.min_conditioning * top)) continue;
      glm::dvec3 x(0.0);
      for (int c = 0; c < 3; ++c) {
        const glm::dvec3 vc = eig.vectors[c];
        x += vc * (glm::dot(vc, rhs) / eig.values[c]);
      }
      x /= h;  // back to world units
      if (!(std::isfinite(x.x) && std::isfinite(x.y) && std::isfinite(x.z))) continue;
      // S = a t1 t1^T + b (t1 t2^T + t2 t1^T) + c t2 t2^T.
      SymMat3 s;
      auto add = [&s](double w, const glm::dvec3& p, const glm::dvec3& q) {  // w (pq^T + qp^T) / 2
        s.xx += w * p.x * q.x;
        s.xy += 0.5 * w * (p.x * q.y + q.x * p.y);
        s.xz += 0.5 * w * (p.x * q.z + q.x * p.z);
        s.yy += w * p.y * q.y;
        s.yz += 0.5 * w * (p.y * q.z + q.y * p.z);
        s.zz += w * p.z * q.z;
      };
      add(x.x, t1, t1);
      add(2.0 * x.y, t1, t2);
      add(x.z, t2, t2);
      double k1 = 0.0, k2 = 0.0;
      glm::dvec3 d1, d2;
      principal_curvatures(ni, s, k1, k2, d1, d2);
      out.k1[i] = static_cast<float>(k1);
      out.k2[i] = static_cast<float>(k2);
      out.dir1[i] = glm::vec3(d1);
      out.shape[i] = {float(s.xx), float(s.xy), float(s.xz), float(s.yy), float(s.yz), float(s.zz)};
      out.status[i] = EstimateStatus::kOk;
    }
  });
  return out;
}

}  // namespace speclink
