#include <cstdio>

#include "pipeline/commands.h"
#include "pipeline/config.h"

namespace nerf {

int RunOptions(bool markdown) {
  if (markdown) {
    std::printf("%s", OptionTableMarkdown().c_str());
    return 0;
  }
  std::printf("Training options: set them in a --config JSON file ({\"fast\": {\"grid\": {\"levels\": 8}}}) or with\n"
              "--set KEY=VALUE (--set fast.grid.levels=8). Presets by scene and command are listed in each run's\n"
              "config.json with their reasons.\n\n");
  for (const OptionInfo& o : ListConfigOptions()) {
    std::printf("%s = %s  (%s)\n    %s\n", o.key.c_str(), o.default_value.c_str(), o.Values().c_str(), o.help.c_str());
  }
  return 0;
}

}  // namespace nerf
