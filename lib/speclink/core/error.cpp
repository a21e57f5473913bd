#include "speclink/core/error.h"

namespace speclink {

std::string file_message(const std::string& file, const std::string& where,
                         const std::string& what) {
  std::string s = file;
  if (!where.empty()) s += ": " + where;
  s += ": " + what;
  return s;
}

FileError::FileError(std::string file, std::string where, std::string message)
    : Error(file_message(file, where, message)),
      file_(std::move(file)),
      where_(std::move(where)),
      message_(std::move(message)) {}

std::string at_line(std::uint64_t line) { return "line " + std::to_string(line); }
std::string at_byte(std::uint64_t offset) { return "byte " + std::to_string(offset); }

std::string grouped(std::uint64_t n) {
  const std::string digits = std::to_string(n);
  std::string out;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
    out += digits[i];
  }
  return out;
}

}  // namespace speclink
