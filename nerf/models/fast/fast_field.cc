#include "nerf/models/fast/fast_field.h"

#include "util/error.h"

namespace nerf {

void FastFieldConfig::Check() const {
  CheckOptionValues(*this);
  grid.Check();
}

DensePrecision ResolveMlpPrecision(const FastFieldConfig& config, std::string* reason) {
  const DenseBf16Backend backend = ActiveDenseBf16Backend();
  auto say = [&](std::string text) {
    if (reason != nullptr) *reason = std::move(text);
  };
  if (config.mlp_precision == "bf16") {
    say(StrCat("set by option; bf16 products run on ", DenseBf16BackendName(backend)));
    return DensePrecision::kBf16;
  }
  if (config.mlp_precision == "fp32") {
    say("set by option");
    return DensePrecision::kFp32;
  }
  if (backend != DenseBf16Backend::kEmulated) {
    say(StrCat("default: this CPU multiplies bf16 (", DenseBf16BackendName(backend), "), twice fp32's rate"));
    return DensePrecision::kBf16;
  }
  say("default: this CPU (or build) has no bf16 instructions, and emulated bf16 is slower than fp32");
  return DensePrecision::kFp32;
}

void InitializeFastField(const FastFieldLayout& layout, uint64_t seed, float* params) {
  layout.grid().Initialize(seed, params);
  InitializeMlp(layout.density(), seed + 1, params + layout.density_offset());
  InitializeMlp(layout.colour(), seed + 2, params + layout.colour_offset());
}

}  // namespace nerf
