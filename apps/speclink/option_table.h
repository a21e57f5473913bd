// A subcommand's options, each defined once: its name, its value's placeholder, its help, its
// parser and the field it sets, whose value before parsing is the default the help states.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "cli.h"
#include "speclink/core/enum_names.h"
#include "speclink/io/cloud_io.h"

namespace speclink::cli {

class OptionTable {
 public:
  // Help texts are one paragraph each, wrapped by usage(); "{default}" in one is replaced by the
  // default (the target's value when usage() runs), "{choices}" by a choice's names.

  // --name VALUE, a whole number in [lo, hi].
  void integer(std::string_view name, std::string_view value, int* target, long lo, long hi,
               std::string_view help);
  void integer(std::string_view name, std::string_view value, std::uint64_t* target, long lo,
               long hi, std::string_view help);
  // --name VALUE, a finite number in [lo, hi], or a positive one.
  void number(std::string_view name, std::string_view value, double* target, double lo, double hi,
              std::string_view help);
  void positive(std::string_view name, std::string_view value, double* target,
                std::string_view help);
  // --name NAME, one of an enum's names (core/enum_names.h).
  template <NamedEnum E>
  void choice(std::string_view name, E* target, std::string_view help) {
    add(
        name, enum_choices<E>(), help,
        [name = std::string(name), target](const std::string& s) {
          *target = parse_choice<E>(name, s);
        },
        [target] { return std::string(to_string(*target)); });
  }
  // --name VALUE, kept as given. required: shown without brackets in the synopsis (the command
  // checks that it was given).
  void text(std::string_view name, std::string_view value, std::string* target,
            std::string_view help, bool required = false);
  // --name, which sets *target to `set`.
  void flag(std::string_view name, bool* target, std::string_view help, bool set = true);
  // Anything else: parse the given text; show_default states the default.
  void add(std::string_view name, std::string value, std::string_view help,
           std::function<void(const std::string&)> parse,
           std::function<std::string()> show_default);

  // The option added last is shown without brackets in the synopsis (the command checks that
  // it was given).
  void require_previous() { options_.back().required = true; }
  // The option added last shares the previous one's brackets in the synopsis, after
  // `separator`: "[--a A --b B]" for options that go together, "[--a A | --b B]" for either.
  void join_previous(std::string_view separator = " ") {
    options_.back().joined = std::string(separator);
  }

  // Reads every option of the table that args holds and removes it (UsageError for a bad
  // value, naming the option).
  void parse(Args& args) const;
  // "usage: speclink COMMAND HEAD [--a A] [--b B] ...", wrapped, then the description and one
  // paragraph per option.
  std::string usage(std::string_view command, std::string_view head,
                    std::string_view description) const;

  // One of E's names; UsageError naming `option` and the choices otherwise.
  template <NamedEnum E>
  static E parse_choice(std::string_view option, const std::string& text) {
    if (const std::optional<E> v = parse_enum<E>(text)) return *v;
    throw UsageError(std::string(option) + ": '" + text + "' is not " + or_list(enum_choices<E>()));
  }
  // "a|b|c" -> "a, b or c".
  static std::string or_list(std::string_view choices);

 private:
  struct Option {
    std::string name, value, help;
    std::function<void(const std::string&)> parse;  // null for a flag
    std::function<std::string()> show_default;
    bool* flag = nullptr;
    bool flag_set = true;
    bool required = false;
    std::string joined;  // non-empty: in the previous option's brackets, after this
  };
  std::vector<Option> options_;
};

// --columns NAMES into read.columns (io/xyz.h's column names), for the commands that read clouds.
void add_columns_option(OptionTable& table, ReadOptions& read, std::string_view help);

}  // namespace speclink::cli
