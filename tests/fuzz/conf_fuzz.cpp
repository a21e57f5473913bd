// libFuzzer target for the Stanford .conf parser: any input must either give entries with
// unit rotations and finite translations, at least one scan, or throw a speclink::Error.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "speclink/core/error.h"
#include "speclink/io/conf.h"

namespace {
bool valid(const speclink::ConfPose& p) {
  const glm::dvec3& t = p.translation;
  return std::isfinite(t.x) && std::isfinite(t.y) && std::isfinite(t.z) &&
         std::abs(glm::length(p.rotation) - 1.0) < 1e-9;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const speclink::ConfFile conf = speclink::parse_conf_text(text, "fuzz.conf", "/fuzz");
    if (conf.scans.empty()) std::abort();
    if (conf.camera && !valid(*conf.camera)) std::abort();
    for (const auto* list : {&conf.scans, &conf.meshes})
      for (const speclink::ConfEntry& e : *list)
        if (!valid(e.pose) || e.line == 0 || e.name.empty()) std::abort();
  } catch (const speclink::Error&) {
  }
  return 0;
}
