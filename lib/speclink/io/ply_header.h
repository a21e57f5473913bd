// The PLY header (its elements and properties) and the helpers the PLY sources share. Private
// to lib/speclink/io: ply_header.cpp parses it, ply.cpp reads the body, ply_write.cpp writes.
#pragma once

#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "speclink/cloud/point_cloud.h"
#include "speclink/io/cloud_io.h"

namespace speclink::ply_detail {

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kFloat32;  // the item type of a list
  ScalarType count_type = ScalarType::kUInt8;
  bool is_list = false;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::uint64_t line = 0;  // header line of the `element` keyword
  std::vector<PlyProperty> properties;
  bool has_list = false;
  std::size_t min_row_bytes = 0;  // binary bytes of a row whose lists are all empty

  const PlyProperty* find(std::string_view property) const {
    for (const PlyProperty& p : properties)
      if (p.name == property) return &p;
    return nullptr;
  }
};

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  bool cyberware = false;
  std::optional<std::uint64_t> num_cols, num_rows;
  std::size_t body_offset = 0;        // first byte after end_header's line end
  std::uint64_t end_header_line = 0;  // the body's first line is the next one
  // Header lines with an unknown keyword, skipped: the first few (line, keyword), and how many.
  std::vector<std::pair<std::uint64_t, std::string>> unknown_lines;
  std::uint64_t unknown_count = 0;
};

// The header of `bytes` (the whole file); FileError naming `file` and the line where it is
// malformed.
PlyHeader parse_header(std::string_view bytes, const std::string& file);

// Spaces within a line ('\n' ends rows and header lines).
inline bool is_blank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

inline bool is_integer(ScalarType type) {
  return type != ScalarType::kFloat32 && type != ScalarType::kFloat64;
}

// "1 value", "3 values".
std::string values_text(std::uint64_t n);

// A token quoted for an error message, shortened and with unprintable bytes escaped.
std::string quote_token(std::string_view token);

template <class T>
T byteswapped(T value) {
  if constexpr (sizeof(T) == 1) {
    return value;
  } else {
    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    U u;
    std::memcpy(&u, &value, sizeof u);
    if constexpr (sizeof(T) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(T) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(T) == 8) u = __builtin_bswap64(u);
    std::memcpy(&value, &u, sizeof u);
    return value;
  }
}

}  // namespace speclink::ply_detail
