// libFuzzer target for scene files: any input must either load into a committed World or throw a
// speclink::Error (FileError naming the JSON pointer); never crash, hang or throw anything else.
//
// Relative "file" references resolve in a private temp folder that holds small stand-ins for
// the bundled geometry (an octahedron sphere.obj, 300-point sphere clouds with and without
// normals, a one-scan bun.conf), so mesh and cloud objects load in milliseconds. Inputs whose
// "file" values contain a '/' are skipped: they could name anything on the machine (the 362k
// point bunny takes 20 s, /dev/zero never ends), which tests the file system, not the loader.
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "speclink/core/error.h"
#include "speclink/scene/scene_file.h"

namespace {

std::filesystem::path make_base_dir() {
  const std::filesystem::path tmp =
      std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
  const std::filesystem::path dir = tmp / ("speclink-scene-fuzz-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "sphere.obj") << "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
                                       "vn 1 0 0\nvn -1 0 0\nvn 0 1 0\nvn 0 -1 0\nvn 0 0 1\n"
                                       "vn 0 0 -1\n"
                                       "f 1//1 3//3 5//5\nf 3//3 2//2 5//5\nf 2//2 4//4 5//5\n"
                                       "f 4//4 1//1 5//5\nf 3//3 1//1 6//6\nf 2//2 3//3 6//6\n"
                                       "f 4//4 2//2 6//6\nf 1//1 4//4 6//6\n";
  constexpr int kPoints = 300;  // a Fibonacci sphere, radius 1, centre (0, 0, 1)
  std::ofstream plain(dir / "sphere-cloud.ply"), normals(dir / "sphere-cloud-normals.ply");
  plain << "ply\nformat ascii 1.0\nelement vertex " << kPoints
        << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  normals << "ply\nformat ascii 1.0\nelement vertex " << kPoints
          << "\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\n"
             "property float ny\nproperty float nz\nend_header\n";
  for (int i = 0; i < kPoints; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / kPoints, r = std::sqrt(1.0 - z * z);
    const double phi = 2.399963229728653 * i;
    const double x = r * std::cos(phi), y = r * std::sin(phi);
    plain << x << ' ' << y << ' ' << z + 1.0 << '\n';
    normals << x << ' ' << y << ' ' << z + 1.0 << ' ' << x << ' ' << y << ' ' << z << '\n';
  }
  std::ofstream(dir / "bun.conf") << "camera 0 0 0 0 0 0 1\nbmesh sphere-cloud.ply 0 0 0 0 0 0 1\n";
  static const std::filesystem::path cleanup = dir;
  std::atexit([] {
    std::error_code ec;
    std::filesystem::remove_all(cleanup, ec);
  });
  return dir;
}

// True if some "file" value (at any depth, duplicates included) names a path outside the
// folder. Not valid JSON: false, and the loader reports the syntax error itself.
bool names_outside_file(std::string_view text) {
  bool outside = false, after_file_key = false;
  const nlohmann::json::parser_callback_t callback = [&](int, nlohmann::json::parse_event_t event,
                                                         nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (event == E::key) {
      after_file_key = parsed.is_string() && parsed.get_ref<const std::string&>() == "file";
    } else if (event == E::value && after_file_key) {
      if (parsed.is_string()) {
        const std::string& v = parsed.get_ref<const std::string&>();
        outside = outside || v.find('/') != std::string::npos || v == "..";
      }
      after_file_key = false;
    } else if (event == E::object_start || event == E::array_start) {
      after_file_key = false;
    }
    return true;
  };
  (void)nlohmann::json::parse(text.begin(), text.end(), callback, /*allow_exceptions=*/false);
  return outside;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::filesystem::path base = make_base_dir();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (names_outside_file(text)) return 0;
  try {
    const speclink::LoadedScene s = speclink::load_scene_string(text, base, "fuzz.json");
    if (s.log.empty()) std::abort();  // one line per object and a summary
  } catch (const speclink::Error&) {  // FileError included
  }
  return 0;
}
