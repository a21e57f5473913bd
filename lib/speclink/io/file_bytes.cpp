#include "speclink/io/file_bytes.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <memory>
#include <system_error>

#include "speclink/core/error.h"

namespace speclink {

std::string read_file_bytes(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw FileError(name, "", "no such file");
  if (std::filesystem::is_directory(path, ec))
    throw FileError(name, "", "is a directory, expected a file");
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(name.c_str(), "rb"), &std::fclose);
  if (!f) throw FileError(name, "", std::string("cannot open: ") + std::strerror(errno));
  std::string bytes;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec) bytes.reserve(size);
  char chunk[1 << 16];
  for (;;) {
    const std::size_t got = std::fread(chunk, 1, sizeof chunk, f.get());
    bytes.append(chunk, got);
    if (got < sizeof chunk) break;
  }
  if (std::ferror(f.get())) throw FileError(name, "", "read error");
  return bytes;
}

namespace {
std::string errno_text(int error) { return std::generic_category().message(error); }
}  // namespace

FileBytes::FileBytes(const std::string& file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw FileError(file, "", "cannot open: " + errno_text(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const int error = S_ISDIR(st.st_mode) ? EISDIR : errno != 0 ? errno : EINVAL;
    ::close(fd);
    throw FileError(file, "", "cannot read: " + errno_text(error));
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
