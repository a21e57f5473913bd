#include "speclink/io/obj.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/core/error.h"
#include "speclink/io/file_bytes.h"

namespace speclink {
namespace {

constexpr std::int64_t kNone = -1;

struct Corner {
  std::int64_t position = kNone;
  std::int64_t normal = kNone;
  std::int64_t texcoord = kNone;
};

// What makes a vertex: its position and the attributes kept (kNone where not kept).
struct VertexKey {
  std::int64_t position, normal, texcoord;
  bool operator==(const VertexKey&) const = default;
};
struct VertexKeyHash {
  std::size_t operator()(const VertexKey& k) const {
    std::uint64_t h = std::uint64_t(k.position) * 0x9e3779b97f4a7c15ULL;
    h ^= std::uint64_t(k.normal) + 0x632be59bd9b4e019ULL + (h << 6) + (h >> 2);
    h ^= std::uint64_t(k.texcoord) + 0x85ebca77c2b2ae63ULL + (h << 6) + (h >> 2);
    return std::size_t(h);
  }
};

class ObjParser {
 public:
  ObjParser(std::string_view bytes, std::string_view name) : bytes_(bytes), name_(name) {}

  ObjMesh parse(ObjInfo* info);

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw FileError(name_, at_line(line_), what);
  }
  double number(std::string_view token, std::string_view what) const;
  glm::dvec3 vec3(const std::vector<std::string_view>& t, std::string_view what) const;
  std::int64_t index(std::string_view token, std::size_t defined, std::string_view what,
                     std::string_view corner) const;
  Corner corner(std::string_view token) const;
  ObjMesh build(ObjInfo& info);

  std::string_view bytes_;
  std::string name_;
  std::uint64_t line_ = 0;
  std::vector<glm::dvec3> positions_, normals_;
  std::vector<glm::dvec2> texcoords_;
  std::vector<Corner> corners_;  // three per triangle
  std::size_t faces_ = 0;
};

double ObjParser::number(std::string_view token, std::string_view what) const {
  double v = 0.0;
  if (!parse_double(token, v))
    fail("'" + std::string(token) + "' is not a number (" + std::string(what) + ")");
  if (!std::isfinite(v))
    fail("non-finite value '" + std::string(token) + "' (" + std::string(what) + ")");
  return v;
}

glm::dvec3 ObjParser::vec3(const std::vector<std::string_view>& t, std::string_view what) const {
  return {number(t[1], what), number(t[2], what), number(t[3], what)};
}

std::int64_t ObjParser::index(std::string_view token, std::size_t defined, std::string_view what,
                              std::string_view corner) const {
  std::int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc() || ptr != token.data() + token.size())
    fail("face corner '" + std::string(corner) + "': " + std::string(what) + " index '" +
         std::string(token) + "' is not an integer");
  if (v == 0)
    fail("face corner '" + std::string(corner) + "': " + std::string(what) +
         " index 0 (OBJ indices start at 1, or count back from -1)");
  const std::int64_t n = static_cast<std::int64_t>(defined);
  const std::int64_t resolved = v > 0 ? v - 1 : n + v;
  if (resolved < 0 || resolved >= n)
    fail("face corner '" + std::string(corner) + "': " + std::string(what) + " index " +
         std::to_string(v) + " out of range (" + std::to_string(n) + " defined so far)");
  return resolved;
}

Corner ObjParser::corner(std::string_view token) const {
  std::string_view parts[3];
  int count = 0;
  std::size_t start = 0;
  for (;;) {
    if (count == 3) {  // a fourth part
      ++count;
      break;
    }
    const std::size_t slash = token.find('/', start);
    parts[count++] = token.substr(start, slash == std::string_view::npos ? slash : slash - start);
    if (slash == std::string_view::npos) break;
    start = slash + 1;
  }
  const bool malformed = count > 3 || parts[0].empty() || (count == 2 && parts[1].empty()) ||
                         (count == 3 && parts[2].empty());
  if (malformed)
    fail("face corner '" + std::string(token) +
         "' is malformed, expected v, v/vt, v//vn or v/vt/vn");
  Corner c;
  c.position = index(parts[0], positions_.size(), "position", token);
  if (count >= 2 && !parts[1].empty())
    c.texcoord = index(parts[1], texcoords_.size(), "texture", token);
  if (count == 3) c.normal = index(parts[2], normals_.size(), "normal", token);
  return c;
}

ObjMesh ObjParser::parse(ObjInfo* info_out) {
  std::size_t pos = 0;
  std::vector<std::string_view> tokens;
  std::vector<Corner> face;
  while (pos < bytes_.size()) {
    std::string_view line = next_line(bytes_, pos);
    ++line_;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const auto c = static_cast<unsigned char>(line[i]);
      if (c < 0x20 && c != '\t' && c != '\r' && c != '\v' && c != '\f') {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", c);
        fail("binary data (byte " + std::string(hex) + " at column " + std::to_string(i + 1) +
             "), expected a text OBJ file");
      }
    }
    if (const std::size_t hash = line.find('#'); hash != std::string_view::npos)
      line = line.substr(0, hash);
    split_tokens(line, tokens);
    if (tokens.empty()) continue;
    const std::string_view key = tokens[0];
    if (key == "v") {
      if (tokens.size() != 4 && tokens.size() != 5 && tokens.size() != 7)
        fail("'v' with " + std::to_string(tokens.size() - 1) +
             " values, expected x y z (optionally w, or r g b)");
      for (std::size_t i = 4; i < tokens.size(); ++i) number(tokens[i], "vertex w or colour");
      positions_.push_back(vec3(tokens, "vertex coordinate"));
    } else if (key == "vn") {
      if (tokens.size() != 4)
        fail("'vn' with " + std::to_string(tokens.size() - 1) + " values, expected 3");
      const glm::dvec3 n = vec3(tokens, "normal component");
      const double m = std::max({std::abs(n.x), std::abs(n.y), std::abs(n.z)});
      if (!(m > 0.0)) fail("zero-length normal, expected a direction");
      // Scaled to a largest component of 1, so that normalizing cannot overflow (vn 1e308 1e308
      // 1e308 became a zero normal) or underflow.
      normals_.push_back(n / m);
    } else if (key == "f") {
      if (tokens.size() < 4)
        fail("face with " + std::to_string(tokens.size() - 1) + " corners, expected at least 3");
      face.clear();
      for (std::size_t i = 1; i < tokens.size(); ++i) face.push_back(corner(tokens[i]));
      for (std::size_t i = 1; i + 1 < face.size(); ++i) {
        corners_.push_back(face[0]);
        corners_.push_back(face[i]);
        corners_.push_back(face[i + 1]);
      }
      ++faces_;
    } else if (key == "vt") {
      if (tokens.size() < 2 || tokens.size() > 4)
        fail("'vt' with " + std::to_string(tokens.size() - 1) +
             " values, expected u (optionally v, w)");
      const double u = number(tokens[1], "texture coordinate");
      const double v = tokens.size() > 2 ? number(tokens[2], "texture coordinate") : 0.0;
      if (tokens.size() > 3) number(tokens[3], "texture coordinate");
      texcoords_.emplace_back(u, v);
    } else if (key == "vp" || key == "o" || key == "g" || key == "s" || key == "usemtl" ||
               key == "mtllib" || key == "l" || key == "p") {
      // Accepted and ignored: texture/parameter data, grouping, smoothing groups, materials,
      // line and point elements.
    } else {
      fail("unknown statement '" + std::string(key) +
           "', expected v, vn, vt, f, o, g, s, usemtl, mtllib or a comment");
    }
  }
  ObjInfo info;
  ObjMesh mesh = build(info);
  if (info_out) *info_out = info;
  return mesh;
}

ObjMesh ObjParser::build(ObjInfo& info) {
  info.positions = positions_.size();
  info.normals = normals_.size();
  info.texcoords = texcoords_.size();
  info.faces = faces_;
  info.triangles = corners_.size() / 3;
  if (corners_.empty())
    throw FileError(name_, "",
                    positions_.empty() ? "empty, expected v and f statements"
                                       : "no faces, expected f statements");
  bool all_normals = true, any_normal = false, all_texcoords = true, any_texcoord = false;
  for (const Corner& c : corners_) {
    all_normals = all_normals && c.normal != kNone;
    any_normal = any_normal || c.normal != kNone;
    all_texcoords = all_texcoords && c.texcoord != kNone;
    any_texcoord = any_texcoord || c.texcoord != kNone;
  }
  info.normals_ignored = any_normal && !all_normals;
  info.texcoords_ignored = any_texcoord && !all_texcoords;
  const bool use_normals = all_normals, use_texcoords = all_texcoords;
  const auto key = [&](const Corner& c) {
    return VertexKey{c.position, use_normals ? c.normal : kNone,
                     use_texcoords ? c.texcoord : kNone};
  };

  // Vertex ids: referenced positions in file order (with the first attributes each was used
  // with), then one extra vertex per further (position, normal, texcoord) combination.
  const std::size_t np = positions_.size();
  std::vector<VertexKey> first(np, VertexKey{kNone, kNone, kNone});
  std::vector<char> used(np, 0);
  for (const Corner& c : corners_) {
    if (!used[c.position]) first[c.position] = key(c);
    used[c.position] = 1;
  }
  constexpr auto kMaxVertices = std::size_t(std::numeric_limits<std::uint32_t>::max());
  std::vector<std::uint32_t> id(np, 0);
  ObjMesh mesh;
  for (std::size_t p = 0; p < np; ++p) {
    if (!used[p]) {
      ++info.unused_positions;
      continue;
    }
    id[p] = static_cast<std::uint32_t>(mesh.positions.size());
    mesh.positions.push_back(positions_[p]);
    mesh.source_position.push_back(std::uint32_t(p));
    if (use_normals) mesh.normals.push_back(glm::normalize(normals_[first[p].normal]));
    if (use_texcoords) mesh.texcoords.push_back(texcoords_[first[p].texcoord]);
  }
  std::unordered_map<VertexKey, std::uint32_t, VertexKeyHash> split;
  auto vertex = [&](const Corner& c) -> std::uint32_t {
    const VertexKey k = key(c);
    if (k == first[c.position]) return id[c.position];
    const auto [it, inserted] =
        split.try_emplace(k, static_cast<std::uint32_t>(mesh.positions.size()));
    if (inserted) {
      if (mesh.positions.size() >= kMaxVertices)
        throw FileError(name_, "", "too many vertices for 32-bit indices");
      mesh.positions.push_back(positions_[c.position]);
      mesh.source_position.push_back(std::uint32_t(c.position));
      if (use_normals) mesh.normals.push_back(glm::normalize(normals_[c.normal]));
      if (use_texcoords) mesh.texcoords.push_back(texcoords_[c.texcoord]);
    }
    return it->second;
  };
  if (mesh.positions.size() >= kMaxVertices)
    throw FileError(name_, "", "too many vertices for 32-bit indices");
  mesh.triangles.reserve(corners_.size() / 3);
  for (std::size_t i = 0; i < corners_.size(); i += 3)
    mesh.triangles.emplace_back(vertex(corners_[i]), vertex(corners_[i + 1]),
                                vertex(corners_[i + 2]));
  info.split_vertices = split.size();
  return mesh;
}

}  // namespace

ObjMesh read_obj_buffer(std::string_view bytes, std::string_view name, ObjInfo* info) {
  // Every array grows with the statements read, so memory stays proportional to the bytes:
  // no count in the file is trusted before allocating.
  return ObjParser(bytes, name).parse(info);
}

ObjMesh read_obj(const std::filesystem::path& path, ObjInfo* info) {
  const FileBytes bytes(path);
  return read_obj_buffer(bytes.view(), path.string(), info);
}

}  // namespace speclink
