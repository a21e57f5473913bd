// `mpirun -n N speclink render ...`: one render over N processes (docs/rendering.md, "Rendering
// across machines"). Every process loads the scene and builds the guide and the plan itself (the
// same in each, render/render_job.h). Rank 0 hands the work units (render/work_units.h) to
// whichever process asks next, renders units itself between requests, puts the results together
// and writes the image, which is the one a single process renders, bit for bit.
#pragma once

#include <string_view>

#include "speclink/render/integrator.h"
#include "speclink/render/planner.h"

namespace speclink::cli {

class MpiRun {
 public:
  // Joins the MPI job when mpirun (or another MPI launcher: its environment says so) started this
  // process as one of several; otherwise this is the only process and MPI is not touched. Throws
  // Error when started as one of several by a build without MPI. A process of rank > 0 prints
  // nothing on stdout.
  MpiRun();
  ~MpiRun();  // MPI_Finalize, unless an exception is on its way out (mpirun then ends the job)
  MpiRun(const MpiRun&) = delete;
  MpiRun& operator=(const MpiRun&) = delete;

  int size() const { return size_; }
  int rank() const { return rank_; }
  bool root() const { return rank_ == 0; }

  // speclink::render over the processes: on rank 0 the image, stats and plan as render()'s (the
  // stats summed over the processes); on the others an empty image. One process: render().
  Image render(const World& world, const Camera& camera, const RenderOptions& options,
               RenderStats* stats, const RenderProgress& progress, RenderPlan* plan) const;

  // What --help says about it: whether this build has MPI.
  static std::string_view build_support();

 private:
  int size_ = 1, rank_ = 0;
  bool initialized_ = false;
  int exceptions_ = 0;  // std::uncaught_exceptions() at construction
};

}  // namespace speclink::cli
