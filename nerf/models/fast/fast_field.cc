#include "nerf/models/fast/fast_field.h"

#include "util/error.h"

namespace nerf {

void FastFieldConfig::Check() const {
  CheckOptionValues(*this);
  grid.Check();
}

void InitializeFastField(const FastFieldLayout& layout, uint64_t seed, float* params) {
  layout.grid().Initialize(seed, params);
  InitializeMlp(layout.density(), seed + 1, params + layout.density_offset());
  InitializeMlp(layout.colour(), seed + 2, params + layout.colour_offset());
}

}  // namespace nerf
