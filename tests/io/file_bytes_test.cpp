// Whole-file reads and atomic writes (io/file_bytes.h): exact bytes whether read or mapped, the
// errors a user sees, and writes that leave either the old file or the new one, never a partial
// file or a stray temporary.
#include "speclink/io/file_bytes.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "speclink/core/error.h"
#include "test_paths.h"

namespace speclink {
namespace {

namespace fs = std::filesystem;

void write_raw(const fs::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f << bytes;
}

std::string read_raw(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

// Everything in dir but the files named.
std::vector<std::string> others(const fs::path& dir, const std::vector<std::string>& named) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (std::find(named.begin(), named.end(), name) == named.end()) out.push_back(name);
  }
  return out;
}

std::string random_bytes(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::string s(n, '\0');
  for (char& c : s) c = char(rng());
  return s;
}

TEST(FileBytes, SmallAndMappedFilesReadExactly) {
  const fs::path dir = test::scratch_dir();
  // Below and above the size from which files are mapped (1 MiB), and empty.
  for (const std::size_t n : {std::size_t(0), std::size_t(1000), std::size_t(3) << 20}) {
    SCOPED_TRACE(n);
    const std::string bytes = random_bytes(n, unsigned(n));
    write_raw(dir / "f.bin", bytes);
    const FileBytes file(dir / "f.bin");
    EXPECT_EQ(file.view(), bytes);
  }
}

TEST(FileBytes, MissingFilesAndDirectoriesAreFileErrors) {
  const fs::path dir = test::scratch_dir();
  try {
    FileBytes file(dir / "absent.ply");
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), (dir / "absent.ply").string());
    EXPECT_EQ(e.message(), "no such file");
  }
  try {
    FileBytes file(dir);
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.message(), "is a directory, expected a file");
  }
}

TEST(AtomicFile, CommitReplacesTheFileAndLeavesNothingElse) {
  const fs::path dir = test::scratch_dir();
  const fs::path target = dir / "out.txt";
  write_raw(target, "old");
  write_text_atomically(target, "new contents\n");
  EXPECT_EQ(read_raw(target), "new contents\n");
  EXPECT_EQ(others(dir, {"out.txt"}), std::vector<std::string>{});
  struct stat st {};
  ASSERT_EQ(::stat(target.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
  // Through the file descriptor, as write_ply writes.
  {
    AtomicFile file(target);
    ASSERT_GE(file.fd(), 0);
    ASSERT_EQ(::write(file.fd(), "fd", 2), 2);
    EXPECT_EQ(read_raw(target), "new contents\n");  // not yet
    file.commit();
  }
  EXPECT_EQ(read_raw(target), "fd");
  EXPECT_EQ(others(dir, {"out.txt"}), std::vector<std::string>{});
}

TEST(AtomicFile, AFailedWriteLeavesTheOldFileAndNoTemporary) {
  const fs::path dir = test::scratch_dir();
  const fs::path target = dir / "out.txt";
  write_raw(target, "keep me");
  // Abandoned before commit.
  {
    AtomicFile file(target);
    ASSERT_EQ(::write(file.fd(), "partial", 7), 7);
  }
  EXPECT_EQ(read_raw(target), "keep me");
  EXPECT_EQ(others(dir, {"out.txt"}), std::vector<std::string>{});
  // The writer throws half way.
  EXPECT_THROW(write_atomically(target,
                                [](const fs::path& temp) {
                                  write_raw(temp, "partial");
                                  throw std::runtime_error("disk full");
                                }),
               std::runtime_error);
  EXPECT_EQ(read_raw(target), "keep me");
  EXPECT_EQ(others(dir, {"out.txt"}), std::vector<std::string>{});
  // The rename fails: a directory (not empty) is where the file should go.
  const fs::path blocked = dir / "blocked";
  fs::create_directories(blocked / "inside");
  try {
    write_text_atomically(blocked, "x");
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), blocked.string());
    EXPECT_EQ(e.message().rfind("cannot write (", 0), 0u) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(blocked / "inside"));
  EXPECT_EQ(others(dir, {"out.txt", "blocked"}), std::vector<std::string>{});
  // A pipe where the file should go stays a pipe (a rename would replace it, as it would a
  // device such as /dev/full).
  const fs::path fifo = dir / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    write_text_atomically(fifo, "x");
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_NE(e.message().find("not a regular file"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_fifo(fifo));
  EXPECT_EQ(others(dir, {"out.txt", "blocked", "pipe"}), std::vector<std::string>{});
  // No directory to write in.
  try {
    write_text_atomically(dir / "none" / "out.txt", "x");
    FAIL() << "expected a FileError";
  } catch (const FileError& e) {
    EXPECT_NE(e.message().find("does not exist"), std::string::npos) << e.what();
  }
}

TEST(AtomicFile, WritersOfOneFileAtOnceDoNotCollide) {
  const fs::path dir = test::scratch_dir();
  const fs::path target = dir / "out.txt";
  AtomicFile a(target), b(target);
  EXPECT_NE(a.temp(), b.temp());
  ASSERT_EQ(::write(a.fd(), "a", 1), 1);
  ASSERT_EQ(::write(b.fd(), "b", 1), 1);
  a.commit();
  EXPECT_EQ(read_raw(target), "a");
  b.commit();
  EXPECT_EQ(read_raw(target), "b");
  EXPECT_EQ(others(dir, {"out.txt"}), std::vector<std::string>{});
}

}  // namespace
}  // namespace speclink
