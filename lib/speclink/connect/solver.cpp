#include "speclink/connect/solver.h"
#include "speclink/core/finite.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <glm/geometric.hpp>

namespace speclink {
namespace {

// SolveOptions::model_step: Gauss-Newton steps on the local model per solver iteration; short
// of its solution, its best point is still the step if the model predicts it quarters the loss.
constexpr int kModelIterations = 20;
constexpr double kModelPartial = 0.25;

// The status a trace with no residual implies.
SolveStatus status_without_residual(const TraceResult& r) {
  switch (r.end) {
    case PathEnd::kTirNotAllowed:
      return SolveStatus::kTotalInternalReflection;
    case PathEnd::kDegenerate:
      return SolveStatus::kDegenerateJacobian;
    default:
      return SolveStatus::kLeftCaster;
  }
}

std::uint32_t first_object(const TraceResult& r) {
  if (!r.vertices.empty()) return r.vertices.front().object_id;
  return r.end_hit ? r.end_object : std::numeric_limits<std::uint32_t>::max();
}

struct Normal2 {
  double a00, a01, a11;  // J^T J
  double g0, g1;         // J^T r
};
Normal2 normal_equations(const TraceResult& r) {
  const glm::dvec3& j0 = r.jacobian[0];
  const glm::dvec3& j1 = r.jacobian[1];
  return {glm::dot(j0, j0), glm::dot(j0, j1), glm::dot(j1, j1), glm::dot(j0, r.residual),
          glm::dot(j1, r.residual)};
}

void finish(const TraceResult& r, const glm::dvec3& direction, Connection& c) {
  c.direction = direction;
  c.vertices.assign(r.vertices.begin(),
                    r.vertices.begin() + std::clamp<std::ptrdiff_t>(
                                             r.segment, 0, std::ptrdiff_t(r.vertices.size())));
  c.closest = r.closest;
  c.residual = r.has_residual ? std::sqrt(r.loss) : std::numeric_limits<double>::infinity();
  c.final_dir = r.segment_dir;
  if (r.has_residual) {
    glm::dvec3 b1, b2;
    orthonormal_basis(r.segment_dir, b1, b2);
    c.jacobian_perp = glm::dmat2(glm::dot(b1, r.jacobian[0]), glm::dot(b2, r.jacobian[0]),
                                 glm::dot(b1, r.jacobian[1]), glm::dot(b2, r.jacobian[1]));
    c.jacobian_det = c.jacobian_perp[0][0] * c.jacobian_perp[1][1] -
                     c.jacobian_perp[1][0] * c.jacobian_perp[0][1];
  }
}

// Appends r's polyline (x0, the vertices up to the minimizing segment, its closest point).
void record_iterate(const glm::dvec3& x0, const TraceResult& r, SolveRecord& record) {
  std::vector<glm::dvec3>& line = record.iterates.emplace_back();
  const std::size_t n =
      std::size_t(std::clamp<std::ptrdiff_t>(r.segment, 0, std::ptrdiff_t(r.vertices.size())));
  line.reserve(n + 2);
  line.push_back(x0);
  for (std::size_t i = 0; i < n; ++i) line.push_back(r.vertices[i].p);
  if (r.has_residual) line.push_back(r.closest);
}

}  // namespace

DualVec3 centred_direction(const glm::dvec3& w) {
  glm::dvec3 b1, b2;
  orthonormal_basis(w, b1, b2);
  // v(theta, phi) = w sin(theta) cos(phi) + b1 sin(theta) sin(phi) + b2 cos(theta) at
  // (pi/2, 0): dv/dtheta = -b2, dv/dphi = b1.
  return {w, -b2, b1};
}

glm::dvec3 step_direction(const glm::dvec3& w, double d_theta, double d_phi) {
  glm::dvec3 b1, b2;
  orthonormal_basis(w, b1, b2);
  const double st = std::cos(d_theta);   // sin(pi/2 + d_theta)
  const double ct = -std::sin(d_theta);  // cos(pi/2 + d_theta)
  return glm::normalize(w * (st * std::cos(d_phi)) + b1 * (st * std::sin(d_phi)) + b2 * ct);
}

Connection solve_connection(const SpecularTracer& tracer, const glm::dvec3& x0,
                            const glm::dvec3& target, const glm::dvec3& seed_direction,
                            const SolveOptions& options, SolveWorkspace& ws) {
  Connection c;
  if (options.record) options.record->iterates.clear();
  c.length_scale = options.length_scale > 0.0 ? options.length_scale : tracer.world().scale();
  const double len = glm::length(seed_direction);
  if (!finite(x0) || !finite(target) || !finite(seed_direction) || !(len > 0.0) ||
      !std::isfinite(len)) {
    c.status = SolveStatus::kInvalidInput;
    c.residual = std::numeric_limits<double>::infinity();
    return c;
  }
  const bool lm = options.solver == SolverKind::kLm;
  const int max_iterations = options.max_iterations > 0 ? options.max_iterations : (lm ? 40 : 2000);
  const double tol = options.tolerance * c.length_scale;
  const double tol2 = tol * tol;
  const double inv_scale2 = 1.0 / (c.length_scale * c.length_scale);

  TraceResult& cur = ws.current;
  TraceResult& trial = ws.trial;
  glm::dvec3 v = seed_direction / len;
  // Coarse iterations on the clouds' disks while far from the target (SolveOptions::coarse_until).
  TraceOptions trace = options.trace;
  bool coarse_phase = lm && options.coarse_until > 0.0 && !trace.splat_disks &&
                      tracer.world().scene().has_smooth_splats();
  if (coarse_phase) trace.splat_disks = true;
  const double coarse = options.coarse_until * c.length_scale, coarse2 = coarse * coarse;
  int switch_traces = 0;
  tracer.trace(x0, centred_direction(v), target, trace, cur);
  c.ray_casts += cur.ray_casts;
  c.seed_on_caster = !cur.vertices.empty();
  if (options.record) record_iterate(x0, cur, *options.record);
  if (!cur.has_residual) {
    c.status = status_without_residual(cur);
    finish(cur, v, c);
    return c;
  }

  double radius = options.max_step;  // lm trust region (radians)
  // After a model step that achieved less than half the decrease the model predicted (or none),
  // the solve goes on with Gauss-Newton steps alone.
  bool model_missed = false;
  double beta = options.beta_max;
  SolveStatus status = SolveStatus::kMaxIterations;
  int it = 0, accepted = 0;
  for (; it <= max_iterations; ++it) {
    if (coarse_phase && cur.loss <= coarse2) {
      coarse_phase = trace.splat_disks = false;  // near: the same iterate on the surface
      tracer.trace(x0, centred_direction(v), target, trace, cur);
      c.ray_casts += cur.ray_casts;
      ++switch_traces;
      if (options.record) {  // the same iterate, now on the surface
        options.record->iterates.pop_back();
        record_iterate(x0, cur, *options.record);
      }
      if (!cur.has_residual) {
        status = status_without_residual(cur);
        break;
      }
    }
    if (cur.loss <= tol2 && !coarse_phase) {
      status = SolveStatus::kConverged;
      break;
    }
    if (it == max_iterations) break;
    const Normal2 ne = normal_equations(cur);
    const double trace2 = 0.5 * (ne.a00 + ne.a11);
    if (!(trace2 > 0.0) || !std::isfinite(trace2)) {
      status = SolveStatus::kDegenerateJacobian;
      break;
    }
    // A stationary point with |r| > tol: r is (numerically) orthogonal to both columns of J,
    // the reachable surface's closest point to s (a fold of the caustic, typically).
    if (std::sqrt(ne.g0 * ne.g0 + ne.g1 * ne.g1) <=
        1e-9 * std::sqrt(2.0 * trace2) * std::sqrt(cur.loss)) {
      status = SolveStatus::kLocalMinimum;
      break;
    }
    double d0, d1;
    if (lm) {
      // Powell's dogleg in the trust region: the Gauss-Newton step if it fits, else the path
      // from the Cauchy point (the model's minimum along -g) towards it, cut at the radius.
      const double gg = ne.g0 * ne.g0 + ne.g1 * ne.g1;
      const double gag =
          ne.a00 * ne.g0 * ne.g0 + 2.0 * ne.a01 * ne.g0 * ne.g1 + ne.a11 * ne.g1 * ne.g1;
      const double sd = gag > 0.0 ? gg / gag : radius / std::sqrt(gg);
      const double c0 = -sd * ne.g0, c1 = -sd * ne.g1;  // Cauchy point
      const double det = ne.a00 * ne.a11 - ne.a01 * ne.a01;
      const bool has_gn = det > 1e-24 * trace2 * trace2;
      const double n0 = has_gn ? -(ne.a11 * ne.g0 - ne.a01 * ne.g1) / det : c0;
      const double n1 = has_gn ? -(ne.a00 * ne.g1 - ne.a01 * ne.g0) / det : c1;
      const double cauchy_len = std::sqrt(c0 * c0 + c1 * c1);
      if (std::sqrt(n0 * n0 + n1 * n1) <= radius) {
        d0 = n0, d1 = n1;
      } else if (cauchy_len >= radius || !has_gn) {
        d0 = c0 * radius / cauchy_len, d1 = c1 * radius / cauchy_len;
      } else {
        // |c + tau (n - c)| = radius, tau in (0, 1).
        const double e0 = n0 - c0, e1 = n1 - c1;
        const double qa = e0 * e0 + e1 * e1, qb = 2.0 * (c0 * e0 + c1 * e1),
                     qc = cauchy_len * cauchy_len - radius * radius;
        const double tau = (-qb + std::sqrt(std::max(0.0, qb * qb - 4.0 * qa * qc))) / (2.0 * qa);
        d0 = c0 + tau * e0, d1 = c1 + tau * e1;
      }
    } else {
      d0 = -beta * 2.0 * ne.g0 * inv_scale2;
      d1 = -beta * 2.0 * ne.g1 * inv_scale2;
      const double gd_len = std::sqrt(d0 * d0 + d1 * d1);
      if (gd_len > options.max_step) {
        d0 *= options.max_step / gd_len;
        d1 *= options.max_step / gd_len;
      }
    }
    const double step = std::sqrt(d0 * d0 + d1 * d1);
    glm::dvec3 v_trial(0.0);
    bool through_surface = false;
    // The local model's solution (or, short of one, a point where it predicts a quarter of the
    // loss), SolveOptions::model_step. Not bound by the trust region: the model is not linear.
    double model_loss = -1.0;
    if (lm && options.model_step && !model_missed && ws.model.build(x0, target, cur)) {
      LocalModel::Solution model;
      const bool solved = ws.model.solve(0.1 * tol, kModelIterations, model);
      const glm::dvec3 aim = model.first_vertex - x0;
      const double aim_len = glm::length(aim);
      if ((solved || model.loss <= kModelPartial * cur.loss) && aim_len > 0.0 &&
          std::isfinite(aim_len)) {
        v_trial = aim / aim_len;
        model_loss = model.loss;
        through_surface = true;
      }
      // (A model that declines is asked again at the next iterate, which the Gauss-Newton step
      // brings nearer: ending the model steps there cost the ball's p95 3 -> 9 iterations and
      // the focus variant 5 points of success.)
    }
    if (model_loss < 0.0 && lm && options.surface_step && !cur.vertices.empty()) {
      const glm::dvec3 u = cur.first_dp[0] * d0 + cur.first_dp[1] * d1;
      const glm::dvec3 x1 =
          cur.vertices.front().p + u -
          (0.5 * glm::dot(u, cur.shapes.front().dn_dp * u)) * cur.vertices.front().n;
      const glm::dvec3 aim = x1 - x0;
      const double aim_len = glm::length(aim);
      through_surface = aim_len > 0.0 && std::isfinite(aim_len);
      if (through_surface) v_trial = aim / aim_len;
    }
    if (!through_surface) v_trial = step_direction(v, d0, d1);
    tracer.trace(x0, centred_direction(v_trial), target, trace, trial);
    c.ray_casts += trial.ray_casts;

    if (lm) {
      if (trial.has_residual && trial.loss < cur.loss) {
        // Reduction predicted by the linear model |r + J d|^2, and the ratio achieved.
        // (For the model's step, the model's.)
        const double predicted = model_loss >= 0.0
                                     ? cur.loss - model_loss
                                     : -(2.0 * (ne.g0 * d0 + ne.g1 * d1) + ne.a00 * d0 * d0 +
                                         2.0 * ne.a01 * d0 * d1 + ne.a11 * d1 * d1);
        const double rho = (cur.loss - trial.loss) / predicted;
        const bool stalled = cur.loss - trial.loss <= options.stall * cur.loss &&
                             predicted <= options.stall * cur.loss;
        if (model_loss >= 0.0) {
          // The model predicted this trace poorly: the surfaces are not near quadrics here
          // (raw scans), and Gauss-Newton's steps cost no model solves. (A trace with other
          // objects or events than the model's is accepted like any step that lowers the loss;
          // the next model is that path's.)
          model_missed = rho < 0.5;
        } else {
          if (rho > 0.75 && step >= 0.99 * radius)
            radius = std::min(2.0 * radius, options.max_step);
          if (rho < 0.25) radius = 0.5 * step;
        }
        v = v_trial;
        std::swap(cur, trial);
        ++accepted;
        if (options.record) record_iterate(x0, cur, *options.record);
        // (On the disks, a stall below the switch is their hit points' jumps: go on.)
        if (stalled && cur.loss > tol2 && !(coarse_phase && cur.loss <= coarse2)) {
          status = SolveStatus::kLocalMinimum;
          ++it;
          break;
        }
      } else if (model_loss >= 0.0) {
        model_missed = true;  // (the trust region is Gauss-Newton's, not the model's)
      } else {
        radius = 0.25 * step;
        // No step inside the trust region can move r by 1 % of the tolerance: stuck on a kink
        // (the path leaving the caster's edge) or a stationary point.
        if (radius * std::sqrt(2.0 * trace2) < 0.01 * tol) {
          status = trial.has_residual ? SolveStatus::kLocalMinimum : status_without_residual(trial);
          ++it;
          break;
        }
      }
    } else {
      if (!trial.has_residual) {
        beta *= 0.5;
        if (beta < 1e-30) {
          status = status_without_residual(trial);
          ++it;
          break;
        }
        continue;
      }
      if (trial.loss > cur.loss) beta *= 0.5;
      if (first_object(trial) != first_object(cur)) beta *= 0.5;
      beta = std::min(beta * options.beta_scale, options.beta_max);
      v = v_trial;
      std::swap(cur, trial);
      ++accepted;
      if (options.record) record_iterate(x0, cur, *options.record);
    }
  }
  c.evaluations = std::min(it, max_iterations) + switch_traces;
  c.iterations = accepted;
  c.status = status;
  finish(cur, v, c);
  return c;
}

}  // namespace speclink
