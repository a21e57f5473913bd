// Locations of the bundled data and the CLI binary, fixed at configure time, and the tests'
// scratch folders.
#pragma once

#include <filesystem>

namespace speclink::test {

std::filesystem::path source_dir();     // <repo>
std::filesystem::path data_dir();       // <repo>/data
std::filesystem::path test_data_dir();  // <repo>/tests/data
std::filesystem::path cli_path();       // build/bin/speclink
// The calling test's scratch folder, empty when first asked for (the same folder for the rest
// of the test): <tmp>/speclink-test-<pid>-XXXXXX/<Suite>.<Name>, so unique per process and per
// test, and two runs of the suite on one machine never share one. Removed when the test passes;
// kept (and named on stdout) when it fails. The process's folder goes once it is empty.
std::filesystem::path scratch_dir();

}  // namespace speclink::test
