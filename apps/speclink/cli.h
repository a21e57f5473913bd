// The speclink command line: one file per subcommand, thin over the library.
#pragma once

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"  // write_atomically, write_text_atomically for the outputs

namespace speclink::cli {

// A mistake in the command line itself (exit code 2, with the usage line).
class UsageError : public Error {
 public:
  using Error::Error;
};

// Minimal argument list: flags `--name`, options `--name value` or `--name=value`, and
// positional arguments, in order. A flag or option given twice is a UsageError.
class Args {
 public:
  Args(std::span<char* const> argv);
  // Returns and removes `--name` (a flag without value).
  bool flag(std::string_view name);
  // Returns and removes the value of `--name VALUE` / `--name=VALUE`, or `fallback`.
  std::string option(std::string_view name, std::string_view fallback = "");
  bool has_option(std::string_view name) const;
  // The positional arguments; throws UsageError for any option left unconsumed.
  std::vector<std::string> positionals(std::string_view command) const;

 private:
  void reject_repeat(std::string_view name) const;  // UsageError if `name` is still there
  std::vector<std::string> items_;
};

// "x,y,z" -> a point; UsageError naming `option` unless three finite numbers.
glm::dvec3 parse_point(std::string_view option, const std::string& text);
// The same for a point that is traced (connect's and view's end points): also within
// +-kMaxCoordinate (geometry/hit_record.h).
glm::dvec3 parse_position(std::string_view option, const std::string& text);

// Whole numbers in [lo, hi] and positive finite numbers; UsageError naming `option` otherwise.
long parse_int(std::string_view option, const std::string& s, long lo, long hi);
double parse_positive(std::string_view option, const std::string& s);
// A finite number in [lo, hi]; UsageError naming `option` otherwise.
double parse_number_in(std::string_view option, const std::string& s, double lo, double hi);

// A number as a user would type it: the shortest text that reads back as v, exponent without
// padding ("0.1", "1e-7").
std::string format_number(double v);
// `text` with each {name} replaced by its value (usage texts and their defaults); a name
// without a value, or a value whose name is not in the text, is a std::logic_error.
std::string fill(std::string_view text,
                 std::initializer_list<std::pair<std::string_view, std::string>> values);

// Whether two paths name the same file (after resolving what exists of them).
bool same_file(const std::filesystem::path& a, const std::filesystem::path& b);
// An output path may not be the input (`input_name` says what it is), may not be a directory or
// exist unless force (nothing the user gave is overwritten without being asked), and needs a
// writable directory: UsageError / Error naming it. Checked before the work, not after.
void check_output(const std::filesystem::path& p, const std::filesystem::path& input, bool force,
                  std::string_view input_name = "the scene file");

// `speclink connect`'s seeds per event count, which `speclink view` starts from too: more than
// SearchOptions::seeds (16, per search of the renderer's many), since the command runs one search
// and lists every distinct solution.
inline constexpr int kConnectSeeds = 64;

int run_info(Args& args);
int run_accuracy(Args& args);
int run_normals(Args& args);
int run_connect(Args& args);
int run_render(Args& args);
int run_view(Args& args);

// The rank a launcher (mpirun and the like; render_mpi.cpp) gave this process, from its
// environment; 0 when none did.
int launcher_rank();

}  // namespace speclink::cli
