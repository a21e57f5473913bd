// The OBJ mesh reader: faces in every corner form, negative indices, fan triangulation, normals
// per corner turned into per-vertex normals (split where a position has several), and the
// broken-file corpus tests/data/bad/obj_*.obj by name.
#include "speclink/io/obj.h"

#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "speclink/core/error.h"
#include "test_paths.h"

namespace speclink {
namespace {

const char* kCubePositions =
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n";
// Six quads, counter-clockwise seen from outside.
const char* kCubeFaces = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n";

// Signed volume of a closed mesh (positive when the winding is outward).
double signed_volume(const ObjMesh& m) {
  double v = 0.0;
  for (const glm::uvec3& t : m.triangles)
    v += glm::dot(m.positions[t.x], glm::cross(m.positions[t.y], m.positions[t.z])) / 6.0;
  return v;
}

double area(const ObjMesh& m) {
  double a = 0.0;
  for (const glm::uvec3& t : m.triangles)
    a += 0.5 * glm::length(glm::cross(m.positions[t.y] - m.positions[t.x],
                                      m.positions[t.z] - m.positions[t.x]));
  return a;
}

// Every index in range, finite positions, no normals or one per vertex.
bool consistent(const ObjMesh& m) {
  for (const glm::uvec3& t : m.triangles)
    if (t.x >= m.positions.size() || t.y >= m.positions.size() || t.z >= m.positions.size())
      return false;
  for (const glm::dvec3& p : m.positions)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return false;
  return m.normals.empty() || m.normals.size() == m.positions.size();
}

TEST(ObjReader, CubeOfQuads) {
  ObjInfo info;
  const ObjMesh m = read_obj_buffer(std::string(kCubePositions) + kCubeFaces, "cube.obj", &info);
  EXPECT_EQ(m.positions.size(), 8u);
  EXPECT_EQ(m.triangles.size(), 12u);
  EXPECT_TRUE(m.normals.empty());
  EXPECT_EQ(info.positions, 8u);
  EXPECT_EQ(info.faces, 6u);
  EXPECT_EQ(info.triangles, 12u);
  EXPECT_EQ(info.split_vertices, 0u);
  EXPECT_DOUBLE_EQ(area(m), 6.0);
  EXPECT_DOUBLE_EQ(signed_volume(m), 1.0);
  // Vertex order is the file's when every position is used and nothing is split.
  EXPECT_EQ(m.positions[6], glm::dvec3(1, 1, 1));
  EXPECT_TRUE(consistent(m));
}

TEST(ObjReader, NegativeIndicesCountBackFromTheLastDefined) {
  // Each face written right after its own four vertices, with relative indices.
  const std::string rel =
      "v 0 0 0\nv 0 1 0\nv 1 1 0\nv 1 0 0\nf -4 -3 -2 -1\n"
      "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nf -4 -3 -2 -1\n";
  const std::string abs =
      "v 0 0 0\nv 0 1 0\nv 1 1 0\nv 1 0 0\nf 1 2 3 4\n"
      "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nf 5 6 7 8\n";
  const ObjMesh a = read_obj_buffer(rel, "rel.obj"), b = read_obj_buffer(abs, "abs.obj");
  EXPECT_EQ(a.positions, b.positions);
  EXPECT_EQ(a.triangles, b.triangles);
  ASSERT_EQ(a.triangles.size(), 4u);
  EXPECT_EQ(a.triangles[2], glm::uvec3(4, 5, 6));
  // Mixed with the cube: -8 is the first of eight.
  const ObjMesh c = read_obj_buffer(std::string(kCubePositions) + "f -8 -5 -6 -7\n", "mixed.obj");
  EXPECT_EQ(c.triangles[0], glm::uvec3(0, 3, 2));
}

TEST(ObjReader, PolygonsAreFanTriangulated) {
  const ObjMesh m = read_obj_buffer(
      "v 1 0 0\nv 0.3 0.95 0\nv -0.8 0.6 0\nv -0.8 -0.6 0\nv 0.3 -0.95 0\nf 1 2 3 4 5\n",
      "pentagon.obj");
  ASSERT_EQ(m.triangles.size(), 3u);
  EXPECT_EQ(m.triangles[0], glm::uvec3(0, 1, 2));
  EXPECT_EQ(m.triangles[1], glm::uvec3(0, 2, 3));
  EXPECT_EQ(m.triangles[2], glm::uvec3(0, 3, 4));
}

TEST(ObjReader, EveryCornerFormAndIgnoredStatements) {
  const std::string text =
      "# header comment\r\nmtllib cube.mtl\r\no thing\r\ng group\r\ns 1\r\nusemtl red\r\n"
      "v 0 0 0 1\r\nv 1 0 0 0.5 0.5 0.5\r\nv 0 1 0\r\nv 1 1 0\r\n"
      "vt 0 0\r\nvt 1 0\r\nvt 0 1\r\nvp 0.5\r\nvn 0 0 2\r\n"
      "f 1 2 3   # inline comment\r\nf 2/2 4/1 3/3\r\nf 1//1 2//1 3//1\r\nf 2/2/1 4/1/1 3/3/1\r\n"
      "l 1 2\r\np 3\r\n";
  ObjInfo info;
  const ObjMesh m = read_obj_buffer(text, "forms.obj", &info);
  EXPECT_EQ(m.triangles.size(), 4u);
  EXPECT_EQ(info.texcoords, 3u);
  EXPECT_EQ(info.normals, 1u);
  // Two faces without normals: all normals ignored, and said so.
  EXPECT_TRUE(info.normals_ignored);
  EXPECT_TRUE(m.normals.empty());
  EXPECT_EQ(m.positions[1], glm::dvec3(1, 0, 0));
}

TEST(ObjReader, SharedNormalsStayOneVertexPerPosition) {
  std::string text = kCubePositions;
  for (int i = 1; i <= 8; ++i) {
    const glm::dvec3 n = glm::dvec3(i & 1 ? -1 : 1, 1, 1);  // any distinct directions
    text +=
        "vn " + std::to_string(n.x) + " " + std::to_string(n.y) + " " + std::to_string(n.z) + "\n";
  }
  text += "f 1//1 4//4 3//3 2//2\nf 5//5 6//6 7//7 8//8\n";
  ObjInfo info;
  const ObjMesh m = read_obj_buffer(text, "smooth.obj", &info);
  EXPECT_EQ(info.split_vertices, 0u);
  ASSERT_EQ(m.normals.size(), 8u);
  EXPECT_NEAR(glm::length(m.normals[0]), 1.0, 1e-15);  // normalized
  EXPECT_NEAR(m.normals[0].x, -1.0 / std::sqrt(3.0), 1e-15);
}

TEST(ObjReader, PositionsWithSeveralNormalsAreSplit) {
  // The flat-shaded cube: each corner position is used with three face normals.
  std::string text = kCubePositions;
  text += "vn 0 0 -1\nvn 0 0 1\nvn 0 -1 0\nvn 1 0 0\nvn 0 1 0\nvn -1 0 0\n";
  text +=
      "f 1//1 4//1 3//1 2//1\nf 5//2 6//2 7//2 8//2\nf 1//3 2//3 6//3 5//3\n"
      "f 2//4 3//4 7//4 6//4\nf 3//5 4//5 8//5 7//5\nf 4//6 1//6 5//6 8//6\n";
  ObjInfo info;
  const ObjMesh m = read_obj_buffer(text, "flat.obj", &info);
  EXPECT_EQ(m.positions.size(), 24u);
  EXPECT_EQ(m.normals.size(), 24u);
  EXPECT_EQ(info.split_vertices, 16u);
  EXPECT_DOUBLE_EQ(signed_volume(m), 1.0);
  // Every triangle's three vertex normals are its face normal, along its winding normal.
  for (const glm::uvec3& t : m.triangles) {
    const glm::dvec3 w = glm::normalize(
        glm::cross(m.positions[t.y] - m.positions[t.x], m.positions[t.z] - m.positions[t.x]));
    for (unsigned v : {t.x, t.y, t.z}) EXPECT_EQ(m.normals[v], w);
  }
  EXPECT_TRUE(consistent(m));
}

TEST(ObjReader, TextureCoordinatesSplitVerticesWhereTheyDiffer) {
  // Two triangles over the unit square sharing the diagonal 1-3; position 1 has two texture
  // coordinates (a seam), position 3 one.
  const std::string text =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5 7\nvt 0.25\n"
      "f 1/1 2/2 3/3\nf 1/6 3/3 4/4\n";
  ObjInfo info;
  const ObjMesh m = read_obj_buffer(text, "uv.obj", &info);
  EXPECT_EQ(info.texcoords, 6u);
  EXPECT_FALSE(info.texcoords_ignored);
  EXPECT_EQ(info.split_vertices, 1u);
  ASSERT_EQ(m.positions.size(), 5u);
  ASSERT_EQ(m.texcoords.size(), 5u);
  EXPECT_TRUE(m.normals.empty());
  EXPECT_EQ(m.source_position, (std::vector<std::uint32_t>{0, 1, 2, 3, 0}));
  EXPECT_EQ(m.texcoords[0], glm::dvec2(0, 0));
  EXPECT_EQ(m.texcoords[4], glm::dvec2(0.25, 0));  // a lone u: v = 0
  EXPECT_EQ(m.triangles[1], glm::uvec3(4, 2, 3));
  EXPECT_EQ(m.positions[4], m.positions[0]);
  // Texture coordinates on some corners only are dropped, and no vertex is split for them.
  const ObjMesh partial = read_obj_buffer(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 2 4 3\n", "p.obj", &info);
  EXPECT_TRUE(info.texcoords_ignored);
  EXPECT_TRUE(partial.texcoords.empty());
  EXPECT_EQ(partial.positions.size(), 4u);
}

TEST(ObjReader, ExampleTorusHasTextureCoordinatesAndSmoothNormals) {
  ObjInfo info;
  const ObjMesh m = read_obj(test::data_dir() / "scenes/torus.obj", &info);
  EXPECT_EQ(m.triangles.size(), 64u * 32u * 2u);
  ASSERT_EQ(m.texcoords.size(), m.positions.size());
  ASSERT_EQ(m.normals.size(), m.positions.size());
  EXPECT_EQ(info.split_vertices, 0u);
  for (const glm::dvec2& t : m.texcoords) {
    EXPECT_GE(std::min(t.x, t.y), 0.0);
    EXPECT_LE(std::max(t.x, t.y), 1.0);
  }
}

TEST(ObjReader, UnusedPositionsAreDropped) {
  ObjInfo info;
  const ObjMesh m =
      read_obj_buffer("v 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 4\n", "unused.obj", &info);
  EXPECT_EQ(info.unused_positions, 1u);
  ASSERT_EQ(m.positions.size(), 3u);
  EXPECT_EQ(m.positions[0], glm::dvec3(0, 0, 0));
  EXPECT_EQ(m.triangles[0], glm::uvec3(0, 1, 2));
}

TEST(ObjReader, ExampleSphereIsClosedOutwardAndSmooth) {
  ObjInfo info;
  const ObjMesh m = read_obj(test::data_dir() / "scenes" / "sphere.obj", &info);
  EXPECT_EQ(m.positions.size(), 2562u);
  EXPECT_EQ(m.triangles.size(), 5120u);
  ASSERT_EQ(m.normals.size(), m.positions.size());
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    ASSERT_NEAR(glm::length(m.positions[i]), 1.0, 1e-8);
    ASSERT_NEAR(glm::dot(m.normals[i], m.positions[i]), 1.0, 1e-8);
  }
  for (const glm::uvec3& t : m.triangles) {
    const glm::dvec3 w =
        glm::cross(m.positions[t.y] - m.positions[t.x], m.positions[t.z] - m.positions[t.x]);
    ASSERT_GT(glm::dot(w, m.positions[t.x]), 0.0);
  }
}

TEST(ObjReader, MissingFileNamesThePath) {
  const auto path = test::test_data_dir() / "bad" / "no_such_mesh.obj";
  try {
    read_obj(path);
    FAIL() << "read a missing file";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path.string());
  }
}

struct BadObj {
  const char* file;
  const char* where;    // expected FileError::where()
  const char* message;  // expected fragment of FileError::message()
};

void PrintTo(const BadObj& b, std::ostream* os) { *os << b.file; }

constexpr BadObj kBadObjs[] = {
    {"obj_empty.obj", "", "empty"},
    {"obj_no_faces.obj", "", "no faces"},
    {"obj_index_zero.obj", "line 4", "position index 0 (OBJ indices start at 1"},
    {"obj_index_out_of_range.obj", "line 5", "position index 4 out of range (3 defined so far)"},
    {"obj_negative_index_out_of_range.obj", "line 4",
     "position index -4 out of range (3 defined so far)"},
    {"obj_normal_index_out_of_range.obj", "line 5", "normal index 2 out of range"},
    {"obj_texture_index_out_of_range.obj", "line 5", "texture index 2 out of range"},
    {"obj_not_a_number.obj", "line 2", "'two' is not a number"},
    {"obj_nonfinite.obj", "line 3", "non-finite value 'nan'"},
    {"obj_nonfinite_normal.obj", "line 4", "non-finite value 'inf'"},
    {"obj_too_few_corners.obj", "line 4", "face with 2 corners, expected at least 3"},
    {"obj_malformed_corner.obj", "line 4", "'1/1/1/1' is malformed"},
    {"obj_index_not_integer.obj", "line 4", "index '2.5' is not an integer"},
    {"obj_unknown_statement.obj", "line 4", "unknown statement 'vx'"},
    {"obj_short_vertex.obj", "line 2", "'v' with 2 values, expected x y z"},
    {"obj_zero_normal.obj", "line 4", "zero-length normal"},
    {"obj_short_normal.obj", "line 4", "'vn' with 2 values, expected 3"},
    {"obj_binary.obj", "line 2", "binary data"},
    {"obj_texcoord_not_a_number.obj", "line 4", "'zero' is not a number (texture coordinate)"},
    {"obj_texcoord_too_many.obj", "line 4", "'vt' with 4 values, expected u (optionally v, w)"},
};

class ObjBadInput : public ::testing::TestWithParam<BadObj> {};

TEST_P(ObjBadInput, FailsWithLineAndExpectation) {
  const BadObj& b = GetParam();
  const auto path = test::test_data_dir() / "bad" / b.file;
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  try {
    read_obj(path);
    FAIL() << b.file << " was read without error";
  } catch (const FileError& e) {
    EXPECT_NE(e.file().find(b.file), std::string::npos) << e.what();
    EXPECT_EQ(e.where(), b.where) << e.what();
    EXPECT_NE(e.message().find(b.message), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(ObjCorpus, ObjBadInput, ::testing::ValuesIn(kBadObjs),
                         [](const auto& param_info) {
                           std::string n = param_info.param.file;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

TEST(ObjBadInput, EveryObjFileInTheCorpusIsListed) {
  std::set<std::string> listed, present;
  for (const BadObj& b : kBadObjs) EXPECT_TRUE(listed.insert(b.file).second) << b.file;
  for (const auto& entry : std::filesystem::directory_iterator(test::test_data_dir() / "bad"))
    if (entry.path().extension() == ".obj") present.insert(entry.path().filename().string());
  EXPECT_EQ(present, listed);
}

}  // namespace
}  // namespace speclink

namespace speclink {
namespace {

TEST(ObjReader, HugeAndTinyNormalsNormalizeWithoutOverflow) {
  // |(1e308, 1e308, 1e308)| overflows to inf and (1e-320, 0, 0) squares to 0: both must still
  // give unit normals along their direction.
  const ObjMesh m = read_obj_buffer(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 1e308 1e308 1e308\nvn 1e-320 0 0\nvn 0 0 1\n"
      "f 1//1 2//2 3//3\n",
      "extreme.obj");
  ASSERT_EQ(m.normals.size(), 3u);
  const double s = 1.0 / std::sqrt(3.0);
  EXPECT_NEAR(glm::length(m.normals[0] - glm::dvec3(s, s, s)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(m.normals[1] - glm::dvec3(1, 0, 0)), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(m.normals[2] - glm::dvec3(0, 0, 1)), 0.0, 1e-12);
}

}  // namespace
}  // namespace speclink
