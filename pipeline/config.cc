#include "pipeline/config.h"

#include <algorithm>
#include <limits>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "pipeline/presets.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {
using json = nlohmann::json;

// Reads one JSON object through VisitOptions; errors name "source.key".
class JsonReader {
 public:
  JsonReader(const json& object, std::string where) : object_(object), where_(std::move(where)) {
    if (!object_.is_object()) throw InputError(StrCat(where_, ": expected a JSON object"));
  }
  template <typename T>
  void Number(const char* key, T* value, double lo, double hi, const char*) {
    const json* v = Find(key);
    if (v == nullptr) return;
    if (!v->is_number()) throw InputError(StrCat(Path(key), ": expected a number"));
    const double x = v->get<double>();
    CheckOptionRange(Path(key), x, lo, hi);  // before the cast, which could overflow
    if constexpr (std::is_integral_v<T>) {
      if (x != static_cast<double>(static_cast<int64_t>(x))) {
        throw InputError(StrCat(Path(key), ": expected an integer, got ", x));
      }
    }
    *value = static_cast<T>(x);
  }
  void Choice(const char* key, std::string* value, const std::vector<std::string>& choices, const char*) {
    const json* v = Find(key);
    if (v == nullptr) return;
    if (!v->is_string()) throw InputError(StrCat(Path(key), ": expected a string"));
    const std::string text = v->get<std::string>();
    if (std::find(choices.begin(), choices.end(), text) == choices.end()) {
      throw InputError(StrCat(Path(key), ": expected ", Alternatives(choices), ", got '", text, "'"));
    }
    *value = text;
  }
  void Flag(const char* key, bool* value, const char*) {
    const json* v = Find(key);
    if (v == nullptr) return;
    if (!v->is_boolean()) throw InputError(StrCat(Path(key), ": expected true or false"));
    *value = v->get<bool>();
  }
  template <typename F>
  void Object(const char* key, F&& visit) {
    const json* v = Find(key);
    if (v == nullptr) return;
    JsonReader nested(*v, Path(key));
    visit(nested);
    nested.Finish();
  }
  // Marks `key` as known without reading it (a record, not an option).
  void Skip(const char* key) { seen_.insert(key); }
  void Finish() const {
    for (auto it = object_.begin(); it != object_.end(); ++it) {
      if (!seen_.count(it.key())) throw InputError(StrCat(where_, ": unknown option '", it.key(), "'"));
    }
  }

 private:
  const json* Find(const char* key) {
    seen_.insert(key);
    return object_.contains(key) ? &object_[key] : nullptr;
  }
  std::string Path(const char* key) const { return where_.empty() ? key : StrCat(where_, ".", key); }

  const json& object_;
  std::string where_;
  std::set<std::string> seen_;
};

class JsonWriter {
 public:
  explicit JsonWriter(json* out) : out_(out) {}
  template <typename T>
  void Number(const char* key, T* value, double, double, const char*) { (*out_)[key] = *value; }
  void Choice(const char* key, std::string* value, const std::vector<std::string>&, const char*) {
    (*out_)[key] = *value;
  }
  void Flag(const char* key, bool* value, const char*) { (*out_)[key] = *value; }
  template <typename F>
  void Object(const char* key, F&& visit) {
    json nested = json::object();
    JsonWriter writer(&nested);
    visit(writer);
    (*out_)[key] = nested;
  }

 private:
  json* out_;
};

json PresetsToJson(const std::vector<AppliedPreset>& presets) {
  json out = json::array();
  for (const AppliedPreset& p : presets) out.push_back({{"name", p.name}, {"reason", p.reason}, {"values", p.values}});
  return out;
}

std::vector<AppliedPreset> PresetsFromJson(const json& in, const std::string& source) {
  if (!in.is_array()) throw InputError(StrCat(source, ".presets: expected an array"));
  std::vector<AppliedPreset> out;
  for (const json& p : in) {
    if (!p.is_object() || !p.contains("name") || !p.contains("reason") || !p.contains("values")) {
      throw InputError(StrCat(source, ".presets: expected objects with name, reason and values"));
    }
    out.push_back({p["name"].get<std::string>(), p["reason"].get<std::string>(), p["values"]});
  }
  return out;
}


}  // namespace

void PipelineConfig::Check() const {
  CheckOptionValues(*this);
  if (minutes > 0 && steps > 0) throw InputError("give either minutes or steps, not both");
  fast.Check();
  try {
    nerf.Check();
  } catch (const std::invalid_argument& e) {
    throw InputError(StrCat("nerf: ", e.what()));
  }
  nerf_train.Check();
}

std::vector<OptionInfo> ListConfigOptions() { return ListOptions(PipelineConfig{}); }

// Markdown table cells end at a pipe.
std::string MarkdownCell(std::string text) {
  for (size_t at = text.find('|'); at != std::string::npos; at = text.find('|', at + 2)) text.replace(at, 1, "\\|");
  return text;
}

std::string OptionTableMarkdown() {
  std::string out = "| option | default | values | what it sets | presets |\n| --- | --- | --- | --- | --- |\n";
  for (const OptionInfo& o : ListConfigOptions()) {
    std::string presets;
    for (const std::string& preset : PresetsSetting(o.key)) presets += (presets.empty() ? "" : "; ") + preset;
    out += StrCat("| `", o.key, "` | ", MarkdownCell(o.default_value), " | ", MarkdownCell(o.Values()), " | ",
                  MarkdownCell(o.help), " | ", MarkdownCell(presets), " |\n");
  }
  return out;
}

void ApplyConfigJson(const json& object, const std::string& source, PipelineConfig* config) {
  JsonReader reader(object, source);
  VisitOptions(reader, config);
  reader.Skip("presets");
  reader.Finish();
  if (object.contains("presets")) config->presets = PresetsFromJson(object["presets"], source);
  config->fast.seed = config->seed;
  config->nerf_train.seed = config->seed;
}

void ApplyConfigText(const std::string& text, const std::string& source, PipelineConfig* config) {
  json object;
  try {
    object = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(StrCat(source, ": invalid JSON (", e.what(), ")"));
  }
  ApplyConfigJson(object, source, config);
}

json ConfigToJson(const PipelineConfig& config) {
  json out = json::object();
  JsonWriter writer(&out);
  PipelineConfig copy = config;
  VisitOptions(writer, &copy);
  out["presets"] = PresetsToJson(config.presets);
  return out;
}

const OptionInfo& FindOption(const std::vector<OptionInfo>& options, const std::string& key) {
  for (const OptionInfo& o : options) {
    if (o.key == key) return o;
  }
  throw InputError(StrCat("unknown option '", key, "' (nerf options lists them)"));
}

void ApplyOptionText(const std::string& key, const std::string& text, const std::string& source,
                     PipelineConfig* config) {
  try {
    const std::vector<OptionInfo> options = ListConfigOptions();
    const OptionInfo& info = FindOption(options, key);
    json value;
    if (info.kind == OptionInfo::Kind::kChoice) {
      value = text;
    } else if (info.kind == OptionInfo::Kind::kFlag) {
      if (text != "true" && text != "false") throw InputError(StrCat(key, ": expected true or false, got '", text, "'"));
      value = text == "true";
    } else {
      size_t used = 0;
      double x = 0;
      try {
        x = std::stod(text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != text.size()) throw InputError(StrCat(key, ": expected a number, got '", text, "'"));
      value = x;
    }
    // {"fast": {"grid": {"levels": 8}}} from fast.grid.levels.
    json object = value;
    std::string path = key;
    for (size_t dot = path.rfind('.'); dot != std::string::npos; dot = path.rfind('.')) {
      object = json{{path.substr(dot + 1), object}};
      path.resize(dot);
    }
    object = json{{path, object}};
    ApplyConfigJson(object, "", config);
  } catch (const InputError& e) {
    throw InputError(StrCat(source, ": ", e.what()));
  }
}

}  // namespace nerf
