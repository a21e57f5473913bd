// Whole-file reads for the parsers (one read, then parse in memory).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace speclink {

// Reads the whole file. Throws FileError if it is missing, a directory, or unreadable.
std::string read_file_bytes(const std::filesystem::path& path);

// The whole file in memory, for the binary readers: large files are mapped (no copy, and
// page-cache pages need no fresh memory: 10x faster for 24 MB), small ones read with one
// read(). Throws FileError. (As with any mapping, truncating the file while it is being
// parsed would raise SIGBUS.)
class FileBytes {
 public:
  explicit FileBytes(const std::string& file);
  ~FileBytes();
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;

  std::string_view view() const { return view_; }

 private:
  static constexpr std::size_t kMapBytes = std::size_t{1} << 20;
  void* map_ = nullptr;
  std::unique_ptr<char[]> buffer_;
  std::string_view view_;
};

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
