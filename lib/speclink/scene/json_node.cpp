#include "speclink/scene/json_node.h"

#include <set>

namespace speclink::scene_json {

std::filesystem::path resolve(const Node& file_node, const std::filesystem::path& base) {
  const std::string name = file_node.string();
  if (name.empty()) file_node.fail("expected a file name, got an empty string");
  std::filesystem::path p(name);
  if (p.is_relative()) p = base / p;
  return p.lexically_normal();
}

std::string pointer_token(std::string_view key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}

std::string show(const Json& j) {
  std::string s = j.dump();
  if (s.size() > 48) s = s.substr(0, 45) + "...";
  return s;
}

std::string type_name(const Json& j) {
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_boolean()) return "a boolean";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "null";
}

Json parse_json(std::string_view text, const std::string& file) {
  struct Frame {
    bool is_object;
    std::set<std::string> keys;
    std::string key;  // object: the current key
    long index = -1;  // array: the current element
  };
  std::vector<Frame> stack;
  auto pointer = [&stack]() {
    std::string p;
    for (const Frame& f : stack) {
      if (f.is_object && !f.key.empty())
        p += "/" + pointer_token(f.key);
      else if (!f.is_object && f.index >= 0)
        p += "/" + std::to_string(f.index);
    }
    return p;
  };
  auto element_starts = [&stack]() {
    if (!stack.empty() && !stack.back().is_object) ++stack.back().index;
  };
  const Json::parser_callback_t callback = [&](int, Json::parse_event_t event, Json& parsed) {
    using E = Json::parse_event_t;
    switch (event) {
      case E::object_start:
        element_starts();
        stack.push_back({true, {}, {}, -1});
        break;
      case E::array_start:
        element_starts();
        stack.push_back({false, {}, {}, -1});
        break;
      case E::object_end:
      case E::array_end:
        if (!stack.empty()) stack.pop_back();
        break;
      case E::key: {
        Frame& f = stack.back();
        const std::string key = parsed.get<std::string>();
        f.key = key;
        if (!f.keys.insert(key).second)
          throw FileError(file, pointer(), "duplicate key '" + key + "'");
        break;
      }
      case E::value:
        element_starts();
        break;
    }
    return true;
  };
  try {
    return Json::parse(text.begin(), text.end(), callback);
  } catch (const Json::out_of_range& e) {
    // Number overflow ("1e999"): nlohmann gives no position; find the literal it quotes.
    std::string what = e.what();
    if (const std::size_t bracket = what.find("] "); bracket != std::string::npos)
      what = what.substr(bracket + 2);
    std::string where;
    const std::size_t q0 = what.find('\''), q1 = what.rfind('\'');
    if (q0 != std::string::npos && q1 > q0) {
      const std::size_t at = text.find(what.substr(q0 + 1, q1 - q0 - 1));
      if (at != std::string_view::npos)
        where = at_line(1 + std::count(text.begin(), text.begin() + at, '\n'));
    }
    throw FileError(file, where, "invalid JSON: " + what);
  } catch (const Json::parse_error& e) {
    const std::size_t byte = std::min<std::size_t>(e.byte ? e.byte - 1 : 0, text.size());
    const std::size_t line = 1 + std::count(text.begin(), text.begin() + byte, '\n');
    std::string what = e.what();
    // "[json.exception.parse_error.101] parse error at line 3, column 5: syntax error ..."
    if (const std::size_t colon = what.find(": "); colon != std::string::npos)
      what = what.substr(colon + 2);
    throw FileError(file, at_line(line), "invalid JSON: " + what);
  }
}

}  // namespace speclink::scene_json
