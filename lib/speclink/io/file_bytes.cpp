#include "speclink/io/file_bytes.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <string>
#include <system_error>
#include <utility>

#include "speclink/core/error.h"

namespace speclink {

namespace {

std::string errno_text(int error) { return std::generic_category().message(error); }

constexpr std::size_t kMapBytes = std::size_t{1} << 20;

}  // namespace

FileBytes::FileBytes(const std::filesystem::path& path) {
  const std::string file = path.string();
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    const int error = errno;
    if (error == ENOENT) throw FileError(file, "", "no such file");
    throw FileError(file, "", "cannot open: " + errno_text(error));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const int error = errno;
    const bool dir = S_ISDIR(st.st_mode);
    ::close(fd);
    if (dir) throw FileError(file, "", "is a directory, expected a file");
    throw FileError(file, "", "cannot read: " + errno_text(error != 0 ? error : EINVAL));
  }
  const std::size_t size = static_cast<std::size_t>(st.st_size);
  if (size >= kMapBytes) {
    void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (map != MAP_FAILED) {
      ::close(fd);
      map_ = map;
      view_ = std::string_view(static_cast<const char*>(map), size);
      return;
    }
  }
  buffer_ = std::make_unique_for_overwrite<char[]>(size);
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::read(fd, buffer_.get() + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int error = errno;
      ::close(fd);
      throw FileError(file, at_byte(done), "read failed: " + errno_text(error));
    }
    if (n == 0) break;  // the file shrank meanwhile
    done += static_cast<std::size_t>(n);
  }
  ::close(fd);
  view_ = std::string_view(buffer_.get(), done);
}

FileBytes::~FileBytes() {
  if (map_) ::munmap(map_, view_.size());
}

AtomicFile::AtomicFile(const std::filesystem::path& path) : file_(path.string()) {
  const std::filesystem::path dir = path.parent_path();
  std::error_code ec;
  if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
    throw FileError(file_, "", "directory " + dir.string() + " does not exist");
  // A rename over a device, pipe or socket would replace it with a file.
  const std::filesystem::file_status st = std::filesystem::symlink_status(path, ec);
  if (std::filesystem::exists(st) && !std::filesystem::is_regular_file(st) &&
      !std::filesystem::is_symlink(st) && !std::filesystem::is_directory(st))
    throw FileError(file_, "", "exists and is not a regular file (a device, pipe or socket)");
  temp_ = file_ + ".tmp-XXXXXX";
  fd_ = ::mkstemp(temp_.data());
  if (fd_ < 0) throw FileError(file_, "", "cannot write (" + errno_text(errno) + ")");
  ::fchmod(fd_, 0644);
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (fd_ >= 0) ::close(fd_);
  ::unlink(temp_.c_str());
}

void AtomicFile::commit() {
  const int fd = std::exchange(fd_, -1);
  if (fd >= 0 && ::close(fd) != 0)
    throw FileError(file_, "", "cannot write (" + errno_text(errno) + ")");
  if (::rename(temp_.c_str(), file_.c_str()) != 0)
    throw FileError(file_, "", "cannot write (" + errno_text(errno) + ")");
  committed_ = true;
}

void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& temp)>& write) {
  AtomicFile file(path);
  write(file.temp());
  file.commit();
}

void write_text_atomically(const std::filesystem::path& path, std::string_view text) {
  write_atomically(path, [&](const std::filesystem::path& temp) {
    errno = 0;
    std::ofstream f(temp, std::ios::binary | std::ios::trunc);
    if (f) f.write(text.data(), std::streamsize(text.size()));
    if (f) f.flush();
    if (!f) {
      const int error = errno ? errno : EIO;
      throw FileError(path.string(), "", "cannot write (" + errno_text(error) + ")");
    }
  });
}

std::string_view next_line(std::string_view text, std::size_t& pos) {
  const std::size_t start = pos;
  const std::size_t end = text.find('\n', start);
  std::size_t stop = end == std::string_view::npos ? text.size() : end;
  pos = end == std::string_view::npos ? text.size() : end + 1;
  if (stop > start && text[stop - 1] == '\r') --stop;
  return text.substr(start, stop - start);
}

void split_tokens(std::string_view line, std::vector<std::string_view>& out, bool commas) {
  out.clear();
  auto separator = [commas](char c) { return is_space(c) || (commas && c == ','); };
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && separator(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !separator(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
}

std::vector<std::string_view> split_tokens(std::string_view line) {
  std::vector<std::string_view> out;
  split_tokens(line, out);
  return out;
}

bool parse_double(std::string_view token, double& value) {
  if (token.empty()) return false;
  const char* first = token.data();
  const char* last = token.data() + token.size();
  if (*first == '+') ++first;  // from_chars rejects a leading '+'
  const auto [ptr, ec] = std::from_chars(first, last, value);
  if (ec == std::errc::result_out_of_range) return false;
  return ec == std::errc() && ptr == last;
}

}  // namespace speclink
