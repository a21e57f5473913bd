// Locations of the bundled data and the CLI binary, fixed at configure time.
#pragma once

#include <filesystem>

namespace speclink::test {

std::filesystem::path data_dir();       // <repo>/data
std::filesystem::path test_data_dir();  // <repo>/tests/data
std::filesystem::path cli_path();       // build/bin/speclink
// A fresh, empty directory under the system temp dir, unique to the calling test.
std::filesystem::path scratch_dir();

}  // namespace speclink::test
