#include "render_mpi.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <initializer_list>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "cli.h"
#include "speclink/core/error.h"
#include "speclink/core/parallel.h"
#include "speclink/render/render_job.h"
#include "speclink/render/work_units.h"

#if SPECLINK_HAVE_MPI
#include <mpi.h>
#endif

namespace speclink::cli {
namespace {

// The first of a launcher's environment variables (Open MPI, MPICH and Intel MPI's hydra,
// MVAPICH) that holds a whole number in [0, 2^24); `none` when none does.
int launcher_value(std::initializer_list<const char*> names, int none) {
  for (const char* name : names) {
    const char* v = std::getenv(name);
    if (!v || !*v) continue;
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    if (*end == '\0' && n >= 0 && n < (1L << 24)) return int(n);
  }
  return none;
}

// The number of processes the launcher started; 1 when none did.
int launched_processes() {
  return std::max(1,
                  launcher_value({"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "MV2_COMM_WORLD_SIZE"}, 1));
}

}  // namespace

int launcher_rank() {
  return launcher_value({"OMPI_COMM_WORLD_RANK", "PMI_RANK", "MV2_COMM_WORLD_RANK"}, 0);
}

std::string_view MpiRun::build_support() {
#if SPECLINK_HAVE_MPI
  return "this build has MPI";
#else
  return "this build has no MPI: see SPECLINK_MPI";
#endif
}

#if !SPECLINK_HAVE_MPI

MpiRun::MpiRun() {
  const int n = launched_processes();
  if (n > 1)
    throw Error("started as one of " + std::to_string(n) +
                " processes (mpirun), but this build of speclink has no MPI: each would render "
                "the whole image and write the same files. Rebuild with MPI (package "
                "mpi-default-dev, cmake -DSPECLINK_MPI=ON) or run one process");
}

MpiRun::~MpiRun() = default;

Image MpiRun::render(const World& world, const Camera& camera, const RenderOptions& options,
                     RenderStats* stats, const RenderProgress& progress, RenderPlan* plan) const {
  return speclink::render(world, camera, options, stats, progress, plan);
}

#else

namespace {

// Messages: a worker says it is ready, rank 0 sends a unit (or kDone), the worker sends the
// unit's result, and after kDone its stats.
enum Tag : int { kTagReady = 1, kTagUnit, kTagResult, kTagStats };
constexpr std::uint32_t kDone = 0xffffffffu;  // in WorkUnit::begin of a unit message

// A unit on the wire: kind, begin, end.
struct UnitMessage {
  std::uint32_t kind, begin, end;
};
static_assert(std::is_trivially_copyable_v<LightSplat> &&
              std::is_trivially_copyable_v<RenderStats>);

UnitMessage to_message(const WorkUnit& u) { return {std::uint32_t(u.kind), u.begin, u.end}; }
WorkUnit from_message(const UnitMessage& m) {
  return {m.kind == std::uint32_t(WorkUnit::Kind::kLight) ? WorkUnit::Kind::kLight
                                                          : WorkUnit::Kind::kRows,
          m.begin, m.end};
}

// A unit's result: the unit, then its splats (light) or its rows' means (rows), as bytes.
struct Result {
  WorkUnit unit;
  std::vector<LightSplat> splats;
  std::vector<glm::dvec3> means;
};

Result run_unit(const RenderJob& job, const WorkUnit& unit, RenderStats& stats) {
  Result r{unit, {}, {}};
  if (unit.kind == WorkUnit::Kind::kLight) {
    job.trace_light(unit.begin, unit.end,
                    [&](std::size_t, std::vector<LightSplat>&& splats, const RenderStats& s) {
                      r.splats.insert(r.splats.end(), splats.begin(), splats.end());
                      stats.add(s);
                    });
  } else {
    const std::size_t width = std::size_t(job.camera().width);
    r.means.resize(std::size_t(unit.end - unit.begin) * width);
    job.render_rows(int(unit.begin), int(unit.end), stats,
                    [&](int y, std::span<const glm::dvec3> means) {
                      std::memcpy(&r.means[std::size_t(y - int(unit.begin)) * width], means.data(),
                                  width * sizeof(glm::dvec3));
                    });
  }
  return r;
}

std::vector<char> pack(const Result& r) {
  const UnitMessage m = to_message(r.unit);
  const std::size_t payload = r.unit.kind == WorkUnit::Kind::kLight
                                  ? r.splats.size() * sizeof(LightSplat)
                                  : r.means.size() * sizeof(glm::dvec3);
  std::vector<char> bytes(sizeof m + payload);
  std::memcpy(bytes.data(), &m, sizeof m);
  if (payload > 0)
    std::memcpy(bytes.data() + sizeof m,
                r.unit.kind == WorkUnit::Kind::kLight ? static_cast<const void*>(r.splats.data())
                                                      : static_cast<const void*>(r.means.data()),
                payload);
  return bytes;
}

Result unpack(const std::vector<char>& bytes) {
  UnitMessage m{};
  if (bytes.size() < sizeof m) throw Error("mpi: a result message too short");
  std::memcpy(&m, bytes.data(), sizeof m);
  Result r{from_message(m), {}, {}};
  const std::size_t payload = bytes.size() - sizeof m;
  const std::size_t item =
      r.unit.kind == WorkUnit::Kind::kLight ? sizeof(LightSplat) : sizeof(glm::dvec3);
  if (payload % item != 0) throw Error("mpi: a result message of a broken size");
  if (r.unit.kind == WorkUnit::Kind::kLight) {
    r.splats.resize(payload / item);
    if (payload > 0) std::memcpy(r.splats.data(), bytes.data() + sizeof m, payload);
  } else {
    r.means.resize(payload / item);
    if (payload > 0) std::memcpy(r.means.data(), bytes.data() + sizeof m, payload);
  }
  return r;
}

void check(int code, const char* what) {
  if (code != MPI_SUCCESS) throw Error(std::string("mpi: ") + what + " failed");
}

// Whether rank 0 renders units itself between requests (default) or only hands them out
// (SPECLINK_MPI_ROOT=coordinate).
bool root_renders() {
  const char* v = std::getenv("SPECLINK_MPI_ROOT");
  if (!v || !*v || std::string_view(v) == "render") return true;
  if (std::string_view(v) == "coordinate") return false;
  throw Error(std::string("SPECLINK_MPI_ROOT: '") + v + "' is not render or coordinate");
}

// Rank 0's MPI thread polls for messages, sleeping between polls from kMinIdle after a message,
// twice as long each time, up to kMaxIdle: a unit's answer waits at most that (units take tens
// of milliseconds or more), and waiting costs next to no CPU in wake-ups.
constexpr std::chrono::microseconds kMinIdle{50}, kMaxIdle{2000};

// Rank 0: hands out the units, renders some itself on a thread of its own, and puts the results
// together. Only this (the main) thread calls MPI.
Image coordinate(const RenderJob& job, int size, RenderStats& total,
                 const RenderProgress& progress) {
  const auto start = std::chrono::steady_clock::now();
  const Camera& cam = job.camera();
  const bool renders = root_renders();
  const int workers = size - 1 + (renders ? 1 : 0);
  const std::vector<WorkUnit> units =
      work_units(job.light_blocks(), cam.width, cam.height, workers, max_threads());
  FrameAssembler frame(cam.width, cam.height, job.light_blocks());
  std::mutex mutex;  // guards next, frame, total, progress and the counts below
  std::size_t next = 0, root_units = 0;
  bool rows_started = false;
  double light_seconds = -1.0;
  const auto take = [&]() -> const WorkUnit* {
    const std::lock_guard<std::mutex> lock(mutex);
    return next < units.size() ? &units[next++] : nullptr;
  };
  const auto merge = [&](Result&& r) {
    const std::lock_guard<std::mutex> lock(mutex);
    const std::size_t n = r.unit.end - r.unit.begin;
    if (r.unit.kind == WorkUnit::Kind::kLight) {
      frame.add_light(r.unit, std::move(r.splats));
      if (frame.light_done() && light_seconds < 0.0)
        light_seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    } else {
      frame.add_rows(r.unit, r.means);
      rows_started = true;
    }
    // The progress bar follows light tracing until the first rows arrive, then the rows.
    if (progress && (r.unit.kind == WorkUnit::Kind::kRows || !rows_started))
      for (std::size_t i = 0; i < n; ++i)
        progress(
            r.unit.kind == WorkUnit::Kind::kLight ? RenderPhase::kLightPaths : RenderPhase::kRows,
            r.unit.kind == WorkUnit::Kind::kLight ? job.light_blocks() : std::size_t(cam.height));
  };
  std::exception_ptr failed;  // the local thread's, read after it ends
  std::atomic<bool> local_failed{false};
  std::thread local;
  if (renders)
    local = std::thread([&] {
      try {
        RenderStats mine;
        while (const WorkUnit* u = take()) {
          merge(run_unit(job, *u, mine));
          const std::lock_guard<std::mutex> lock(mutex);
          ++root_units;
        }
        const std::lock_guard<std::mutex> lock(mutex);
        total.add(mine);
      } catch (...) {
        failed = std::current_exception();
        local_failed = true;
      }
    });
  int remaining = size - 1;  // workers whose stats have not arrived
  std::chrono::microseconds idle = kMinIdle;
  std::vector<char> bytes;
  try {
    while (remaining > 0) {
      int flag = 0;
      MPI_Status st;
      check(MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
      if (!flag) {
        if (local_failed) break;
        std::this_thread::sleep_for(idle);
        idle = std::min(2 * idle, kMaxIdle);
        continue;
      }
      idle = kMinIdle;
      int count = 0;
      check(MPI_Get_count(&st, MPI_BYTE, &count), "MPI_Get_count");
      bytes.resize(std::size_t(count));
      check(MPI_Recv(bytes.data(), count, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE),
            "MPI_Recv");
      if (st.MPI_TAG == kTagStats) {
        RenderStats s;
        if (bytes.size() != sizeof s) throw Error("mpi: a stats message of a broken size");
        std::memcpy(&s, bytes.data(), sizeof s);
        const std::lock_guard<std::mutex> lock(mutex);
        total.add(s);
        --remaining;
        continue;
      }
      if (st.MPI_TAG == kTagResult) merge(unpack(bytes));
      const WorkUnit* u = take();
      const UnitMessage m = u ? to_message(*u) : UnitMessage{0, kDone, kDone};
      check(MPI_Send(&m, sizeof m, MPI_BYTE, st.MPI_SOURCE, kTagUnit, MPI_COMM_WORLD), "MPI_Send");
    }
  } catch (...) {
    if (local.joinable()) local.join();
    throw;
  }
  if (local.joinable()) local.join();
  if (failed) std::rethrow_exception(failed);
  total.light_seconds = light_seconds < 0.0 ? 0.0 : light_seconds;
  std::printf("  %d processes (mpirun): %zu work units, %zu rendered by rank 0%s\n", size,
              units.size(), root_units, renders ? "" : " (SPECLINK_MPI_ROOT=coordinate)");
  return frame.image();
}

// Ranks > 0: render the units rank 0 hands out, then send the stats.
void work(const RenderJob& job) {
  RenderStats mine;
  check(MPI_Send(nullptr, 0, MPI_BYTE, 0, kTagReady, MPI_COMM_WORLD), "MPI_Send");
  for (;;) {
    UnitMessage m{};
    check(MPI_Recv(&m, sizeof m, MPI_BYTE, 0, kTagUnit, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
          "MPI_Recv");
    if (m.begin == kDone) break;
    const std::vector<char> bytes = pack(run_unit(job, from_message(m), mine));
    if (bytes.size() > std::size_t(std::numeric_limits<int>::max()))
      throw Error("mpi: a result of more than 2 GB");
    check(MPI_Send(bytes.data(), int(bytes.size()), MPI_BYTE, 0, kTagResult, MPI_COMM_WORLD),
          "MPI_Send");
  }
  check(MPI_Send(&mine, sizeof mine, MPI_BYTE, 0, kTagStats, MPI_COMM_WORLD), "MPI_Send");
}

}  // namespace

MpiRun::MpiRun() : exceptions_(std::uncaught_exceptions()) {
  if (launched_processes() <= 1) return;
  int provided = 0;
  check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  initialized_ = true;
  if (provided < MPI_THREAD_FUNNELED)
    throw Error("mpi: the MPI library does not allow threads (MPI_THREAD_FUNNELED)");
  check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
  check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
  // Rank 0 speaks for the job; the others' errors still reach stderr.
  if (rank_ != 0 && !std::freopen("/dev/null", "w", stdout))
    throw Error("mpi: cannot silence stdout of rank " + std::to_string(rank_));
}

MpiRun::~MpiRun() {
  // While an exception unwinds this process exits with its error without finalizing: mpirun
  // then ends the other processes (MPI_Finalize would wait for them).
  if (initialized_ && std::uncaught_exceptions() == exceptions_) MPI_Finalize();
}

Image MpiRun::render(const World& world, const Camera& camera, const RenderOptions& options,
                     RenderStats* stats, const RenderProgress& progress, RenderPlan* plan) const {
  if (size_ <= 1) return speclink::render(world, camera, options, stats, progress, plan);
  const auto start = std::chrono::steady_clock::now();
  const RenderJob job(world, camera, options);
  if (rank_ != 0) {
    work(job);
    return Image();
  }
  RenderStats total = job.setup_stats();
  Image image = coordinate(job, size_, total, progress);
  total.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (stats) *stats = total;
  if (plan) *plan = job.plan();
  return image;
}

#endif

}  // namespace speclink::cli
