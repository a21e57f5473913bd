// Errors raised at the library's boundaries (files, scene JSON, command-line arguments).
// Hot paths never throw; they return std::optional or a status enum instead.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace speclink {

// Base of every exception speclink throws.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A problem with an input file. what() reads "FILE: WHERE: WHAT", e.g.
// "bun000.ply: line 12: expected 3 numbers, found 2".
class FileError : public Error {
 public:
  FileError(std::string file, std::string where, std::string message);

  const std::string& file() const { return file_; }
  const std::string& where() const { return where_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_, where_, message_;
};

// "FILE: WHERE: WHAT" (WHERE left out when empty), as FileError::what() reads; also for
// warnings about a file that was read nonetheless.
std::string file_message(const std::string& file, const std::string& where,
                         const std::string& what);

// Position strings for FileError.
std::string at_line(std::uint64_t line);
std::string at_byte(std::uint64_t offset);

// For counts in messages: 40256 -> "40,256".
std::string grouped(std::uint64_t n);

}  // namespace speclink
