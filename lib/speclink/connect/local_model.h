// The lm solver's model step (SolveOptions::model_step): the traced path with every vertex's
// surface replaced by its osculating quadric, solved without tracing the scene.
//
// Gauss-Newton linearizes the whole path at each trace. The hit records also hold each vertex's
// normal and shape operator, which give a model of the surfaces themselves:
//   surface i:  g_i.q + (q^T F_i q) / 2 = 0, q = x - p_i, g_i the hit primitive's geometric
//               normal; F_i the symmetric shape operator in g_i's plane plus kappa_i g_i g_i^T,
//               kappa_i its principal curvature of largest magnitude: the osculating quadric,
//               closed so that planes, spheres and cylinders are exact,
//   normal:     n_i(x) = normalize(n_i + S_i q + kappa_i (g_i.q) n_i)   (the shading normal and
//               its shape operator; exact on planes, spheres and cylinders),
// with the path's events kept (reflect, refract with the traced eta). The unknowns are the
// first vertex's tangent offset (a, b) on its quadric, so the first vertex needs no
// intersection (no square-root singularity at a silhouette); each later vertex is the ray's
// intersection with its quadric, in closed form. Solving this model by Gauss-Newton costs a few
// evaluations of a handful of vector operations, against one scene trace per Gauss-Newton step:
// on planes, spheres and cylinders (a glass layer on a mirror, a glass ball, a mirror ring) its
// solution is the connection and one trace confirms it; on other surfaces it is accurate to
// second order in the step, and the next trace corrects it.
//
// The model agrees with the tracer at (0, 0) in residual and Jacobian (the same linearization),
// which the tests check.
#pragma once

#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "speclink/connect/dual.h"
#include "speclink/connect/tracer.h"

namespace speclink {

class LocalModel {
 public:
  struct Evaluation {
    bool ok = false;  // false: a quadric missed, a side flipped or total internal reflection
    glm::dvec3 first_vertex{0.0};
    glm::dvec3 residual{0.0};                                  // s* - s on the last segment
    glm::dvec3 jacobian[2]{glm::dvec3(0.0), glm::dvec3(0.0)};  // dr/da, dr/db
    double loss = 0.0;                                         // |r|^2
  };
  struct Solution {
    glm::dvec3 first_vertex{0.0};  // where the trial ray should aim
    double loss = 0.0;             // the model's |r|^2 there
    int iterations = 0;
  };

  // The model of the first path.segment vertices of `path` (traced from x0 against target),
  // which must have a residual on a segment that leaves a vertex. False otherwise.
  bool build(const glm::dvec3& x0, const glm::dvec3& target, const TraceResult& path);

  // Tangent coordinates on the first vertex's quadric around a point of it: the point is
  // centre + u - h normal, u = a tangent[0] + b tangent[1], h from the quadric.
  struct Chart {
    glm::dvec3 centre{0.0}, normal{0.0};  // normal: the unit gradient N / |N| there
    double gradient_length = 1.0;         // |N|
    glm::dvec3 tangent[2]{glm::dvec3(0.0), glm::dvec3(0.0)};
  };

  // The model's path for the first vertex at tangent offset (a, b) in the chart at the traced
  // first vertex (tangent: an orthonormal basis of its tangent plane). Not ok before a build.
  Evaluation evaluate(double a, double b) const;
  const glm::dvec3& tangent(int i) const { return origin_.tangent[i]; }
  // The chart around a point of the first vertex's quadric (where solve re-centres), and the
  // model's path in it. V: glm::dvec3 (the residual only) or DualVec3 (with its Jacobian).
  Chart chart_at(const glm::dvec3& centre) const;
  template <typename V>
  Evaluation evaluate(const Chart& chart, double a, double b) const;
  // The first vertex's quadric at x: 0 on it (for tests).
  double implicit(const glm::dvec3& x) const;

  // Gauss-Newton on the model from (0, 0), trying each step at full, half and quarter length
  // until one decreases |r|, until |r| <= tolerance (true) or max_iterations steps or no
  // decrease (false: a minimum above the tolerance, or far from one). Re-centres the chart a
  // quarter of the radius of curvature out. `out` is the best point found either way (the
  // start when no step decreased |r|). False before a build.
  bool solve(double tolerance, int max_iterations, Solution& out) const;

 private:
  struct Vertex {
    glm::dvec3 p{0.0}, n{0.0}, g{0.0};  // point, shading and geometric normal
    glm::dmat3 shape{0.0};              // dn/dx
    // The quadric g.q + q^T F q / 2 = 0 (q = x - p): F = P (S + S^T) / 2 P + kappa g g^T,
    // P = I - g g^T, kappa the principal curvature of largest magnitude.
    glm::dmat3 form{0.0};
    double kappa = 0.0;
    double eta = 0.0;   // 0: reflection
    double side = 1.0;  // the traced ray arrived on n's side (+1) or the other (-1)
  };
  std::vector<Vertex> vertices_;
  glm::dvec3 x0_{0.0}, target_{0.0};
  double min_t_ = 0.0;
  Chart origin_;  // at the traced first vertex
};

}  // namespace speclink
