// Wall-clock timing for logs and reports (steady clock, seconds as double).
#pragma once

#include <chrono>

namespace speclink {

class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}

  // Seconds since construction or the last lap().
  double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  // The same, and restarts the count.
  double lap() {
    const Clock::time_point now = Clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return s;
  }

 private:
  using Clock = std::chrono::steady_clock;
  Clock::time_point start_;
};

}  // namespace speclink
