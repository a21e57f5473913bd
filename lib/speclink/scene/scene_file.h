// Scene files (JSON, docs/scene-format.md): materials, objects (analytic shapes, OBJ/PLY meshes,
// point clouds turned into splats), lights and a camera, loaded into a committed World, and an
// environment light's description.
//
// Every object may carry a "transform" of translate / rotate / scale / matrix keys, applied as
// x' = T R S M x (matrix first, then scale, then rotate, then translate). Analytic shapes take it
// exactly (composed with their own affine map); mesh and cloud positions are transformed (normals
// by the inverse transpose, renormalized) before normals, shape operators and splats are
// estimated.
//
// Errors: every problem is a FileError whose file() is the scene file and whose where() is the
// JSON pointer of the offending value ("/objects/2/radius"), or "line N" for JSON syntax errors,
// e.g. "scene.json: /objects/2/radius: expected a positive number, got -1". Unknown and
// duplicate keys are errors (typos do not pass silently). A referenced file that cannot be read
// is reported at its "file" key with the path that was tried and the reader's own message.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "speclink/geometry/world.h"
#include "speclink/scene/environment_spec.h"

namespace speclink {

struct LoadedScene {
  World world;  // committed: ready to trace
  // What was built, one line per object in file order, then one line for the whole scene, e.g.
  //   "object 2 'bunny': cloud, 362272 points (bun.conf), normals estimated (jet, k auto,
  //    mean 14.2), oriented sensor (180000 flipped, 0 unoriented), 362272 splats, 4.1 s"
  std::vector<std::string> log;
  // The "environment" key, if any (its map's file is read by render/environment.h's
  // make_environment).
  std::optional<EnvironmentSpec> environment;
};

// Loads a scene file; relative paths inside it are resolved against its directory.
LoadedScene load_scene(const std::filesystem::path& path);

// The same from JSON text: `base_dir` resolves relative paths, `name` is the file name used in
// error messages.
LoadedScene load_scene_string(std::string_view json, const std::filesystem::path& base_dir,
                              std::string_view name = "scene.json");

}  // namespace speclink
