// The scene loader's view of a JSON document: a value with its JSON pointer and file name, whose
// accessors check type and range and fail with a FileError at that pointer
// ("scene.json: /objects/2/radius: expected a positive number, got -1").
// Private to scene/ (nlohmann's headers stay in scene/ sources).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "speclink/core/enum_names.h"
#include "speclink/core/error.h"
#include "speclink/core/format.h"
#include "speclink/geometry/hit_record.h"

namespace speclink::scene_json {

using Json = nlohmann::ordered_json;

// A JSON Pointer token (RFC 6901): '~' -> "~0", '/' -> "~1".
std::string pointer_token(std::string_view key);
// A value for error messages, shortened.
std::string show(const Json& j);
// "a number", "a string", ... for error messages.
std::string type_name(const Json& j);

// Where we are in the document: the scene file's name and the JSON pointer of a value.
class Node {
 public:
  Node(const Json& j, std::string path, const std::string& file)
      : j_(&j), path_(std::move(path)), file_(&file) {}

  const Json& json() const { return *j_; }
  const std::string& path() const { return path_; }

  [[noreturn]] void fail(const std::string& message) const {
    throw FileError(*file_, path_.empty() ? "/" : path_, message);
  }

  bool has(std::string_view key) const { return j_->is_object() && j_->contains(key); }
  Node operator[](std::string_view key) const {
    if (!has(key)) fail("missing key '" + std::string(key) + "'");
    return child(key);
  }
  std::optional<Node> get(std::string_view key) const {
    if (!has(key)) return std::nullopt;
    return child(key);
  }
  std::size_t size() const { return j_->size(); }
  Node operator[](std::size_t i) const {
    return Node((*j_)[i], path_ + "/" + std::to_string(i), *file_);
  }

  // Requires an object whose keys are all in `allowed`.
  void object(std::initializer_list<std::string_view> allowed) const {
    object(std::span<const std::string_view>(allowed.begin(), allowed.size()));
  }
  void object(std::span<const std::string_view> allowed) const {
    if (!j_->is_object()) fail("expected an object, got " + type_name(*j_));
    for (const auto& [key, value] : j_->items()) {
      if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      child(key).fail("unknown key '" + key + "', expected one of: " + list);
    }
  }
  void array() const {
    if (!j_->is_array()) fail("expected an array, got " + type_name(*j_));
  }

  double number() const {
    if (!j_->is_number()) fail("expected a number, got " + show(*j_));
    const double v = j_->get<double>();
    if (!std::isfinite(v)) fail("expected a finite number, got " + show(*j_));
    return v;
  }
  double positive() const {
    const double v = number();
    if (!(v > 0.0)) fail("expected a positive number, got " + show(*j_));
    return v;
  }
  double in_range(double lo, double hi, const char* what) const {
    const double v = number();
    if (!(v >= lo && v <= hi)) fail(std::string("expected ") + what + ", got " + show(*j_));
    return v;
  }
  long long integer(long long lo, long long hi) const {
    if (!j_->is_number_integer())
      fail(strf("expected an integer in %lld..%lld, got %s", lo, hi, show(*j_).c_str()));
    const long long v = j_->get<long long>();
    if (v < lo || v > hi)
      fail(strf("expected an integer in %lld..%lld, got %s", lo, hi, show(*j_).c_str()));
    return v;
  }
  bool boolean() const {
    if (!j_->is_boolean()) fail("expected true or false, got " + show(*j_));
    return j_->get<bool>();
  }
  std::string string() const {
    if (!j_->is_string()) fail("expected a string, got " + show(*j_));
    return j_->get<std::string>();
  }
  // One of `choices`.
  std::string choice(std::initializer_list<std::string_view> choices) const {
    const std::string s = string();
    if (std::find(choices.begin(), choices.end(), s) != choices.end()) return s;
    std::string list;
    for (std::string_view c : choices) list += (list.empty() ? "'" : ", '") + std::string(c) + "'";
    fail("expected one of " + list + ", got '" + s + "'");
  }
  // One of an enum's names (core/enum_names.h), as its value; the same message otherwise.
  template <NamedEnum E>
  E choice() const {
    const std::string s = string();
    if (const std::optional<E> v = parse_enum<E>(s)) return *v;
    std::string list;
    for (const EnumName<E>& e : EnumNames<E>::kValues)
      list += (list.empty() ? "'" : ", '") + std::string(e.name) + "'";
    fail("expected one of " + list + ", got '" + s + "'");
  }
  std::vector<double> numbers(std::size_t n) const {
    if (!j_->is_array() || j_->size() != n)
      fail(strf("expected an array of %zu numbers, got %s", n, show(*j_).c_str()));
    std::vector<double> v(n);
    for (std::size_t i = 0; i < n; ++i) v[i] = (*this)[i].number();
    return v;
  }
  glm::dvec3 vec3() const {
    const std::vector<double> v = numbers(3);
    return {v[0], v[1], v[2]};
  }
  // A point of the scene: three numbers within +-kMaxCoordinate (geometry/hit_record.h).
  glm::dvec3 position() const {
    const glm::dvec3 p = vec3();
    if (!within_coordinate_range(p))
      fail("expected coordinates within " + std::string(kCoordinateRangeText) + ", got " +
           show(*j_));
    return p;
  }
  // A non-zero vector.
  glm::dvec3 direction() const {
    const glm::dvec3 v = vec3();
    if (!(glm::length(v) > 0.0) || !std::isfinite(glm::length(v)))
      fail("expected a non-zero direction, got " + show(*j_));
    return v;
  }
  // [r, g, b] or one number for all three; each in [lo, hi].
  glm::dvec3 colour(double lo, double hi) const {
    glm::dvec3 c;
    if (j_->is_number()) {
      c = glm::dvec3(number());
    } else if (j_->is_array()) {
      c = vec3();
    } else {
      fail("expected a number or [r, g, b], got " + show(*j_));
    }
    for (int i = 0; i < 3; ++i)
      if (!(c[i] >= lo && c[i] <= hi))
        fail(strf("expected values in [%g, %g], got %s", lo, hi, show(*j_).c_str()));
    return c;
  }

 private:
  Node child(std::string_view key) const {
    return Node(j_->at(std::string(key)), path_ + "/" + pointer_token(key), *file_);
  }

  const Json* j_;
  std::string path_;
  const std::string* file_;
};

// A file named by a string node, relative paths against `base` (the scene file's folder).
std::filesystem::path resolve(const Node& file_node, const std::filesystem::path& base);

// Parses JSON, rejecting duplicate keys (with their JSON pointer) and reporting syntax errors by
// line, as FileErrors of `file`.
Json parse_json(std::string_view text, const std::string& file);

}  // namespace speclink::scene_json
