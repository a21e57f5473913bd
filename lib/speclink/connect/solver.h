// Direction-space connection solvers (docs/method.md section 1.4): given x0, a target s and a seed
// direction, find v0 whose specular path passes through s.
//
// The unknowns are two angles of v0 in a frame re-centred on the current direction at every
// iteration (v0 on the frame's equator, so the angles are locally orthonormal and the poles are
// never near). Two solvers, same tracer and same stopping rule:
// - kGd: the thesis's adaptive gradient descent on L / length_scale^2 (the reference):
//   beta <- min(beta * beta_scale, beta_max), halved when L increases or the first hit changes
//   object; the step is always taken (as in the thesis), except onto paths with no residual.
// - kLm: Gauss-Newton on the 3-vector residual, delta = -(J^T J)^-1 J^T r, in a trust region
//   (Levenberg-Marquardt in Powell's dogleg form): steps accepted only when L decreases, the
//   radius (radians) grown or shrunk by how well the linear model predicted the decrease; it
//   also bounds jumps when the path changes surfaces. Before that step, the model step
//   (SolveOptions::model_step): the solution of the path's local quadric model
//   (connect/local_model.h), which the trust region does not bound, until it first mispredicts.
// Converged when |r| <= tolerance * length_scale (length_scale: the scene's size, or the
// target's extent when the caller gives one), never an absolute threshold.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include <glm/mat2x2.hpp>
#include <glm/vec3.hpp>

#include "speclink/connect/local_model.h"
#include "speclink/connect/tracer.h"
#include "speclink/core/enum_names.h"
#include "speclink/core/frame.h"

namespace speclink {

// The iterates of one solve, for showing how it converged (speclink view): per iterate (the
// seed's trace, then each accepted step's; SolveOptions::coarse_until's re-trace of an iterate on
// the surface replaces it) the traced polyline x0, the specular vertices up to
// the minimizing segment, and that segment's closest point to the target.
struct SolveRecord {
  std::vector<std::vector<glm::dvec3>> iterates;
};

enum class SolverKind : std::uint8_t { kGd, kLm };
template <>
struct EnumNames<SolverKind> {
  static constexpr std::array<EnumName<SolverKind>, 2> kValues{{
      {SolverKind::kLm, "lm"},
      {SolverKind::kGd, "gd"},
  }};
};

enum class SolveStatus : std::uint8_t {
  kConverged,
  kMaxIterations,            // still descending when the iteration budget ran out
  kLocalMinimum,             // no step decreases the loss (lm: damping exhausted)
  kLeftCaster,               // the path no longer reaches a specular surface (no residual)
  kTotalInternalReflection,  // the path needs TIR and the caller did not allow it
  // dr/dv0 has rank < 2 at the current direction, or the path scatters where the path tracer
  // would drop it (PathEnd::kDegenerate: the shading normal or the scattered direction on the
  // wrong side of the surface).
  kDegenerateJacobian,
  kInvalidInput,  // non-finite x0, target or seed, or a zero seed direction
};
template <>
struct EnumNames<SolveStatus> {
  static constexpr std::array<EnumName<SolveStatus>, 7> kValues{{
      {SolveStatus::kConverged, "converged"},
      {SolveStatus::kMaxIterations, "max_iterations"},
      {SolveStatus::kLocalMinimum, "local_minimum"},
      {SolveStatus::kLeftCaster, "left_caster"},
      {SolveStatus::kTotalInternalReflection, "total_internal_reflection"},
      {SolveStatus::kDegenerateJacobian, "degenerate_jacobian"},
      {SolveStatus::kInvalidInput, "invalid_input"},
  }};
};

struct SolveOptions {
  SolverKind solver = SolverKind::kLm;
  TraceOptions trace;
  double tolerance = 1e-7;    // relative to length_scale
  double length_scale = 0.0;  // <= 0: the world's scale()
  int max_iterations = 0;     // budget of evaluations (traces); 0: 40 for lm, 2000 for gd
  // Radians per iteration: gd's step cap and lm's largest trust radius (its model steps aside).
  double max_step = 0.5;
  // lm: take the step (d theta, d phi) as the motion u = (dx1/dp) d of the first vertex, carried
  // along the surface's osculating quadric x1 + u - (u^T S u / 2) n, and aim the trial ray at
  // that point. The step is the same to first order; near a silhouette, where x1 moves like the
  // square root of the direction, it removes the singularity that makes Gauss-Newton creep.
  bool surface_step = true;
  // lm: first solve the path's local model (connect/local_model.h: every vertex's surface
  // replaced by its osculating quadric, the events kept) without tracing, and aim the trial at
  // its solution, or at its best point if that predicts a quarter of the loss, wherever it lies
  // (the model is not linear; the trust region is Gauss-Newton's). Otherwise the Gauss-Newton
  // step above. Planes, spheres and cylinders are the model, so one trace confirms its solution;
  // elsewhere its error is second order in the step. After a model step that achieves less
  // than half its predicted decrease (or none), the solve goes on with Gauss-Newton steps only
  // (facets, raw scans).
  bool model_step = true;
  // lm: a step that lowers the loss by less than this fraction while the linear model also
  // predicts less than this fraction (MINPACK's ftol) ends the solve as kLocalMinimum: the
  // loss has stalled above the tolerance (no solution in this basin). Converging solves reduce
  // it by orders of magnitude per step. 0 disables.
  double stall = 1e-3;
  // lm: while |r| > coarse_until x length_scale, splat clouds with a smooth surface are traced on
  // their disks (TraceOptions::splat_disks: the disk hit and the blended normal, without the
  // smooth surface's Newton steps); below it, on their surface, re-evaluating the iterate once
  // at the switch. Convergence is only ever declared on the surface. 0 (default): always on the
  // surface. The renderer uses 0.1 (RenderOptions::solve): most of its solves start in a basin
  // without a solution and never get near enough to switch, so they skip the Newton steps; a
  // solve that converges pays one more trace (docs/benchmarks.md: the merged bunny's render
  // 1.3x faster with the same caustic paths; a smaller switch, 0.03, lost 3 % of them to the
  // disks' jumps, up to a sheet's thickness on misregistered scans).
  double coarse_until = 0.0;
  // gd (thesis eq. 54-55 with the erratum: min, not max)
  double beta_max = 1.0;  // for L / length_scale^2; the thesis's 0.1 was in its scenes' units
  double beta_scale = 1.0 + 1e-5;
  // When set, cleared and filled with the solve's iterates (nullptr: nothing is recorded).
  SolveRecord* record = nullptr;
};

struct Connection {
  SolveStatus status = SolveStatus::kInvalidInput;
  glm::dvec3 direction{0.0};         // unit v0 at the end
  std::vector<PathVertex> vertices;  // the specular vertices up to the minimizing segment
  glm::dvec3 closest{0.0};           // s* of the final iterate
  double residual = 0.0;             // |s* - s|
  double length_scale = 1.0;         // what the tolerance was relative to
  bool seed_on_caster = false;       // the seed's path had a specular vertex
  // Iterations as MINPACK counts them: steps taken (lm: accepted; a rejected trial shrinks the
  // trust region, or ends the model steps, inside the same iteration). evaluations: every trace
  // after the seed's (each gives r and J), which is what a solve costs.
  int iterations = 0;
  int evaluations = 0;
  int ray_casts = 0;
  // The 2x2 Jacobian of the point where the final segment crosses the plane through s
  // perpendicular to it, with respect to solid angle at x0 (orthonormal angles at v0), in
  // the basis (b1, b2) of that plane: the renderer's geometry term is 1 / |det| (section 6).
  glm::dmat2 jacobian_perp{0.0};
  double jacobian_det = 0.0;
  glm::dvec3 final_dir{0.0};  // unit direction of the segment through s

  bool converged() const { return status == SolveStatus::kConverged; }
};

// Scratch space reused across solves on one thread.
struct SolveWorkspace {
  TraceResult current, trial;
  LocalModel model;
};

// The dual direction at the centre of the frame around unit w: value w, Jacobian columns
// along -b2 (theta) and b1 (phi), orthonormal.
DualVec3 centred_direction(const glm::dvec3& w);
// The direction reached from w by the angle step (d_theta, d_phi) in that frame.
glm::dvec3 step_direction(const glm::dvec3& w, double d_theta, double d_phi);

Connection solve_connection(const SpecularTracer& tracer, const glm::dvec3& x0,
                            const glm::dvec3& target, const glm::dvec3& seed_direction,
                            const SolveOptions& options, SolveWorkspace& workspace);

}  // namespace speclink
