// A progress bar on stderr for long jobs: redrawn in place on a terminal, a line per 10%
// otherwise (logs, CI). Flushes stdout first, so that with both streams in one file the
// progress follows what was printed before it.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>

namespace speclink::cli {

class Progress {
 public:
  Progress(std::string label, std::size_t total)
      : label_(std::move(label)), total_(total), tty_(::isatty(2) != 0) {}
  ~Progress() { finish(); }

  void advance(const std::string& what = "") {
    ++done_;
    std::fflush(stdout);
    if (tty_) {
      const int width = 30, filled = total_ ? int(width * done_ / total_) : width;
      std::fprintf(stderr, "\r%s [%s%s] %zu/%zu %-40.40s", label_.c_str(),
                   std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(),
                   done_, total_, what.c_str());
      std::fflush(stderr);
    } else if (total_ && done_ * 10 / total_ != (done_ - 1) * 10 / total_) {
      std::fprintf(stderr, "%s: %zu/%zu %s\n", label_.c_str(), done_, total_, what.c_str());
    }
  }
  void finish() {
    if (tty_ && !finished_ && done_ > 0) std::fprintf(stderr, "\n");
    finished_ = true;
  }

 private:
  std::string label_;
  std::size_t total_, done_ = 0;
  bool tty_, finished_ = false;
};

}  // namespace speclink::cli
