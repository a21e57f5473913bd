// What a surface does to light, as far as the connection solver and the renderer need it
// (docs/method.md sections 1.3 and 2). Every object in a World has one material.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <glm/vec3.hpp>

#include "speclink/core/enum_names.h"

namespace speclink {

struct Material {
  enum class Kind : std::uint8_t {
    kDiffuse,     // Lambertian, reflectance `albedo`; ends a specular chain
    kMirror,      // perfect reflection, tinted by `albedo`
    kDielectric,  // smooth glass: refraction (or TIR) with index `ior` inside, air (1) outside;
                  // `albedo` tints transmission. The side is the surface normal's: normals point
                  // out of the glass.
  };
  Kind kind = Kind::kDiffuse;
  glm::dvec3 albedo{0.8};
  double ior = 1.5;
  std::string name;

  bool specular() const { return kind != Kind::kDiffuse; }
};

template <>
struct EnumNames<Material::Kind> {
  static constexpr std::array<EnumName<Material::Kind>, 3> kValues{{
      {Material::Kind::kDiffuse, "diffuse"},
      {Material::Kind::kMirror, "mirror"},
      {Material::Kind::kDielectric, "dielectric"},
  }};
};

}  // namespace speclink
