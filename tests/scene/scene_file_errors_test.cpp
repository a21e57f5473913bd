// Scene files parsed from strings: missing files name the path tried, the environment's kinds,
// and every bad scene of the table names its JSON path (FileError: file, where, message).
#include "speclink/scene/scene_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "scene/scene_test_util.h"
#include "speclink/core/error.h"

namespace speclink {
namespace {

using test::log_mentions;
using test::scenes_dir;

TEST(SceneFile, MissingFilesNameThePathTried) {
  const auto path = scenes_dir() / "no-such-scene.json";
  try {
    load_scene(path);
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), path.string());
  }
  try {
    load_scene_string(R"({"materials": {"m": {"type": "mirror"}},
      "objects": [{"type": "cloud", "material": "m", "file": "sub/none.ply"}]})",
                      "/tmp/base", "s.json");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "s.json");
    EXPECT_EQ(e.where(), "/objects/0/file");
    EXPECT_NE(e.message().find("/tmp/base/sub/none.ply"), std::string::npos) << e.what();
    EXPECT_NE(e.message().find("no such file"), std::string::npos) << e.what();
  }
}

struct BadScene {
  const char* name;
  std::string json;
  const char* where;    // FileError::where(): the JSON pointer (or "line N")
  const char* message;  // fragment of FileError::message()
};

void PrintTo(const BadScene& b, std::ostream* os) { *os << b.name; }

// One object in a scene with materials "glass", "steel" and "white".
std::string with_object(const std::string& object, const std::string& extra = "") {
  return R"({"materials": {"glass": {"type": "dielectric", "ior": 1.5},
                           "steel": {"type": "mirror"}, "white": {"type": "diffuse"}},
             "objects": [)" +
         object + "]" + extra + "}";
}
std::string sphere(const std::string& extra) {
  return with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1],
                         "radius": 1)" +
                     extra + "}");
}
const std::string kMaterials = R"("materials": {"m": {"type": "mirror"}})";
const std::string kOneSphere =
    R"("objects": [{"type": "sphere", "material": "m", "center": [0, 0, 0], "radius": 1}])";

const std::vector<BadScene>& bad_scenes() {
  static const std::vector<BadScene> scenes = {
      {"syntax", "{\n  \"objects\": [\n  }", "line 3", "invalid JSON"},
      {"not_an_object", "[]", "/", "expected an object, got an array"},
      {"no_objects", "{" + kMaterials + "}", "/", "missing key 'objects'"},
      {"empty_objects", R"({"objects": []})", "/objects", "expected at least one object"},
      {"unknown_top_key", "{" + kMaterials + ", " + kOneSphere + R"(, "lihgts": []})", "/lihgts",
       "unknown key 'lihgts', expected one of: description, materials, objects"},
      {"duplicate_key",
       R"({"materials": {"m": {"type": "mirror"}, "m": {"type": "diffuse"}},)" + kOneSphere + "}",
       "/materials/m", "duplicate key 'm'"},
      {"negative_radius",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1],
                       "radius": -1})"),
       "/objects/0/radius", "expected a positive number, got -1"},
      {"huge_number", "{\n\"objects\": [{\"type\": \"sphere\", \"radius\": 1e999}]}", "line 2",
       "invalid JSON: number overflow parsing '1e999'"},
      {"radius_string", with_object(R"({"type": "sphere", "material": "glass",
                                        "center": [0, 0, 1], "radius": "1"})"),
       "/objects/0/radius", "expected a number, got \"1\""},
      {"center_two_numbers", with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 1], "radius": 1})"),
       "/objects/0/center", "expected an array of 3 numbers, got [0,1]"},
      {"missing_radius",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1]})"), "/objects/0",
       "missing key 'radius'"},
      {"typo_key", sphere(R"(, "radus": 2)"), "/objects/0/radus", "unknown key 'radus'"},
      {"type_typo", with_object(R"({"type": "sphear", "material": "glass"})"), "/objects/0/type",
       "expected one of 'sphere', 'quad'"},
      {"unknown_material", with_object(R"({"type": "sphere", "material": "gold",
                                           "center": [0, 0, 1], "radius": 1})"),
       "/objects/0/material", "unknown material 'gold', expected 'glass', 'steel', 'white'"},
      {"duplicate_name",
       with_object(R"({"name": "a", "type": "sphere", "material": "glass", "center": [0, 0, 1],
                       "radius": 1},
                      {"name": "a", "type": "sphere", "material": "glass", "center": [0, 0, 5],
                       "radius": 1})"),
       "/objects/1/name", "duplicate object name 'a'"},
      {"zero_axis", with_object(R"({"type": "cylinder", "material": "steel", "center": [0, 0, 0],
                                    "axis": [0, 0, 0], "radius": 1, "half_height": 1})"),
       "/objects/0/axis", "expected a non-zero direction"},
      {"zero_half_height",
       with_object(R"({"type": "cylinder", "material": "steel", "center": [0, 0, 0],
                       "axis": [0, 0, 1], "radius": 1, "half_height": 0})"),
       "/objects/0/half_height", "expected a positive number, got 0"},
      {"disk_zero_normal", with_object(R"({"type": "disk", "material": "white",
                                           "center": [0, 0, 0], "normal": [0, 0, 0],
                                           "radius": 1})"),
       "/objects/0/normal", "non-zero direction"},
      {"quad_both_forms", with_object(R"({"type": "quad", "material": "white",
                                          "center": [0, 0, 0], "size": [1, 1],
                                          "corner": [0, 0, 0], "e1": [1, 0, 0],
                                          "e2": [0, 1, 0]})"),
       "/objects/0", "either corner, e1, e2 or center, size"},
      {"quad_parallel_edges", with_object(R"({"type": "quad", "material": "white",
                                              "corner": [0, 0, 0], "e1": [1, 0, 0],
                                              "e2": [2, 0, 0]})"),
       "/objects/0/e2", "parallel"},
      {"plane_negative_size", with_object(R"({"type": "plane", "material": "white",
                                              "center": [0, 0, 0], "size": [1, -1]})"),
       "/objects/0/size", "expected two positive numbers"},
      {"singular_scale", sphere(R"(, "transform": {"scale": [1, 0, 1]})"),
       "/objects/0/transform/scale", "expected non-zero scale factors"},
      {"singular_matrix",
       sphere(R"(, "transform": {"matrix": [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0],
                                            [0, 0, 0, 1]]})"),
       "/objects/0/transform", "the transform is singular"},
      {"projective_matrix",
       sphere(R"(, "transform": {"matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                            [0, 0, 1, 1]]})"),
       "/objects/0/transform/matrix", "last row [0, 0, 0, 1]"},
      {"rotate_zero_axis",
       sphere(R"(, "transform": {"rotate": {"axis": [0, 0, 0], "degrees": 10}})"),
       "/objects/0/transform/rotate/axis", "non-zero direction"},
      {"rotate_missing_degrees", sphere(R"(, "transform": {"rotate": {"axis": [0, 0, 1]}})"),
       "/objects/0/transform/rotate", "missing key 'degrees'"},
      {"transform_typo", sphere(R"(, "transform": {"translation": [0, 0, 1]})"),
       "/objects/0/transform/translation", "unknown key 'translation'"},
      {"ior_zero",
       R"({"materials": {"glass": {"type": "dielectric", "ior": 0}},)" + kOneSphere + "}",
       "/materials/glass/ior", "expected a positive number, got 0"},
      {"ior_on_mirror",
       R"({"materials": {"m": {"type": "mirror", "ior": 1.5}},)" + kOneSphere + "}",
       "/materials/m/ior", "'ior' applies only to dielectric materials"},
      {"material_without_type", R"({"materials": {"m": {"albedo": 0.5}},)" + kOneSphere + "}",
       "/materials/m", "missing key 'type'"},
      {"albedo_above_one",
       R"({"materials": {"m": {"type": "diffuse", "albedo": [0.5, 1.5, 0]}},)" + kOneSphere + "}",
       "/materials/m/albedo", "expected values in [0, 1]"},
      {"mesh_missing_file",
       with_object(R"({"type": "mesh", "material": "glass", "file": "nope.obj"})"),
       "/objects/0/file", "no such file"},
      {"mesh_unknown_format",
       with_object(R"({"type": "mesh", "material": "glass", "file": "sphere.stl"})"),
       "/objects/0/file", "unknown mesh format '.stl', expected .obj or .ply"},
      {"mesh_bad_obj", with_object(R"({"type": "mesh", "material": "glass",
                               "file": "../../tests/data/bad/obj_index_zero.obj"})"),
       "/objects/0/file", "obj_index_zero.obj: line 4: face corner '0'"},
      {"mesh_ply_without_faces",
       with_object(R"({"type": "mesh", "material": "glass", "file": "sphere-cloud.ply"})"),
       "/objects/0/file", "the PLY file has no faces"},
      {"mesh_smooth_not_bool", with_object(R"({"type": "mesh", "material": "glass",
                                               "file": "sphere.obj", "smooth": 1})"),
       "/objects/0/smooth", "expected true or false"},
      {"cloud_source_file_without_normals",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"source": "file"}})"),
       "/objects/0/normals/source", "'sphere-cloud.ply' has no normals"},
      {"cloud_orient_sensor_without_sensor",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"orient": "sensor"}})"),
       "/objects/0/normals/orient", "has no sensor poses"},
      {"cloud_viewpoint_without_orient",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"viewpoint": [0, 0, 0]}})"),
       "/objects/0/normals/viewpoint", "needs \"orient\": \"viewpoint\""},
      {"cloud_orient_viewpoint_without_point",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"orient": "viewpoint"}})"),
       "/objects/0/normals", "missing key 'viewpoint'"},
      {"cloud_method_with_file_normals",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "normals": {"source": "file", "method": "pca"}})"),
       "/objects/0/normals/method", "only when normals are estimated"},
      {"cloud_k_two", with_object(R"({"type": "cloud", "material": "glass",
                                      "file": "sphere-cloud.ply", "normals": {"k": 2}})"),
       "/objects/0/normals/k", "expected 0 (automatic) or at least 3, got 2"},
      {"cloud_k_fraction", with_object(R"({"type": "cloud", "material": "glass",
                                           "file": "sphere-cloud.ply", "normals": {"k": 8.5}})"),
       "/objects/0/normals/k", "expected an integer in 0..65535"},
      {"cloud_bad_method", with_object(R"({"type": "cloud", "material": "glass",
                                           "file": "sphere-cloud.ply",
                                           "normals": {"method": "svd"}})"),
       "/objects/0/normals/method", "expected one of 'pca', 'jet', got 'svd'"},
      {"cloud_radius_scale_zero",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "splats": {"radius_scale": 0}})"),
       "/objects/0/splats/radius_scale", "expected a positive number, got 0"},
      {"cloud_crop_inverted",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "crop": {"min": [0, 0, 0], "max": [1, -1, 1]}})"),
       "/objects/0/crop/max", "expected max > min in every coordinate, got -1 <= 0 in y"},
      {"cloud_crop_empty",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "crop": {"min": [5, 5, 5], "max": [6, 6, 6]}})"),
       "/objects/0/crop", "keeps 0 of the 20000 points of 'sphere-cloud.ply'"},
      {"cloud_crop_typo",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "crop": {"min": [0, 0, 0], "maximum": [1, 1, 1]}})"),
       "/objects/0/crop/maximum", "unknown key 'maximum', expected one of: min, max"},
      {"cloud_fill_holes_depth",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "fill_holes": {"depth": 3}})"),
       "/objects/0/fill_holes/depth", "expected 0 (automatic) or a depth in 5..10, got 3"},
      {"cloud_fill_holes_gap",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "fill_holes": {"gap": 0.1}})"),
       "/objects/0/fill_holes/gap", "expected a gap in [0.5, 100], got 0.1"},
      {"cloud_fill_holes_not_bool",
       with_object(R"({"type": "cloud", "material": "glass", "file": "sphere-cloud.ply",
                       "fill_holes": "yes"})"),
       "/objects/0/fill_holes", "expected true or false, got \"yes\""},
      {"cloud_missing_file",
       with_object(R"({"type": "cloud", "material": "glass", "file": "none.pcd"})"),
       "/objects/0/file", "no such file"},
      {"normal_map_on_sphere", sphere(R"(, "normal_map": {"type": "gaussian"})"),
       "/objects/0/normal_map", "unknown key 'normal_map'"},
      {"normal_map_type_typo",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gauss"}})"),
       "/objects/0/normal_map/type", "expected one of 'gaussian', 'fractal', 'image'"},
      {"normal_map_not_object",
       with_object(R"({"type": "plane", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": "bumps.png"})"),
       "/objects/0/normal_map", "expected an object, got a string"},
      {"normal_map_zero_amplitude",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "amplitude": 0}})"),
       "/objects/0/normal_map/amplitude", "expected an amplitude in (0, 1], got 0"},
      {"normal_map_wide_bumps",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "scale": 0.5}})"),
       "/objects/0/normal_map/scale", "expected a scale in (0, 0.25], got 0.5"},
      {"normal_map_count_fraction",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "count": 2.5}})"),
       "/objects/0/normal_map/count", "expected an integer in 1..4096, got 2.5"},
      {"normal_map_negative_seed",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "seed": -1}})"),
       "/objects/0/normal_map/seed", "expected an integer in 0..9007199254740991, got -1"},
      {"normal_map_octaves",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "octaves": 13}})"),
       "/objects/0/normal_map/octaves", "expected an integer in 1..12, got 13"},
      {"normal_map_fine_lattice",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "scale": 0.001}})"),
       "/objects/0/normal_map/scale", "expected a scale in [1/256, 1], got 0.001"},
      {"normal_map_count_on_fractal",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "fractal", "count": 3}})"),
       "/objects/0/normal_map/count", "unknown key 'count', expected one of: type, seed, octaves"},
      {"normal_map_bad_repeat",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "gaussian", "repeat": [2, -1]}})"),
       "/objects/0/normal_map/repeat", "expected a number or [rs, rt], each in (0, 1e6]"},
      {"normal_map_image_without_file",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image"}})"),
       "/objects/0/normal_map", "missing key 'file'"},
      {"normal_map_image_missing",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image", "file": "nope.png"}})"),
       "/objects/0/normal_map/file", "nope.png: no such file"},
      {"normal_map_image_not_an_image",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image", "file": "glass-sphere.json"}})"),
       "/objects/0/normal_map/file", "not a PNG or OpenEXR image"},
      {"normal_map_image_strength",
       with_object(R"({"type": "quad", "material": "steel", "center": [0, 0, 0], "size": [1, 1],
                       "normal_map": {"type": "image", "file": "x.png", "strength": 0}})"),
       "/objects/0/normal_map/strength", "expected a strength in (0, 100], got 0"},
      {"normal_map_mesh_without_texcoords",
       with_object(R"({"type": "mesh", "material": "steel", "file": "sphere.obj",
                       "normal_map": {"type": "gaussian"}})"),
       "/objects/0/normal_map",
       "'sphere.obj' has no texture coordinates (vt on every face corner)"},
      {"light_negative",
       with_object(R"({"type": "sphere", "material": "glass",
                                         "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "point", "position": [0, 0, 5],
                                                     "intensity": [1, -1, 1]}])"),
       "/lights/0/intensity", "expected values in [0, 1e+12]"},
      {"light_typo",
       with_object(R"({"type": "sphere", "material": "glass",
                                     "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "point", "position": [0, 0, 5],
                                                 "color": 1}])"),
       "/lights/0/color", "unknown key 'color'"},
      {"light_zero_radius",
       with_object(R"({"type": "sphere", "material": "glass",
                                            "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "sphere", "center": [0, 0, 5],
                                                        "radius": 0}])"),
       "/lights/0/radius", "expected a positive number, got 0"},
      {"light_beyond_range",
       with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 0, 1], "radius": 1})",
                   R"(, "lights": [{"type": "point", "position": [0, 0, 1e25]}])"),
       "/lights/0/position", "expected coordinates within +-1e15"},
      {"camera_beyond_range",
       with_object(R"({"type": "sphere", "material": "glass",
                                              "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -1e20, 1], "look_at": [0, 0, 0]})"),
       "/camera/eye", "expected coordinates within +-1e15"},
      {"scaled_beyond_range",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1],
                       "radius": 1, "transform": {"scale": 1e14, "translate": [0, 0, 9.5e14]}})"),
       "/objects/0", "reaches beyond +-1e15"},
      {"camera_width_zero",
       with_object(R"({"type": "sphere", "material": "glass",
                                            "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -5, 1], "look_at": [0, 0, 0], "width": 0})"),
       "/camera/width", "expected an integer in 1..16384, got 0"},
      {"camera_height_huge",
       with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -5, 1], "look_at": [0, 0, 0], "height": 20000})"),
       "/camera/height", "expected an integer in 1..16384, got 20000"},
      {"camera_fov",
       with_object(R"({"type": "sphere", "material": "glass",
                                     "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, -5, 1], "look_at": [0, 0, 0], "fov": 180})"),
       "/camera/fov", "expected a vertical field of view in (0, 180)"},
      {"camera_eye_is_target",
       with_object(R"({"type": "sphere", "material": "glass",
                                               "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [1, 1, 1],
                                                          "look_at": [1, 1, 1]})"),
       "/camera", "eye and look_at coincide"},
      {"camera_up_parallel",
       with_object(R"({"type": "sphere", "material": "glass",
                                             "center": [0, 0, 1], "radius": 1})",
                   R"(, "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0],
                                                        "up": [0, 0, 1]})"),
       "/camera/up", "up is parallel to the view direction"},
      {"environment_type",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "sky"})"),
       "/environment/type", "expected one of 'constant', 'gradient', 'map', got 'sky'"},
      {"environment_negative",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "constant", "radiance": [1, -1, 1]})"),
       "/environment/radiance", "expected values in [0, 1e+12]"},
      {"environment_typo",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "gradient", "zenith": 1, "horizon": 1,
                                        "groud": 0})"),
       "/environment/groud", "unknown key 'groud'"},
      {"environment_map_scale",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": {"type": "map", "file": "sky.exr", "scale": 0})"),
       "/environment/scale", "expected a scale in (0, 1e12]"},
      {"environment_not_object",
       with_object(R"({"type": "sphere", "material": "glass", "center": [0, 0, 1], "radius": 1})",
                   R"(, "environment": 1)"),
       "/environment", "expected an object, got a number"},
  };
  return scenes;
}

TEST(SceneFile, EnvironmentKinds) {
  const auto load_env = [](const std::string& env) {
    return load_scene_string(
        with_object(R"({"type": "sphere", "material": "white", "center": [0, 0, 1],
                        "radius": 1})",
                    R"(, "environment": )" + env),
        "/tmp/base", "s.json");
  };
  const LoadedScene c = load_env(R"({"type": "constant", "radiance": [1, 2, 3]})");
  ASSERT_TRUE(c.environment);
  EXPECT_EQ(c.environment->radiance, glm::dvec3(1, 2, 3));
  EXPECT_TRUE(log_mentions(c, "constant sky"));
  const LoadedScene g = load_env(R"({"type": "gradient", "zenith": [0.2, 0.3, 0.9],
                                      "horizon": 1})");
  ASSERT_TRUE(g.environment);
  EXPECT_EQ(g.environment->kind, EnvironmentSpec::Kind::kGradient);
  EXPECT_EQ(g.environment->zenith, glm::dvec3(0.2, 0.3, 0.9));
  EXPECT_EQ(g.environment->ground, glm::dvec3(1.0));  // the horizon's by default
  const LoadedScene m = load_env(R"({"type": "map", "file": "maps/sky.exr", "scale": 2,
                                      "rotate": 90, "sampling": "uniform"})");
  ASSERT_TRUE(m.environment);
  EXPECT_EQ(m.environment->kind, EnvironmentSpec::Kind::kMap);
  EXPECT_EQ(m.environment->file, std::filesystem::path("/tmp/base/maps/sky.exr"));
  EXPECT_EQ(m.environment->scale, 2.0);
  EXPECT_EQ(m.environment->rotate_deg, 90.0);
  EXPECT_EQ(m.environment->sampling, EnvironmentSpec::Sampling::kUniform);
  EXPECT_EQ(m.environment->scene_file, "s.json");
  EXPECT_EQ(m.environment->file_key, "/environment/file");
  EXPECT_FALSE(load_scene_string(with_object(R"({"type": "sphere", "material": "white",
                                                 "center": [0, 0, 1], "radius": 1})"),
                                 "/tmp/base")
                   .environment);
}

class SceneFileBad : public ::testing::TestWithParam<BadScene> {};

TEST_P(SceneFileBad, NamesTheJsonPath) {
  const BadScene& b = GetParam();
  try {
    load_scene_string(b.json, scenes_dir(), "scene.json");
    FAIL() << b.name << " loaded without error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "scene.json") << e.what();
    EXPECT_EQ(e.where(), b.where) << e.what();
    EXPECT_NE(e.message().find(b.message), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Table, SceneFileBad, ::testing::ValuesIn(bad_scenes()),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

TEST(SceneFile, ErrorTextReadsFilePathMessage) {
  try {
    load_scene_string(bad_scenes()[6].json, scenes_dir(), "scene.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "scene.json: /objects/0/radius: expected a positive number, got -1");
  }
}

}  // namespace
}  // namespace speclink
