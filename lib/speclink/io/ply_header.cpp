// The PLY header's parser (ply_header.h).
#include "speclink/io/ply_header.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <set>

#include "speclink/core/error.h"

namespace speclink::ply_detail {

namespace {

// The first words of a header line: no line has more than 5, so at most 6 are kept (bounded
// work and memory for a binary "line" of any length).
std::vector<std::string_view> split_words(std::string_view line) {
  constexpr std::size_t kMaxWords = 6;
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size() && words.size() < kMaxWords) {
    while (i < line.size() && is_blank(line[i])) ++i;
    const std::size_t begin = i;
    while (i < line.size() && !is_blank(line[i])) ++i;
    if (i > begin) words.push_back(line.substr(begin, i - begin));
  }
  return words;
}

std::optional<std::uint64_t> parse_count(std::string_view word) {
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(word.data(), word.data() + word.size(), value);
  if (ec != std::errc() || ptr != word.data() + word.size()) return std::nullopt;
  return value;
}

// A keyword as a PLY writer could mean one: printable ASCII, starting with a letter.
bool is_word(std::string_view word) {
  if (word.empty() || !std::isalpha(static_cast<unsigned char>(word[0]))) return false;
  for (char c : word)
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7f)
      return false;
  return true;
}

// Levenshtein distance, for words of a header line (short: bounded by the caller's use).
std::size_t edit_distance(std::string_view a, std::string_view b) {
  if (a.size() > 64 || b.size() > 64) return 64;
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string values_text(std::uint64_t n) {
  return std::to_string(n) + (n == 1 ? " value" : " values");
}

std::string quote_token(std::string_view token) {
  constexpr std::size_t kMax = 32;
  std::string s = "'";
  for (std::size_t i = 0; i < token.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      s += static_cast<char>(c);
    } else {
      static constexpr char kHex[] = "0123456789abcdef";
      s += "\\x";
      s += kHex[c >> 4];
      s += kHex[c & 15];
    }
  }
  if (token.size() > kMax) s += "...";
  return s + "'";
}

PlyHeader parse_header(std::string_view bytes, const std::string& file) {
  PlyHeader header;
  std::uint64_t line_number = 0;
  std::size_t pos = 0;
  auto fail = [&](const std::string& message) {
    throw FileError(file, at_line(line_number), message);
  };
  if (bytes.empty()) {
    line_number = 1;
    fail("empty file (expected a PLY header starting with 'ply')");
  }
  bool have_format = false;
  PlyElement* element = nullptr;
  // Names seen so far (views into `bytes`), for duplicate checks in O(log n).
  std::set<std::string_view> element_names, property_names;
  while (pos < bytes.size()) {
    const std::size_t newline = bytes.find('\n', pos);
    const std::size_t line_end = newline == std::string_view::npos ? bytes.size() : newline;
    const std::string_view line = bytes.substr(pos, line_end - pos);
    pos = newline == std::string_view::npos ? bytes.size() : newline + 1;
    ++line_number;
    const std::vector<std::string_view> words = split_words(line);

    if (line_number == 1) {
      if (words.size() != 1 || words[0] != "ply")
        fail("not a PLY file (expected 'ply' on the first line)");
      continue;
    }
    // A last line without its newline: the file was cut inside the header (whatever the cut
    // left of the line, no end_header follows it).
    if (newline == std::string_view::npos && !(words.size() == 1 && words[0] == "end_header"))
      fail("missing end_header (the file ends inside the header)");
    if (words.empty()) continue;
    const std::string_view keyword = words[0];
    if (keyword == "comment") continue;
    if (keyword == "obj_info") {
      if (words.size() >= 3 && (words[1] == "num_cols" || words[1] == "num_rows")) {
        const std::optional<std::uint64_t> n = parse_count(words[2]);
        if (!n)
          fail("expected a count after 'obj_info " + std::string(words[1]) + "', found " +
               quote_token(words[2]));
        (words[1] == "num_cols" ? header.num_cols : header.num_rows) = *n;
      } else if (words.size() >= 3 && words[1] == "is_cyberware_data") {
        header.cyberware = words[2] == "1";
      }
      continue;
    }
    if (keyword == "format") {
      if (have_format) fail("second 'format' line");
      if (words.size() != 3) fail("expected 'format <encoding> 1.0'");
      if (words[1] == "ascii") {
        header.encoding = PlyEncoding::kAscii;
      } else if (words[1] == "binary_little_endian") {
        header.encoding = PlyEncoding::kBinaryLittleEndian;
      } else if (words[1] == "binary_big_endian") {
        header.encoding = PlyEncoding::kBinaryBigEndian;
      } else {
        fail("unknown format " + quote_token(words[1]) +
             " (expected ascii, binary_little_endian or binary_big_endian)");
      }
      have_format = true;
      continue;
    }
    if (keyword == "element") {
      if (words.size() != 3) fail("expected 'element <name> <count>'");
      const std::optional<std::uint64_t> count = parse_count(words[2]);
      if (!count) fail("expected a non-negative element count, found " + quote_token(words[2]));
      if (!element_names.insert(words[1]).second)
        fail("second element named " + quote_token(words[1]));
      property_names.clear();
      PlyElement& e = header.elements.emplace_back();
      e.name = std::string(words[1]);
      e.count = *count;
      e.line = line_number;
      element = &e;
      continue;
    }
    if (keyword == "property") {
      if (!element) fail("'property' before any 'element'");
      PlyProperty p;
      std::string_view name;
      if (words.size() >= 2 && words[1] == "list") {
        if (words.size() != 5) fail("expected 'property list <count type> <item type> <name>'");
        const std::optional<ScalarType> count_type = parse_ply_type(words[2]);
        const std::optional<ScalarType> item_type = parse_ply_type(words[3]);
        if (!count_type) fail("unknown property type " + quote_token(words[2]));
        if (!item_type) fail("unknown property type " + quote_token(words[3]));
        if (!is_integer(*count_type))
          fail("list count type must be an integer type, found " + quote_token(words[2]));
        p.is_list = true;
        p.count_type = *count_type;
        p.type = *item_type;
        name = words[4];
        element->has_list = true;
        element->min_row_bytes += byte_size(p.count_type);
      } else {
        if (words.size() != 3) fail("expected 'property <type> <name>'");
        const std::optional<ScalarType> type = parse_ply_type(words[1]);
        if (!type) fail("unknown property type " + quote_token(words[1]));
        p.type = *type;
        name = words[2];
        element->min_row_bytes += byte_size(p.type);
      }
      if (!property_names.insert(name).second)
        fail("second property " + quote_token(name) + " in element " + quote_token(element->name));
      p.name = std::string(name);
      element->properties.push_back(std::move(p));
      continue;
    }
    if (keyword == "end_header") {
      if (!have_format) fail("no 'format' line before end_header");
      header.body_offset = pos;
      header.end_header_line = line_number;
      return header;
    }
    const bool looks_like_data =
        std::string_view("0123456789+-.").find(keyword[0]) != std::string_view::npos;
    if (looks_like_data || !is_word(keyword))
      fail("unknown header keyword " + quote_token(keyword) +
           (looks_like_data ? " (is end_header missing?)" : ""));
    // A misspelt element or property line would silently change the layout of the body.
    for (const std::string_view known : {"element", "property"})
      if (edit_distance(keyword, known) <= 2)
        fail("unknown header keyword " + quote_token(keyword) + " (a misspelt '" +
             std::string(known) + "'?)");
    // Another writer's line (a Happy Buddha scan's 'bye'), which PCL skips too: skipped, with
    // a warning.
    if (header.unknown_lines.size() < SourceInfo::kMaxWarnings)
      header.unknown_lines.emplace_back(line_number, std::string(keyword));
    ++header.unknown_count;
  }
  fail("missing end_header (the file ends inside the header)");
  return header;  // not reached
}

}  // namespace speclink::ply_detail
