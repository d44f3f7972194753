// The option registry: every option of the program is stated once, beside the struct that holds
// it, by a function found by argument-dependent lookup,
//
//   template <typename V>
//   void VisitOptions(V& v, HashGridConfig* c) {
//     v.Number("levels", &c->levels, 1, 32, "resolution levels L");
//     ...
//   }
//
// that names each field with its key, its range (numbers) or choices (strings) and a one-line
// help. The default is the field's initial value in the struct. Visitors then read and write JSON
// (pipeline/config.cc), list the options for `nerf options`, the command-line flags and docs/OPTIONS.md's
// table (ListOptions), and check values (CheckOptionValues, which each struct's Check() calls before
// the rules that tie several fields together). The calls a visitor takes:
//
//   v.Number(key, &field, lo, hi, help)       any arithmetic field; the closed range [lo, hi]
//   v.Flag(key, &field, help)                 bool
//   v.Choice(key, &field, {"a", "b"}, help)   std::string, one of the choices
//   v.Text(key, &field, help)                 std::string, any text (a path: the subcommands' files)
//   v.Object(key, [&](auto& nested) { VisitOptions(nested, &c->part); })   a nested JSON object
#ifndef NERF_CORE_OPTIONS_H_
#define NERF_CORE_OPTIONS_H_

#include <cmath>
#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

#include "util/error.h"

namespace nerf {

// "a", "a or b", "a, b or c".
inline std::string Alternatives(const std::vector<std::string>& choices) {
  std::string out;
  for (size_t k = 0; k < choices.size(); ++k) {
    out += (k == 0 ? "" : k + 1 == choices.size() ? " or " : ", ") + choices[k];
  }
  return out;
}

// A number as a person writes it: whole numbers in full, others with six significant digits.
inline std::string FormatOptionNumber(double x) {
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char text[64];
  if (x == std::round(x) && std::abs(x) < 1e15) {
    std::snprintf(text, sizeof(text), "%.0f", x);
  } else {
    std::snprintf(text, sizeof(text), "%g", x);
  }
  return text;
}

// "parent.key", or "key" at the top.
inline std::string OptionPath(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

// Throws InputError("path: x is out of range [lo, hi]") unless lo <= x <= hi (NaN never is).
inline void CheckOptionRange(const std::string& path, double x, double lo, double hi) {
  if (!(x >= lo && x <= hi)) {
    throw InputError(StrCat(path, ": ", FormatOptionNumber(x), " is out of range [", FormatOptionNumber(lo), ", ",
                            FormatOptionNumber(hi), "]"));
  }
}

// One option as `nerf options` and docs/OPTIONS.md list it.
struct OptionInfo {
  enum class Kind { kNumber, kInteger, kFlag, kChoice, kText };
  std::string key;  // full path, e.g. fast.grid.levels
  Kind kind = Kind::kNumber;
  std::string default_value;
  double lo = 0, hi = 0;             // numbers
  std::vector<std::string> choices;  // choices
  std::string help;
  // "[1, 32]", "true or false", "auto, on or off".
  std::string Values() const {
    switch (kind) {
      case Kind::kNumber: return StrCat("[", FormatOptionNumber(lo), ", ", FormatOptionNumber(hi), "]");
      case Kind::kInteger: return StrCat("integer in [", FormatOptionNumber(lo), ", ", FormatOptionNumber(hi), "]");
      case Kind::kFlag: return "true or false";
      case Kind::kChoice: return Alternatives(choices);
      case Kind::kText: return "text";
    }
    return "";
  }
};

// Collects OptionInfo from a struct's VisitOptions; defaults are the values it visits.
class OptionLister {
 public:
  explicit OptionLister(std::vector<OptionInfo>* out, std::string path = "") : out_(out), path_(std::move(path)) {}
  template <typename T>
  void Number(const char* key, T* value, double lo, double hi, const char* help) {
    static_assert(std::is_arithmetic_v<T>);
    OptionInfo info = Info(key, help);
    info.kind = std::is_integral_v<T> ? OptionInfo::Kind::kInteger : OptionInfo::Kind::kNumber;
    info.default_value = FormatOptionNumber(static_cast<double>(*value));
    info.lo = lo;
    info.hi = hi;
    out_->push_back(info);
  }
  void Flag(const char* key, bool* value, const char* help) {
    OptionInfo info = Info(key, help);
    info.kind = OptionInfo::Kind::kFlag;
    info.default_value = *value ? "true" : "false";
    out_->push_back(info);
  }
  void Choice(const char* key, std::string* value, const std::vector<std::string>& choices, const char* help) {
    OptionInfo info = Info(key, help);
    info.kind = OptionInfo::Kind::kChoice;
    info.default_value = *value;
    info.choices = choices;
    out_->push_back(info);
  }
  void Text(const char* key, std::string* value, const char* help) {
    OptionInfo info = Info(key, help);
    info.kind = OptionInfo::Kind::kText;
    info.default_value = *value;
    out_->push_back(info);
  }
  template <typename F>
  void Object(const char* key, F&& visit) {
    OptionLister nested(out_, OptionPath(path_, key));
    visit(nested);
  }

 private:
  OptionInfo Info(const char* key, const char* help) const {
    OptionInfo info;
    info.key = OptionPath(path_, key);
    info.help = help;
    return info;
  }
  std::vector<OptionInfo>* out_;
  std::string path_;
};

// Throws InputError("path.key: <problem>") for the first value outside its range or choices.
class OptionValueChecker {
 public:
  explicit OptionValueChecker(std::string path = "") : path_(std::move(path)) {}
  template <typename T>
  void Number(const char* key, T* value, double lo, double hi, const char*) {
    CheckOptionRange(OptionPath(path_, key), static_cast<double>(*value), lo, hi);
  }
  void Flag(const char*, bool*, const char*) {}
  void Text(const char*, std::string*, const char*) {}
  void Choice(const char* key, std::string* value, const std::vector<std::string>& choices, const char*) {
    for (const std::string& choice : choices) {
      if (*value == choice) return;
    }
    throw InputError(StrCat(OptionPath(path_, key), ": expected ", Alternatives(choices), ", got '", *value, "'"));
  }
  template <typename F>
  void Object(const char* key, F&& visit) {
    OptionValueChecker nested(OptionPath(path_, key));
    visit(nested);
  }

 private:
  std::string path_;
};

// Every option of `options` (a struct with VisitOptions), its defaults read from `options`.
template <typename Options>
std::vector<OptionInfo> ListOptions(Options options) {
  std::vector<OptionInfo> out;
  OptionLister lister(&out);
  VisitOptions(lister, &options);
  return out;
}

// The range and choice rules of every option of `options`; throws InputError naming the option.
template <typename Options>
void CheckOptionValues(Options options) {
  OptionValueChecker checker;
  VisitOptions(checker, &options);
}

}  // namespace nerf

#endif  // NERF_CORE_OPTIONS_H_
