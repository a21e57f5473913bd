#include "cli.h"

#include <cmath>
#include <cstdio>

namespace speclink::cli {

Args::Args(std::span<char* const> argv) : items_(argv.begin(), argv.end()) {}

bool Args::flag(std::string_view name) {
  for (auto it = items_.begin(); it != items_.end(); ++it)
    if (*it == name) {
      items_.erase(it);
      return true;
    }
  return false;
}

bool Args::has_option(std::string_view name) const {
  for (const std::string& s : items_)
    if (s == name || (s.starts_with(name) && s.size() > name.size() && s[name.size()] == '='))
      return true;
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
      return value;
    }
    if (it->starts_with(name) && it->size() > name.size() && (*it)[name.size()] == '=') {
      std::string value = it->substr(name.size() + 1);
      items_.erase(it);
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

std::string grouped(std::uint64_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

std::vector<std::string> Args::positionals(std::string_view command) const {
  for (const std::string& s : items_)
    if (s.size() > 1 && s[0] == '-' && s != "-")
      throw UsageError("unknown option '" + s + "' for '" + std::string(command) + "'");
  return items_;
}

}  // namespace speclink::cli
