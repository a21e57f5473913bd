#include "cli.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include "speclink/geometry/hit_record.h"

namespace speclink::cli {

Args::Args(std::span<char* const> argv) : items_(argv.begin(), argv.end()) {}

namespace {

// `--name` or `--name=...`.
bool names(const std::string& item, std::string_view name) {
  return item == name ||
         (item.starts_with(name) && item.size() > name.size() && item[name.size()] == '=');
}

}  // namespace

void Args::reject_repeat(std::string_view name) const {
  for (const std::string& s : items_)
    if (names(s, name)) throw UsageError(std::string(name) + " given twice");
}

bool Args::flag(std::string_view name) {
  for (auto it = items_.begin(); it != items_.end(); ++it)
    if (*it == name) {
      items_.erase(it);
      reject_repeat(name);
      return true;
    }
  return false;
}

bool Args::has_option(std::string_view name) const {
  for (const std::string& s : items_)
    if (names(s, name)) return true;
  return false;
}

std::string Args::option(std::string_view name, std::string_view fallback) {
  for (auto it = items_.begin(); it != items_.end(); ++it) {
    if (*it == name) {
      if (it + 1 == items_.end())
        throw UsageError("option " + std::string(name) + " needs a value");
      std::string value = *(it + 1);
      // "--out --force" is a forgotten value, not a file named "--force".
      if (value.starts_with("--"))
        throw UsageError("option " + std::string(name) + " needs a value, got the option '" +
                         value + "'");
      items_.erase(it, it + 2);
      reject_repeat(name);
      return value;
    }
    if (names(*it, name)) {
      std::string value = it->substr(name.size() + 1);
      items_.erase(it);
      reject_repeat(name);
      return value;
    }
  }
  return std::string(fallback);
}

glm::dvec3 parse_point(std::string_view option, const std::string& text) {
  glm::dvec3 p;
  char tail = 0;
  if (std::sscanf(text.c_str(), "%lf,%lf,%lf%c", &p.x, &p.y, &p.z, &tail) != 3 ||
      !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
    throw UsageError(std::string(option) + ": '" + text + "' is not x,y,z (three finite numbers)");
  return p;
}

glm::dvec3 parse_position(std::string_view option, const std::string& text) {
  const glm::dvec3 p = parse_point(option, text);
  if (!within_coordinate_range(p))
    throw UsageError(std::string(option) + ": '" + text + "' is beyond " + kCoordinateRangeText);
  return p;
}

long parse_int(std::string_view option, const std::string& s, long lo, long hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  // Whole tokens only: no leading blanks or '+', no "2.5", "1e3" or overflow.
  if (s.empty() || !(std::isdigit((unsigned char)s[0]) || s[0] == '-') || *end != '\0' ||
      errno != 0 || v < lo || v > hi)
    throw UsageError(std::string(option) + ": '" + s + "' is not an integer in [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return v;
}

double parse_positive(std::string_view option, const std::string& s) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v) || !(v > 0.0))
    throw UsageError(std::string(option) + ": '" + s + "' is not a positive number");
  return v;
}

double parse_number_in(std::string_view option, const std::string& s, double lo, double hi) {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v) || !(v >= lo && v <= hi)) {
    char range[64];
    std::snprintf(range, sizeof range, "[%g, %g]", lo, hi);
    throw UsageError(std::string(option) + ": '" + s + "' is not a number in " + range);
  }
  return v;
}

std::string format_number(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  if (ec != std::errc()) throw std::logic_error("format_number: no room");
  std::string s(buf, end);
  // to_chars writes printf's exponent ("1e-07"): drop its '+' and leading zeros.
  const std::size_t e = s.find('e');
  if (e != std::string::npos) {
    std::size_t digits = e + 1;
    if (s[digits] == '+') s.erase(digits, 1);
    if (s[digits] == '-') ++digits;
    while (digits + 1 < s.size() && s[digits] == '0') s.erase(digits, 1);
  }
  return s;
}

std::string fill(std::string_view text,
                 std::initializer_list<std::pair<std::string_view, std::string>> values) {
  std::string out;
  std::vector<bool> used(values.size(), false);
  std::size_t at = 0, open = 0;
  while ((open = text.find('{', at)) != std::string_view::npos) {
    const std::size_t close = text.find('}', open);
    if (close == std::string_view::npos) throw std::logic_error("fill: unmatched '{'");
    const std::string_view name = text.substr(open + 1, close - open - 1);
    const auto it =
        std::find_if(values.begin(), values.end(), [&](const auto& v) { return v.first == name; });
    if (it == values.end())
      throw std::logic_error("fill: no value for {" + std::string(name) + "}");
    used[std::size_t(it - values.begin())] = true;
    out.append(text.substr(at, open - at)).append(it->second);
    at = close + 1;
  }
  out.append(text.substr(at));
  for (std::size_t i = 0; i < used.size(); ++i)
    if (!used[i])
      throw std::logic_error("fill: {" + std::string(values.begin()[i].first) + "} not in text");
  return out;
}

bool same_file(const std::filesystem::path& a, const std::filesystem::path& b) {
  std::error_code ea, eb;
  const std::filesystem::path ca = std::filesystem::weakly_canonical(a, ea);
  const std::filesystem::path cb = std::filesystem::weakly_canonical(b, eb);
  return !ea && !eb && ca == cb;
}

void check_output(const std::filesystem::path& p, const std::filesystem::path& input, bool force,
                  std::string_view input_name) {
  if (same_file(p, input))
    throw UsageError(p.string() + " is " + std::string(input_name) + "; choose another output");
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status status = fs::status(p, ec);
  if (fs::is_directory(status)) throw Error(p.string() + " is a directory; give a file name");
  // Outputs are renamed into place (io/file_bytes.h): over a device or a pipe that would
  // replace it with a file.
  if (fs::exists(status) && !fs::is_regular_file(status))
    throw Error(p.string() + " is not a regular file (a device, pipe or socket); give a file name");
  if (fs::exists(status) && !force) throw Error(p.string() + " exists; pass --force to overwrite");
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  const fs::file_status dir_status = fs::status(dir, ec);
  if (!fs::exists(dir_status))
    throw Error(p.string() + ": cannot write (directory " + dir.string() + " does not exist)");
  if (!fs::is_directory(dir_status))
    throw Error(p.string() + ": cannot write (" + dir.string() + " is not a directory)");
  if (::access(dir.c_str(), W_OK) != 0)
    throw Error(p.string() + ": cannot write in " + dir.string() + " (" + std::strerror(errno) +
                ")");
}

std::vector<std::string> Args::positionals(std::string_view command) const {
  for (const std::string& s : items_)
    if (s.size() > 1 && s[0] == '-' && s != "-")
      throw UsageError("unknown option '" + s + "' for '" + std::string(command) + "'");
  return items_;
}

}  // namespace speclink::cli
