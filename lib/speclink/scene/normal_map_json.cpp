#include "speclink/scene/normal_map_json.h"

#include <optional>
#include <stdexcept>
#include <utility>
#include <vector>

#include "speclink/core/format.h"
#include "speclink/io/texture.h"

namespace speclink::scene_json {
namespace {

constexpr long long kMaxSeed = (1LL << 53) - 1;  // exact in a JSON double

glm::dvec2 parse_repeat(const Node& node) {
  glm::dvec2 r;
  if (node.json().is_number()) {
    r = glm::dvec2(node.number());
  } else {
    const std::vector<double> v = node.numbers(2);
    r = {v[0], v[1]};
  }
  if (!(r.x > 0.0 && r.x <= 1e6 && r.y > 0.0 && r.y <= 1e6))
    node.fail("expected a number or [rs, rt], each in (0, 1e6], got " + show(node.json()));
  return r;
}

double open_range(const Node& n, double hi, const char* what) {
  const double v = n.number();
  if (!(v > 0.0 && v <= hi))
    n.fail(strf("expected %s in (0, %g], got %s", what, hi, show(n.json()).c_str()));
  return v;
}

}  // namespace

ParsedNormalMap parse_normal_map(const Node& node, const std::filesystem::path& base) {
  if (!node.json().is_object()) node.fail("expected an object, got " + type_name(node.json()));
  const std::string type = node["type"].choice({"gaussian", "fractal", "image"});
  glm::dvec2 repeat(1.0);
  NormalMap::Source source;
  std::string file_text;
  std::optional<Node> file_node;
  if (type == "gaussian") {
    node.object({"type", "seed", "count", "amplitude", "scale", "repeat"});
    GaussianBumps g;
    if (const auto n = node.get("seed")) g.seed = std::uint64_t(n->integer(0, kMaxSeed));
    if (const auto n = node.get("count")) g.count = int(n->integer(1, 4096));
    if (const auto n = node.get("amplitude")) g.amplitude = open_range(*n, 1.0, "an amplitude");
    if (const auto n = node.get("scale")) g.scale = open_range(*n, 0.25, "a scale");
    source = g;
  } else if (type == "fractal") {
    node.object({"type", "seed", "octaves", "amplitude", "scale", "gain", "repeat"});
    FractalNoise f;
    if (const auto n = node.get("seed")) f.seed = std::uint64_t(n->integer(0, kMaxSeed));
    if (const auto n = node.get("octaves")) f.octaves = int(n->integer(1, 12));
    if (const auto n = node.get("amplitude")) f.amplitude = open_range(*n, 1.0, "an amplitude");
    if (const auto n = node.get("scale"))
      f.scale = n->in_range(1.0 / 256.0, 1.0, "a scale in [1/256, 1]");
    if (const auto n = node.get("gain")) f.gain = open_range(*n, 1.0, "a gain");
    source = f;
  } else {
    node.object({"type", "file", "strength", "flip_green", "repeat"});
    NormalImageOptions options;
    if (const auto n = node.get("strength")) options.strength = open_range(*n, 100.0, "a strength");
    if (const auto n = node.get("flip_green")) options.flip_green = n->boolean();
    file_node = node["file"];
    const std::filesystem::path path = resolve(*file_node, base);
    TextureImage texture;
    try {
      texture = read_texture(path);
    } catch (const std::exception& e) {
      file_node->fail("cannot read '" + path.string() + "': " + e.what());
    }
    try {
      source = decode_normal_image(texture, options);
    } catch (const std::invalid_argument& e) {
      file_node->fail("'" + path.filename().string() + "': " + e.what());
    }
    file_text = strf(" from %s (%s, %d-bit)", path.filename().string().c_str(),
                     texture.format.c_str(), texture.bits);
  }
  if (const auto n = node.get("repeat")) repeat = parse_repeat(*n);
  ParsedNormalMap out;
  try {
    out.map = std::make_shared<const NormalMap>(std::move(source), repeat);
  } catch (const std::invalid_argument& e) {
    node.fail(std::string("cannot build the normal map: ") + e.what());
  }
  out.text = out.map->describe() + file_text;
  return out;
}

}  // namespace speclink::scene_json
