// The scene file's "environment" (docs/scene-format.md) as parsed: what the world's escaping rays
// see. A plain record; render/environment.h builds the light from it (and reads a map's EXR).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <glm/vec3.hpp>

namespace speclink {

struct EnvironmentSpec {
  enum class Kind : std::uint8_t { kConstant, kGradient, kMap };
  enum class Sampling : std::uint8_t { kImportance, kUniform };
  Kind kind = Kind::kConstant;
  glm::dvec3 radiance{1.0};  // constant
  // gradient: the radiance toward +z, at the horizon and toward -z, linear in the z component of
  // the direction between them
  glm::dvec3 zenith{1.0}, horizon{1.0}, ground{1.0};
  // map: an equirectangular OpenEXR file (resolved against the scene's directory), its
  // radiance scale and a rotation about +z in degrees
  std::filesystem::path file;
  double scale = 1.0;
  double rotate_deg = 0.0;
  Sampling sampling = Sampling::kImportance;
  // Where the spec came from, for errors reading the map: the scene file and the JSON pointer
  // of the "file" key.
  std::string scene_file, file_key;
};

}  // namespace speclink
