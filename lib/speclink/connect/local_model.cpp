#include "speclink/connect/local_model.h"
#include "speclink/connect/optics.h"
#include "speclink/core/finite.h"
#include "speclink/core/frame.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include <glm/geometric.hpp>

namespace speclink {
namespace {

template <typename V>
Scalar<V> quadratic_form(const V& a, const glm::dmat3& m, const V& b) {
  return dot(a, m * b);
}

}  // namespace

bool LocalModel::build(const glm::dvec3& x0, const glm::dvec3& target, const TraceResult& path) {
  vertices_.clear();
  if (!path.has_residual || path.segment < 1 || std::size_t(path.segment) > path.vertices.size() ||
      path.shapes.size() != path.vertices.size())
    return false;
  x0_ = x0;
  target_ = target;
  // Roots this close to a ray's origin are the vertex it leaves (relative to the first
  // segment, so that any scene scale behaves alike).
  min_t_ = 1e-9 * glm::length(path.vertices.front().p - x0);
  glm::dvec3 from = x0;
  for (int i = 0; i < path.segment; ++i) {
    const PathVertex& pv = path.vertices[std::size_t(i)];
    const VertexShape& shape = path.shapes[std::size_t(i)];
    Vertex v;
    v.p = pv.p;
    v.n = pv.n;
    v.g = shape.ng;
    v.shape = shape.dn_dp;
    const glm::dmat3 tangential = glm::dmat3(1.0) - glm::outerProduct(v.g, v.g);
    const glm::dmat3 tangent_form =
        tangential * (0.5 * (shape.dn_dp + glm::transpose(shape.dn_dp))) * tangential;
    // The principal curvature of largest magnitude (of the 2x2 form in the tangent plane: its
    // third eigenvalue, along g, is 0) closes the quadric along g: a sphere's or a cylinder's
    // radius is then exact, not only its curvature at p.
    const double trace = tangent_form[0][0] + tangent_form[1][1] + tangent_form[2][2];
    double squares = 0.0;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) squares += tangent_form[r][k] * tangent_form[r][k];
    const double spread = std::sqrt(std::max(0.0, 0.5 * squares - 0.25 * trace * trace));
    v.kappa = 0.5 * trace + (trace >= 0.0 ? spread : -spread);
    v.form = tangent_form + v.kappa * glm::outerProduct(v.g, v.g);
    v.eta = shape.eta;
    v.side = glm::dot(pv.p - from, v.g) < 0.0 ? 1.0 : -1.0;
    vertices_.push_back(v);
    from = pv.p;
  }
  origin_ = Chart{vertices_.front().p, vertices_.front().g, 1.0, {}};
  orthonormal_basis(origin_.normal, origin_.tangent[0], origin_.tangent[1]);
  return true;
}

LocalModel::Evaluation LocalModel::evaluate(double a, double b) const {
  if (vertices_.empty()) return {};
  return evaluate<DualVec3>(origin_, a, b);
}

double LocalModel::implicit(const glm::dvec3& x) const {
  if (vertices_.empty()) return 0.0;
  const Vertex& first = vertices_.front();
  const glm::dvec3 q = x - first.p;
  return glm::dot(first.g, q) + 0.5 * glm::dot(q, first.form * q);
}

LocalModel::Chart LocalModel::chart_at(const glm::dvec3& centre) const {
  if (vertices_.empty()) return {};
  const Vertex& first = vertices_.front();
  Chart c;
  c.centre = centre;
  const glm::dvec3 gradient = first.g + first.form * (centre - first.p);
  c.gradient_length = glm::length(gradient);
  c.normal = gradient / c.gradient_length;
  orthonormal_basis(c.normal, c.tangent[0], c.tangent[1]);
  return c;
}

template <typename V>
LocalModel::Evaluation LocalModel::evaluate(const Chart& chart, double a, double b) const {
  using S = Scalar<V>;
  using std::sqrt;
  Evaluation e;
  if (vertices_.empty()) return e;
  // The first vertex on its quadric at tangent offset u from the chart's centre c, and the ray
  // from x0 to it. Its height h below the tangent plane there (unit normal m = N / |N|, N the
  // quadric's gradient at c) solves G(c + u - h m) = 0, G quadratic and G(c) = 0:
  //   (m^T F m / 2) h^2 - (|N| + u^T F m) h + u^T F u / 2 = 0,
  // the root that is u^T F u / (2 |N|) to second order.
  const Vertex& first = vertices_.front();
  V u(a * chart.tangent[0] + b * chart.tangent[1]);
  if constexpr (std::is_same_v<V, DualVec3>) u.d0 = chart.tangent[0], u.d1 = chart.tangent[1];
  const glm::dvec3 fm = first.form * chart.normal;
  const S bend = quadratic_form(u, first.form, u);
  const S lean = S(chart.gradient_length) + dot(u, V(fm));
  const S reach = lean * lean - S(glm::dot(chart.normal, fm)) * bend;
  if (!(value(reach) > 0.0) || !(value(lean) > 0.0)) return e;  // beyond the quadric's rim
  const S height = bend / (lean + sqrt(reach));
  V x = V(chart.centre) + u - height * chart.normal;
  e.first_vertex = value(x);
  V v = normalize(x - V(x0_));
  for (std::size_t i = 0; i < vertices_.size(); ++i) {
    const Vertex& m = vertices_[i];
    if (i > 0) {
      // The ray x + t v against g.q + q^T F q / 2 = 0, q = x + t v - p: a t^2 + b t + c = 0,
      // the root nearest to p (below).
      const V w = x - V(m.p);
      const S qa = S(0.5) * quadratic_form(v, m.form, v);
      const S qb = dot(V(m.g), v) + quadratic_form(w, m.form, v);
      const S qc = dot(V(m.g), w) + S(0.5) * quadratic_form(w, m.form, w);
      const S disc = qb * qb - S(4.0) * qa * qc;
      if (!(value(disc) >= 0.0)) return e;
      // Both roots (stably: q = -(b + sign(b) sqrt(disc)) / 2, t = q / a and c / q); the one
      // ahead of the ray nearest to the traced vertex p (a sphere's exit, not the entry point
      // the ray starts from).
      const S half = S(-0.5) * (qb + (value(qb) >= 0.0 ? sqrt(disc) : -sqrt(disc)));
      S t(-1.0);
      double nearest = std::numeric_limits<double>::infinity();
      for (const S& root : {qc / half, value(qa) != 0.0 ? half / qa : S(-1.0)}) {
        if (!(value(root) > min_t_) || !std::isfinite(value(root))) continue;
        const glm::dvec3 to_p = value(w) + value(root) * value(v);
        if (glm::dot(to_p, to_p) < nearest) nearest = glm::dot(to_p, to_p), t = root;
      }
      if (!(value(t) > 0.0)) return e;
      x = x + t * v;
    }
    const V q = x - V(m.p);
    const V normal = normalize(V(m.n) + m.shape * q + (S(m.kappa) * dot(V(m.g), q)) * m.n);
    const V nf = S(m.side) * normal;
    // The quadric's own normal, facing the ray, for the tracer's side checks.
    const glm::dvec3 gf = m.side * (m.g + m.form * (value(x) - m.p));
    const S c = -dot(v, nf);
    if (!(value(c) > 0.0) || !(glm::dot(value(v), gf) < 0.0))
      return e;  // arrives from the other side
    V next;
    if (m.eta == 0.0) {
      next = reflect(v, nf);
      if (!(glm::dot(value(next), gf) > 0.0)) return e;
    } else {
      const S k = refraction_k(c, m.eta);
      if (!(value(k) > 0.0)) return e;  // TIR where the path refracted
      next = refract(v, nf, c, k, m.eta);
      if (!(glm::dot(value(next), gf) < 0.0)) return e;
    }
    v = next;
  }
  // The closest point to s on the last segment (its far end is not modelled).
  const S t = dot(V(target_) - x, v);
  const V closest = value(t) > 0.0 ? x + t * v : x;
  const V r = closest - V(target_);
  if constexpr (std::is_same_v<V, DualVec3>) {
    if (!finite(r.d0) || !finite(r.d1)) return e;
    e.jacobian[0] = r.d0;
    e.jacobian[1] = r.d1;
  }
  if (!finite(value(r))) return e;
  e.ok = true;
  e.residual = value(r);
  e.loss = glm::dot(e.residual, e.residual);
  return e;
}

template LocalModel::Evaluation LocalModel::evaluate<DualVec3>(const Chart&, double, double) const;
template LocalModel::Evaluation LocalModel::evaluate<glm::dvec3>(const Chart&, double,
                                                                 double) const;

bool LocalModel::solve(double tolerance, int max_iterations, Solution& out) const {
  out = Solution{};
  if (vertices_.empty()) return false;
  double a = 0.0, b = 0.0;
  const double kappa2 = vertices_.front().kappa * vertices_.front().kappa;
  Chart chart = origin_;
  Evaluation e = evaluate<DualVec3>(chart, a, b);
  if (!e.ok) return false;
  out.first_vertex = e.first_vertex;
  out.loss = e.loss;
  const double tol2 = tolerance * tolerance;
  for (int it = 0; it < max_iterations && e.loss > tol2; ++it) {
    const glm::dvec3& j0 = e.jacobian[0];
    const glm::dvec3& j1 = e.jacobian[1];
    const double a00 = glm::dot(j0, j0), a01 = glm::dot(j0, j1), a11 = glm::dot(j1, j1);
    const double g0 = glm::dot(j0, e.residual), g1 = glm::dot(j1, e.residual);
    const double det = a00 * a11 - a01 * a01;
    if (!(det > 1e-24 * (a00 + a11) * (a00 + a11))) break;
    double d0 = -(a11 * g0 - a01 * g1) / det, d1 = -(a00 * g1 - a01 * g0) / det;
    bool decreased = false;
    for (int halving = 0; halving < 3 && !decreased; ++halving, d0 *= 0.5, d1 *= 0.5) {
      // Trials without derivatives; the accepted one with them (unless it ends the solve).
      const Evaluation trial = evaluate<glm::dvec3>(chart, a + d0, b + d1);
      if (trial.ok && trial.loss < e.loss) {
        const Evaluation full =
            trial.loss <= tol2 ? trial : evaluate<DualVec3>(chart, a + d0, b + d1);
        if (!full.ok) break;
        a += d0, b += d1;
        e = full;
        decreased = true;
      }
    }
    if (!decreased) break;
    out.first_vertex = e.first_vertex;
    out.loss = e.loss;
    out.iterations = it + 1;
    // Far from the chart's centre (a quarter of the radius of curvature), a new chart there:
    // the tangent offsets cover only the half of a sphere or cylinder around the centre.
    if (e.loss > tol2 && (a * a + b * b) * kappa2 > 1.0 / 16.0) {
      const Chart next = chart_at(e.first_vertex);
      const Evaluation there = evaluate<DualVec3>(next, 0.0, 0.0);
      if (!there.ok) break;
      chart = next;
      a = b = 0.0;
      e = there;
    }
  }
  return e.loss <= tol2;
}

}  // namespace speclink
