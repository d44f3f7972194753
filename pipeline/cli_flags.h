// Command-line flags from the option registry (nerf/core/options.h): a visitor that adds one CLI11
// flag per option of a subcommand's args struct (pipeline/command_options.h), bound to its field,
// with the option's help, range or choices and default. The subcommand then marks what is required
// and adds the checks that are about files (CLI::ExistingFile) on the flags by name.
#ifndef PIPELINE_CLI_FLAGS_H_
#define PIPELINE_CLI_FLAGS_H_

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "nerf/core/options.h"

namespace nerf {

// The flag of option `key`: --key with '-' for '_' (sift_size -> --sift-size).
inline std::string FlagName(const std::string& key) {
  std::string flag = "--" + key;
  for (char& c : flag) c = c == '_' ? '-' : c;
  return flag;
}

// Accepts numbers in [lo, hi] (integers only, where `integer`); refuses others as
// "expected an integer in [1000, 20000000], got 5", which CLI11 prefixes with the flag.
inline CLI::Validator RangeValidator(double lo, double hi, bool integer) {
  const std::string range = StrCat("[", FormatOptionNumber(lo), ", ", FormatOptionNumber(hi), "]");
  const std::string kind = integer ? "an integer" : "a number";
  return CLI::Validator(
      [lo, hi, integer, range, kind](std::string& text) -> std::string {
        char* end = nullptr;
        const double x = std::strtod(text.c_str(), &end);
        const bool parsed = end != text.c_str() && *end == '\0';
        if (parsed && x >= lo && x <= hi && (!integer || x == std::floor(x))) return "";
        return StrCat("expected ", kind, " in ", range, ", got ", text);
      },
      StrCat(integer ? "INT" : "NUMBER", " in ", range));
}

class FlagAdder {
 public:
  // `names`: spellings other than FlagName(key), such as {"out", "-o,--out"} or a positional
  // argument's bare name {"images", "images"}.
  explicit FlagAdder(CLI::App* app, std::map<std::string, std::string> names = {})
      : app_(app), names_(std::move(names)) {}
  template <typename T>
  void Number(const char* key, T* value, double lo, double hi, const char* help) {
    static_assert(std::is_arithmetic_v<T>);
    app_->add_option(Name(key), *value,
                     StrCat(help, " (default ", FormatOptionNumber(static_cast<double>(*value)), ")"))
        ->check(RangeValidator(lo, hi, std::is_integral_v<T>));
  }
  void Flag(const char* key, bool* value, const char* help) { app_->add_flag(Name(key), *value, help); }
  void Choice(const char* key, std::string* value, const std::vector<std::string>& choices, const char* help) {
    app_->add_option(Name(key), *value, value->empty() ? std::string(help) : StrCat(help, " (default ", *value, ")"))
        ->check(CLI::IsMember(choices));
  }
  void Text(const char* key, std::string* value, const char* help) {
    app_->add_option(Name(key), *value, value->empty() ? std::string(help) : StrCat(help, " (default ", *value, ")"));
  }

 private:
  std::string Name(const char* key) const {
    const auto it = names_.find(key);
    return it == names_.end() ? FlagName(key) : it->second;
  }
  CLI::App* app_;
  std::map<std::string, std::string> names_;
};

// Adds the flags of `args` (a struct with VisitOptions) to `app`.
template <typename Args>
void AddRegistryFlags(CLI::App* app, Args* args, std::map<std::string, std::string> names = {}) {
  FlagAdder adder(app, std::move(names));
  VisitOptions(adder, args);
}

}  // namespace nerf

#endif  // PIPELINE_CLI_FLAGS_H_
