// Wavefront OBJ triangle meshes: `v` positions (x y z, an optional w or r g b ignored), `vn`
// normals, `vt` texture coordinates (u, optionally v, w ignored; v defaults to 0) and `f` faces
// with corners `v`, `v/vt`, `v//vn` or `v/vt/vn` (1-based indices, or negative ones counting
// back from the last element defined so far). Polygons are fan-triangulated from their first
// corner. `vp`, `o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p` and comments are accepted and
// ignored; any other statement is an error.
//
// OBJ attaches normals and texture coordinates to face corners; ObjMesh has one of each per
// vertex. A position used with one (normal, texcoord) pair becomes one vertex; a position used
// with several is split into one vertex per (position, normal, texcoord). Unreferenced
// positions are dropped. Normals are kept only if every corner names one (otherwise the mesh is
// flat and ObjInfo::normals_ignored says why); texture coordinates likewise.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace speclink {

// What an OBJ file holds, as read: no checks beyond the reader's (geometry/mesh.h's
// TriangleMesh is what a scene traces).
struct ObjMesh {
  std::vector<glm::dvec3> positions;
  std::vector<glm::uvec3> triangles;  // vertex indices, as the faces wind
  std::vector<glm::dvec3> normals;    // empty or one per vertex, unit
  std::vector<glm::dvec2> texcoords;  // empty or one per vertex (u, v)
  // Per vertex, the 0-based index of the `v` statement it came from: the vertices split from one
  // position share it (vertex normals computed for a file without them sum over all of them).
  std::vector<std::uint32_t> source_position;
};

// What the reader found, for logs and `speclink info`.
struct ObjInfo {
  std::size_t positions = 0;  // `v` statements
  std::size_t normals = 0;    // `vn`
  std::size_t texcoords = 0;  // `vt`
  std::size_t faces = 0;      // `f` (polygons, before triangulation)
  std::size_t triangles = 0;
  std::size_t split_vertices = 0;    // extra vertices for positions with several attributes
  std::size_t unused_positions = 0;  // positions no face refers to (dropped)
  bool normals_ignored = false;      // some corners had normals but not all
  bool texcoords_ignored = false;    // some corners had texture coordinates but not all
};

// Reads an OBJ mesh. Throws FileError (file, "line N", what was expected) for a missing file,
// malformed or non-finite numbers, an index of 0 or out of range, a face with fewer than 3
// corners, an unknown statement, binary data, or a file without faces. Zero normals (`vn 0 0 0`)
// are an error too. Allocations are bounded by the file's size.
ObjMesh read_obj(const std::filesystem::path& path, ObjInfo* info = nullptr);

// The same from a buffer in memory (`name` is used in error messages).
ObjMesh read_obj_buffer(std::string_view bytes, std::string_view name, ObjInfo* info = nullptr);

}  // namespace speclink
