// The names of an enum's values, in one table per enum, for printing and for parsing them back:
// the CLI, the scene files, the logs and the Python module all use these.
//
// Give an enum its table beside its definition:
//
//   template <>
//   struct EnumNames<SolverKind> {
//     static constexpr std::array<EnumName<SolverKind>, 2> kValues{{{SolverKind::kGd, "gd"},
//                                                                  {SolverKind::kLm, "lm"}}};
//   };
//
// then to_string(kind) names a value ("invalid" for a value outside the table: a cast from a
// bad integer), parse_enum<SolverKind>("lm") reads a name back (nullopt for any other text),
// and enum_choices<SolverKind>() lists the names ("gd|lm") for usage texts and error messages.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace speclink {

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

// Specialized per enum, with a `static constexpr std::array<EnumName<E>, N> kValues`.
template <class E>
struct EnumNames;

template <class E>
concept NamedEnum = requires {
  EnumNames<E>::kValues;
};

template <NamedEnum E>
constexpr std::string_view to_string(E value) {
  for (const EnumName<E>& e : EnumNames<E>::kValues)
    if (e.value == value) return e.name;
  return "invalid";
}

template <NamedEnum E>
constexpr std::optional<E> parse_enum(std::string_view name) {
  for (const EnumName<E>& e : EnumNames<E>::kValues)
    if (e.name == name) return e.value;
  return std::nullopt;
}

// The names in the table's order, joined by `separator`.
template <NamedEnum E>
std::string enum_choices(std::string_view separator = "|") {
  std::string out;
  for (const EnumName<E>& e : EnumNames<E>::kValues) {
    if (!out.empty()) out += separator;
    out += e.name;
  }
  return out;
}

}  // namespace speclink
