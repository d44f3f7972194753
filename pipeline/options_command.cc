#include <cstdio>

#include "pipeline/commands.h"
#include "pipeline/config.h"
#include "pipeline/presets.h"

namespace nerf {

namespace {

void PrintTrainingOptions() {
  std::printf(
      "Training options (nerf train, nerf run): set them in a --config JSON file ({\"fast\": {\"grid\": "
      "{\"levels\": 8}}}) or with --set KEY=VALUE (--set fast.grid.levels=8). A preset sets some of them by "
      "what the scene setup decided, before the file and the flags (which override it); each run's "
      "config.json records the presets it applied, with their reasons.\n\n");
  for (const OptionInfo& o : ListConfigOptions()) {
    std::printf("%s = %s  (%s)\n    %s\n", o.key.c_str(), o.default_value.c_str(), o.Values().c_str(), o.help.c_str());
    for (const std::string& preset : PresetsSetting(o.key)) std::printf("    preset %s\n", preset.c_str());
  }
  std::printf("\nPresets:\n");
  for (const ScenePreset& p : ScenePresetTable()) {
    std::printf("  %s (%s model, %s): %s\n", p.name.c_str(), p.model.c_str(), p.when.c_str(), p.reason.c_str());
  }
}

void PrintCommandFlags(const std::vector<CommandFlags>& commands) {
  std::printf("\nFlags by subcommand (the training options' flags are shortcuts for their keys):\n");
  for (const CommandFlags& c : commands) {
    std::printf("\nnerf %s: %s\n", c.command.c_str(), c.description.c_str());
    for (const CommandFlags::Flag& f : c.flags) {
      std::printf("  %-26s %s%s\n", f.names.c_str(), f.required ? "(required) " : "", f.help.c_str());
    }
  }
}

std::string CommandFlagsMarkdown(const std::vector<CommandFlags>& commands) {
  std::string out;
  for (const CommandFlags& c : commands) {
    out += StrCat("\n### nerf ", c.command, "\n\n", c.description, "\n\n| flag | what it sets |\n| --- | --- |\n");
    for (const CommandFlags::Flag& f : c.flags) {
      out += StrCat("| `", f.names, "` | ", f.required ? "(required) " : "", MarkdownCell(f.help), " |\n");
    }
  }
  return out;
}

}  // namespace

int RunOptions(const OptionsArgs& args, const std::vector<CommandFlags>& commands) {
  if (args.markdown) {
    std::printf(
        "<!-- options table: nerf options --markdown -->\n%s<!-- end of options table -->\n\n"
        "## Flags by subcommand\n%s\n<!-- end of flags -->\n",
        OptionTableMarkdown().c_str(), CommandFlagsMarkdown(commands).c_str());
    return 0;
  }
  PrintTrainingOptions();
  PrintCommandFlags(commands);
  return 0;
}

}  // namespace nerf
