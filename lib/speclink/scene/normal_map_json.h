// The "normal_map" key of quad, plane and mesh objects in scene files (docs/scene-format.md,
// "Normal maps"): a procedural map (gaussian, fractal) or an image file, checked key by key
// with FileErrors at their JSON pointers. Private to scene/.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "speclink/geometry/normal_map.h"
#include "speclink/scene/json_node.h"

namespace speclink::scene_json {

struct ParsedNormalMap {
  std::shared_ptr<const NormalMap> map;
  std::string text;  // for the object's log line, e.g. "gaussian normal map (...)"
};

// Parses the normal map at `node`; an image's file is resolved against `base`.
ParsedNormalMap parse_normal_map(const Node& node, const std::filesystem::path& base);

}  // namespace speclink::scene_json
