// Loading a scene file for a command (with its build log unless quiet), and naming its objects.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "speclink/core/stopwatch.h"
#include "speclink/scene/scene_file.h"

namespace speclink::cli {

// An object's name for messages: its own, or "#id" if it has none.
inline std::string object_name(const World& w, std::uint32_t id) {
  const std::string& n = w.object(id).name;
  return n.empty() ? std::string("#").append(std::to_string(id)) : n;
}

inline LoadedScene load_scene_reporting(const std::string& path, bool quiet) {
  const Stopwatch clock;
  LoadedScene loaded = load_scene(path);
  if (!quiet) {
    std::printf("scene %s: built in %.2f s\n", path.c_str(), clock.seconds());
    for (const std::string& line : loaded.log) std::printf("  %s\n", line.c_str());
  }
  return loaded;
}

}  // namespace speclink::cli
