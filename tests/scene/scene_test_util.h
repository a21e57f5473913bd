// The scene tests' shared helpers (tests/scene/*_test.cpp).
#pragma once

#include <filesystem>
#include <string>

#include "speclink/scene/scene_file.h"
#include "test_paths.h"

namespace speclink::test {

inline std::filesystem::path scenes_dir() { return data_dir() / "scenes"; }

// Whether a line of the scene's log contains `text`.
inline bool log_mentions(const LoadedScene& s, const std::string& text) {
  for (const std::string& line : s.log)
    if (line.find(text) != std::string::npos) return true;
  return false;
}

}  // namespace speclink::test
