#include "option_table.h"

#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "speclink/io/xyz.h"

namespace speclink::cli {
namespace {

constexpr std::size_t kWidth = 96;  // columns of the usage text
constexpr std::size_t kHelpColumn = 14;

// `text`'s words after `first` (already on the line), wrapped at kWidth with `indent` spaces.
void wrap(std::string& out, std::string line, std::string_view text, std::size_t indent) {
  std::istringstream words{std::string(text)};
  bool fresh = true;  // nothing of `text` on the line yet
  for (std::string word; words >> word;) {
    const bool blank = line.find_first_not_of(' ') == std::string::npos;
    if (!blank && line.size() + 1 + word.size() > kWidth) {
      out += line + "\n";
      line = std::string(indent, ' ');
    } else if (!blank && !(fresh && line.back() == ' ')) {
      line += ' ';
    }
    line += word;
    fresh = false;
  }
  out += line + "\n";
}

std::string replace_all(std::string s, std::string_view key, std::string_view value) {
  for (std::size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + value.size()))
    s.replace(at, key.size(), value);
  return s;
}

}  // namespace

std::string OptionTable::or_list(std::string_view choices) {
  std::string out(choices);
  const std::size_t last = out.rfind('|');
  if (last != std::string::npos) out.replace(last, 1, " or ");
  return replace_all(out, "|", ", ");
}

void OptionTable::add(std::string_view name, std::string value, std::string_view help,
                      std::function<void(const std::string&)> parse,
                      std::function<std::string()> show_default) {
  options_.push_back({std::string(name), std::move(value), std::string(help), std::move(parse),
                      std::move(show_default)});
}

void OptionTable::integer(std::string_view name, std::string_view value, int* target, long lo,
                          long hi, std::string_view help) {
  add(
      name, std::string(value), help,
      [name = std::string(name), target, lo, hi](const std::string& s) {
        *target = int(parse_int(name, s, lo, hi));
      },
      [target] { return std::to_string(*target); });
}

void OptionTable::integer(std::string_view name, std::string_view value, std::uint64_t* target,
                          long lo, long hi, std::string_view help) {
  add(
      name, std::string(value), help,
      [name = std::string(name), target, lo, hi](const std::string& s) {
        *target = std::uint64_t(parse_int(name, s, lo, hi));
      },
      [target] { return std::to_string(*target); });
}

void OptionTable::number(std::string_view name, std::string_view value, double* target, double lo,
                         double hi, std::string_view help) {
  add(
      name, std::string(value), help,
      [name = std::string(name), target, lo, hi](const std::string& s) {
        *target = parse_number_in(name, s, lo, hi);
      },
      [target] { return format_number(*target); });
}

void OptionTable::positive(std::string_view name, std::string_view value, double* target,
                           std::string_view help) {
  add(
      name, std::string(value), help,
      [name = std::string(name), target](const std::string& s) {
        *target = parse_positive(name, s);
      },
      [target] { return format_number(*target); });
}

void OptionTable::text(std::string_view name, std::string_view value, std::string* target,
                       std::string_view help, bool required) {
  add(
      name, std::string(value), help, [target](const std::string& s) { *target = s; },
      [target] { return *target; });
  options_.back().required = required;
}

void OptionTable::flag(std::string_view name, bool* target, std::string_view help, bool set) {
  Option o{std::string(name), "", std::string(help), nullptr, nullptr};
  o.flag = target;
  o.flag_set = set;
  options_.push_back(std::move(o));
}

void OptionTable::parse(Args& args) const {
  // Flags first, so that `--out --force` is an option without its value, not a file "--force".
  for (const Option& o : options_)
    if (o.flag && args.flag(o.name)) *o.flag = o.flag_set;
  for (const Option& o : options_)
    if (!o.flag && args.has_option(o.name)) o.parse(args.option(o.name));
}

std::string OptionTable::usage(std::string_view command, std::string_view head,
                               std::string_view description) const {
  std::string out;
  std::string line = "usage: speclink " + std::string(command);
  const std::size_t indent = line.size() + 1;
  std::string items(head);
  for (const Option& o : options_) {
    // One item per option, its spaces kept together while wrapping.
    std::string item = o.name + (o.value.empty() ? "" : "\x1f" + o.value);
    if (!o.joined.empty() && items.ends_with(']')) {
      std::string separator = o.joined;
      for (char& ch : separator)
        if (ch == ' ') ch = '\x1f';
      items.pop_back();
      items += separator + item + "]";
      continue;
    }
    if (!o.required) item = "[" + item + "]";
    items += (items.empty() ? "" : " ") + item;
  }
  std::string synopsis;
  wrap(synopsis, line + " ", items, indent);
  out += replace_all(synopsis, "\x1f", " ");
  wrap(out, "  ", description, 2);
  for (const Option& o : options_) {
    std::string help = o.help;
    if (o.show_default) help = replace_all(help, "{default}", o.show_default());
    help = replace_all(help, "{choices}", or_list(o.value));
    std::string first = "  " + o.name;
    first += first.size() + 1 < kHelpColumn ? std::string(kHelpColumn - first.size(), ' ') : "  ";
    wrap(out, first, help, kHelpColumn);
  }
  return out;
}

void add_columns_option(OptionTable& table, ReadOptions& read, std::string_view help) {
  table.add(
      "--columns", "NAMES", help,
      [&read](const std::string& s) {
        try {
          read.columns = parse_column_names(s);
        } catch (const std::invalid_argument& e) {
          throw UsageError(std::string("--columns: ") + e.what());
        }
      },
      [] { return std::string(); });
}

}  // namespace speclink::cli
