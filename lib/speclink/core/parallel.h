// The project's one parallelism layer: TBB, behind two small helpers.
#pragma once

#include <algorithm>
#include <cstddef>
#include <optional>

#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

namespace speclink {

// Caps the number of threads TBB may use while this object lives (tbb::global_control
// max_allowed_parallelism). n <= 0 sets no cap (all cores). When caps nest, the smallest applies.
class ThreadLimit {
 public:
  explicit ThreadLimit(int n) {
    if (n > 0) control_.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(n));
  }
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  std::optional<tbb::global_control> control_;
};

// Threads a parallel loop started now may use: the core count, or less under a ThreadLimit.
inline int max_threads() {
  const std::size_t cap =
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism);
  return static_cast<int>(
      std::min<std::size_t>(cap, std::size_t(tbb::this_task_arena::max_concurrency())));
}

// Calls f(begin, end) for the blocks [b * grain, min(n, (b + 1) * grain)) covering [0, n), in
// parallel and in no particular order. The blocks do not depend on the thread count; grain 0
// counts as 1. f must be safe to call concurrently on different blocks.
template <class F>
void parallel_for(std::size_t n, std::size_t grain, F&& f) {
  if (n == 0) return;
  grain = std::max<std::size_t>(grain, 1);
  const std::size_t blocks = (n - 1) / grain + 1;
  if (blocks == 1) {
    f(std::size_t{0}, n);
    return;
  }
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, blocks, 1),
      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t b = r.begin(); b != r.end(); ++b)
          f(b * grain, std::min(n, (b + 1) * grain));
      },
      tbb::simple_partitioner());
}

// Calls produce(i) for i in [0, n) in parallel and consume(i, result) one at a time in the order
// i = 0, 1, ..., so that what consume accumulates does not depend on the thread count (floating
// point sums included). At most a few results wait between the two at any time.
template <class Produce, class Consume>
void parallel_ordered(std::size_t n, Produce&& produce, Consume&& consume) {
  if (n == 0) return;
  using Result = decltype(produce(std::size_t{0}));
  std::size_t next = 0;
  const std::size_t tokens = std::size_t(std::max(1, 2 * max_threads()));
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                          [&](tbb::flow_control& fc) -> std::size_t {
                                            if (next == n) {
                                              fc.stop();
                                              return 0;
                                            }
                                            return next++;
                                          }) &
          tbb::make_filter<std::size_t, std::pair<std::size_t, Result>>(
              tbb::filter_mode::parallel,
              [&](std::size_t i) { return std::pair<std::size_t, Result>(i, produce(i)); }) &
          tbb::make_filter<std::pair<std::size_t, Result>, void>(
              tbb::filter_mode::serial_in_order,
              [&](std::pair<std::size_t, Result> r) { consume(r.first, std::move(r.second)); }));
}

}  // namespace speclink
