#include "test_paths.h"

#include <gtest/gtest.h>

namespace speclink::test {

std::filesystem::path data_dir() { return SPECLINK_DATA_DIR; }
std::filesystem::path test_data_dir() { return SPECLINK_TEST_DATA_DIR; }
std::filesystem::path cli_path() { return SPECLINK_CLI; }

std::filesystem::path scratch_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = "speclink-test";
  if (info) name += std::string("-") + info->test_suite_name() + "-" + info->name();
  for (char& c : name)
    if (c == '/') c = '_';
  std::filesystem::path dir = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace speclink::test
