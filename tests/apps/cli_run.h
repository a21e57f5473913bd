// Runs the speclink binary as a user would, capturing its output and exit code.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "test_paths.h"

namespace speclink {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout and stderr together
};

// Runs a shell command line (stdout and stderr together).
inline CliRun run_command(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  CliRun r;
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline CliRun run(const std::string& args) {
  return run_command(test::cli_path().string() + " " + args);
}

inline bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

// The atomic writers' temporary files (io/file_bytes.h, NAME.tmp-XXXXXX) left in `dir`.
inline std::vector<std::string> temp_files(const std::filesystem::path& dir) {
  std::vector<std::string> found;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    if (contains(entry.path().filename().string(), ".tmp-"))
      found.push_back(entry.path().filename().string());
  return found;
}

// Collapses runs of whitespace to one space and trims.
inline std::string squeezed(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (!out.empty() && out.back() != ' ') out += ' ';
    } else {
      out += c;
    }
  }
  if (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// The default `--help` states after `anchor`: the word after the next "default" ("default 8",
// "(default\n   1e-7)"), or "" if there is none.
inline std::string stated_default(const std::string& help, const std::string& anchor) {
  const std::size_t at = help.find(anchor);
  if (at == std::string::npos) return "";
  std::size_t begin = help.find("default", at + anchor.size());
  if (begin == std::string::npos) return "";
  begin = help.find_first_not_of(" \n", begin + 7);
  return help.substr(begin, help.find_first_of(" ,;:)\n", begin) - begin);
}

// The choice of `option` marked "(default: ..." in `--help` ("  --solver    lm (default:").
inline std::string marked_choice(const std::string& help, const std::string& option) {
  const std::size_t at = help.find("\n  " + option + " ");
  if (at == std::string::npos) return "";
  const std::size_t begin = help.find_first_not_of(' ', at + 3 + option.size());
  const std::size_t end = help.find(" (default:", begin);
  return end == std::string::npos ? "" : help.substr(begin, end - begin);
}

// A path in single quotes, for the shell. Appended piecewise: g++ 12 warns (-Wrestrict,
// falsely) about "'" + p.string() + "'" once inlined.
inline std::string quoted(const std::filesystem::path& p) {
  std::string s(1, '\'');
  s += p.string();
  s += '\'';
  return s;
}

}  // namespace speclink
