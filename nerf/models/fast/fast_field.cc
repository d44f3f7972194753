#include "nerf/models/fast/fast_field.h"

#include "util/error.h"

namespace nerf {

void FastFieldConfig::Check() const {
  grid.Check();
  if (density_hidden < 1 || colour_hidden < 1 || colour_hidden_layers < 0) {
    throw InputError("fast field MLP widths must be >= 1 and layers >= 0");
  }
  if (density_outputs < 1) throw InputError("fast field density_outputs must be >= 1");
}

void InitializeFastField(const FastFieldLayout& layout, uint64_t seed, float* params) {
  layout.grid().Initialize(seed, params);
  InitializeMlp(layout.density(), seed + 1, params + layout.density_offset());
  InitializeMlp(layout.colour(), seed + 2, params + layout.colour_offset());
}

}  // namespace nerf
