// Whole files: read in one go for the parsers (then parsed in memory), and written atomically
// (through a temporary file renamed into place), so that a failed write leaves no partial file.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace speclink {

// The whole file in memory: large files are mapped (no copy, and page-cache pages need no fresh
// memory: 10x faster for 24 MB), small ones read with one read(). Throws FileError if it is
// missing ("no such file"), a directory, or unreadable. (As with any mapping, truncating the
// file while it is being parsed would raise SIGBUS.)
class FileBytes {
 public:
  explicit FileBytes(const std::filesystem::path& path);
  ~FileBytes();
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;

  std::string_view view() const { return view_; }

 private:
  void* map_ = nullptr;
  std::unique_ptr<char[]> buffer_;
  std::string_view view_;
};

// A file that replaces `path` atomically: written as a new temporary file beside it
// (`path`.tmp-XXXXXX, mode 0644) and renamed over `path` by commit(), so that a failed write
// leaves no partial file and touches no other file; destroyed uncommitted, it removes the
// temporary file. Throws FileError naming `path` if its directory does not exist, `path` is a
// device, pipe or socket (which the rename would replace), or the temporary file cannot be made,
// written or renamed.
class AtomicFile {
 public:
  explicit AtomicFile(const std::filesystem::path& path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  int fd() const { return fd_; }  // open for writing until commit()
  const std::string& temp() const { return temp_; }
  void commit();

 private:
  std::string file_, temp_;
  int fd_ = -1;
  bool committed_ = false;
};

// `path` written by write(temp), which fills the temporary file by its name, through an
// AtomicFile; rethrows what write throws.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& temp)>& write);
// The same with the bytes of `text`.
void write_text_atomically(const std::filesystem::path& path, std::string_view text);

// Parsing helpers shared by the text formats.
// Splits off the next line (without its '\n' and a trailing '\r'); advances `pos`.
std::string_view next_line(std::string_view text, std::size_t& pos);
// True for ' ', '\t', '\r', '\n', '\v', '\f'.
constexpr bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}
// Splits a line into the tokens between separators (whitespace, and commas when `commas`),
// into `out` (cleared first; its capacity is reused). Empty tokens are skipped.
void split_tokens(std::string_view line, std::vector<std::string_view>& out, bool commas = false);
std::vector<std::string_view> split_tokens(std::string_view line);
// Parses a whole token as a double (accepts nan/inf spellings). False if it is not a number.
bool parse_double(std::string_view token, double& value);

}  // namespace speclink
