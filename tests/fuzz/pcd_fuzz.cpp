// libFuzzer target for the PCD path: speclink's header/body checks, then PCL's reader.
// PCL reads only from files, so each input goes through a file in a private temp folder.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>

#include "speclink/core/error.h"
#include "speclink/io/pcd.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The input's file, removed when the process exits.
  struct TempFile {
    std::filesystem::path path;
    ~TempFile() {
      std::error_code ec;
      std::filesystem::remove(path, ec);
    }
  };
  static const TempFile temp{[] {
    const std::filesystem::path base =
        std::filesystem::exists("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    return base / ("speclink-pcd-fuzz-" + std::to_string(::getpid()) + ".pcd");
  }()};
  const std::filesystem::path& file = temp.path;
  speclink::ReadOptions options;
  options.max_points = 1 << 20;
  try {
    // Cheap checks in memory first; only inputs that pass them reach PCL.
    speclink::check_pcd({reinterpret_cast<const char*>(data), size}, "fuzz.pcd", options);
    if (std::FILE* f = std::fopen(file.c_str(), "wb")) {
      std::fwrite(data, 1, size, f);
      std::fclose(f);
    }
    (void)speclink::read_pcd(file, options);
  } catch (const speclink::Error&) {
  }
  return 0;
}
