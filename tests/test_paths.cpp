#include "test_paths.h"

#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>
#include <system_error>

#include <gtest/gtest.h>
#include <unistd.h>

namespace speclink::test {

std::filesystem::path source_dir() { return SPECLINK_SOURCE_DIR; }
std::filesystem::path data_dir() { return SPECLINK_DATA_DIR; }
std::filesystem::path test_data_dir() { return SPECLINK_TEST_DATA_DIR; }
std::filesystem::path cli_path() { return SPECLINK_CLI; }

namespace {

// The process's folder (made on first use) and the current test's, if it asked for one.
struct Scratch {
  std::mutex mutex;
  std::filesystem::path root;
  std::filesystem::path current;
};

Scratch& scratch() {
  static Scratch s;
  return s;
}

// Removes a passed test's folder when it ends, and the process's folder when the program ends
// if nothing is left in it (the folders of failed tests stay for a look).
class ScratchCleanup : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo& info) override {
    Scratch& s = scratch();
    const std::lock_guard<std::mutex> lock(s.mutex);
    if (s.current.empty()) return;
    if (info.result()->Failed()) {
      std::printf("scratch folder kept: %s\n", s.current.c_str());
    } else {
      std::error_code ec;
      std::filesystem::remove_all(s.current, ec);
    }
    s.current.clear();
  }
  void OnTestProgramEnd(const ::testing::UnitTest&) override {
    Scratch& s = scratch();
    const std::lock_guard<std::mutex> lock(s.mutex);
    std::error_code ec;
    if (!s.root.empty()) std::filesystem::remove(s.root, ec);  // only if empty
  }
};

[[maybe_unused]] const bool kRegistered = [] {
  ::testing::UnitTest::GetInstance()->listeners().Append(new ScratchCleanup);
  return true;
}();

}  // namespace

std::filesystem::path scratch_dir() {
  Scratch& s = scratch();
  const std::lock_guard<std::mutex> lock(s.mutex);
  if (!s.current.empty()) return s.current;
  if (s.root.empty()) {
    std::string pattern = (std::filesystem::temp_directory_path() /
                           ("speclink-test-" + std::to_string(::getpid()) + "-XXXXXX"))
                              .string();
    if (!::mkdtemp(pattern.data()))
      throw std::runtime_error("cannot create a scratch folder like " + pattern);
    s.root = pattern;
  }
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "outside";
  for (char& c : name)
    if (c == '/') c = '_';
  s.current = s.root / name;
  std::filesystem::remove_all(s.current);
  std::filesystem::create_directories(s.current);
  return s.current;
}

}  // namespace speclink::test
