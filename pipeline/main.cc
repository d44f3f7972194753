// `nerf`: photos in, novel-view video out. Thin over the libraries: parse, check, call, exit code.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/cli_flags.h"
#include "pipeline/command_options.h"
#include "pipeline/commands.h"
#include "pipeline/config.h"
#include "util/error.h"
#include "util/huge_page_malloc.h"
#include "util/stop_request.h"

namespace {

// A flag that sets one option of the registry (pipeline/config.h): its help, range or choices and
// default come from there. `flag_min`, where given, raises the range's lower end for the flag (a
// budget of 0 means "not given" in a config file, but a flag that gives one must give it).
CLI::Option* AddOptionFlag(CLI::App* app, const std::string& flag, const std::string& key, nerf::ConfigOverrides* o,
                           std::optional<double> flag_min = std::nullopt) {
  static const std::vector<nerf::OptionInfo> registry = nerf::ListConfigOptions();
  const nerf::OptionInfo& info = nerf::FindOption(registry, key);
  const std::string help = info.help + " [" + key + ": " + info.Values() + ", default " + info.default_value + "]";
  if (info.kind == nerf::OptionInfo::Kind::kFlag) {
    return app->add_flag_callback(flag, [o, flag, key] { o->values.push_back({flag, key, "true"}); }, help);
  }
  CLI::Option* option = app->add_option_function<std::string>(
      flag, [o, flag, key](const std::string& value) { o->values.push_back({flag, key, value}); }, help);
  if (info.kind == nerf::OptionInfo::Kind::kChoice) return option->check(CLI::IsMember(info.choices));
  return option->check(
      nerf::RangeValidator(flag_min.value_or(info.lo), info.hi, info.kind == nerf::OptionInfo::Kind::kInteger));
}

void AddConfigOptions(CLI::App* app, nerf::ConfigOverrides* o, bool with_budget) {
  app->add_option("--config", o->config_file, "JSON file setting any option (nerf options lists them)")
      ->check(CLI::ExistingFile);
  if (with_budget) {
    CLI::Option* minutes = AddOptionFlag(app, "--minutes", "minutes", o, 1e-3);
    CLI::Option* steps = AddOptionFlag(app, "--steps", "steps", o, 1);
    minutes->excludes(steps);
    steps->excludes(minutes);
    AddOptionFlag(app, "--stop-when-flat", "stop_when_flat_minutes", o);
  }
  AddOptionFlag(app, "--model", "model", o);
  AddOptionFlag(app, "--ndc", "ndc", o);
  AddOptionFlag(app, "--white-bkgd", "white_background", o);
  AddOptionFlag(app, "--contract", "contract", o);
  AddOptionFlag(app, "--refine-cameras", "fast.refine_cameras", o);
  AddOptionFlag(app, "--downsample", "llff_downsample", o);
  AddOptionFlag(app, "--half-res", "blender_half_res", o);
  AddOptionFlag(app, "--seed", "seed", o);
  app->add_option_function<std::vector<std::string>>(
      "--set",
      [o](const std::vector<std::string>& settings) {
        for (const std::string& setting : settings) {
          const size_t equals = setting.find('=');
          if (equals == std::string::npos || equals == 0) {
            throw CLI::ValidationError("--set", "expected KEY=VALUE, got '" + setting + "'");
          }
          o->values.push_back({"--set", setting.substr(0, equals), setting.substr(equals + 1)});
        }
      },
      "KEY=VALUE: any option by its key, e.g. fast.learning_rate=0.005 (repeatable; nerf options lists them)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
}

// A subcommand's flags from the registry (pipeline/command_options.h), then what is required and
// the checks on files; `-o` is --out's short form where a command writes one output.
template <typename Args>
CLI::App* AddCommand(CLI::App* app, const char* name, const char* description, Args* args,
                     std::map<std::string, std::string> names = {}) {
  CLI::App* cmd = app->add_subcommand(name, description);
  nerf::AddRegistryFlags(cmd, args, std::move(names));
  return cmd;
}

CLI::App* AddRunCommand(CLI::App* app, nerf::RunArgs* run) {
  CLI::App* cmd = AddCommand(app, "run",
                             "poses -> scene setup -> training -> novel-view video (nerf render --path auto), end to end",
                             run, {{"images", "images"}, {"out", "-o,--out"}});
  cmd->get_option("images")->required()->check(CLI::ExistingPath);
  cmd->get_option("--out")->required();
  AddConfigOptions(cmd, &run->overrides, true);
  return cmd;
}

CLI::App* AddPosesCommand(CLI::App* app, nerf::PosesArgs* poses) {
  CLI::App* cmd = AddCommand(app, "poses", "recover camera poses with COLMAP; write a scene folder", poses,
                             {{"images", "images"}, {"out", "-o,--out"}});
  cmd->get_option("images")->required()->check(CLI::ExistingPath);
  cmd->get_option("--out")->required();
  return cmd;
}

CLI::App* AddTrainCommand(CLI::App* app, nerf::TrainArgs* train) {
  CLI::App* cmd =
      AddCommand(app, "train", "train on a scene folder (LLFF or Blender)", train, {{"out", "-o,--out"}});
  cmd->get_option("--data")->required()->check(CLI::ExistingDirectory);
  cmd->get_option("--out")->required();
  AddConfigOptions(cmd, &train->overrides, true);
  return cmd;
}

CLI::App* AddEvalCommand(CLI::App* app, nerf::EvalArgs* eval) {
  CLI::App* cmd = AddCommand(app, "eval", "PSNR and SSIM of a checkpoint on held-out views", eval);
  cmd->get_option("--checkpoint")->required()->check(CLI::ExistingFile);
  return cmd;
}

CLI::App* AddOptionsCommand(CLI::App* app, nerf::OptionsArgs* options) {
  return AddCommand(app, "options",
                    "every training option (key, default, values, what it sets, the presets that set it) and every "
                    "subcommand's flags",
                    options);
}

CLI::App* AddRenderCommand(CLI::App* app, nerf::RenderArgs* render) {
  CLI::App* cmd = AddCommand(
      app, "render", "render a camera path to MP4 (RGB and disparity), or shards of it as frames, or assemble frames",
      render, {{"out", "-o,--out"}});
  cmd->get_option("--checkpoint")->check(CLI::ExistingFile);
  cmd->get_option("--path")->check([](const std::string& value) -> std::string {
    for (const char* name : {"auto", "capture", "spiral", "orbit", "circle", "test"}) {
      if (value == name) return "";
    }
    if (value.size() > 5 && value.substr(value.size() - 5) == ".json") return CLI::ExistingFile(value);
    return "expected auto, capture, spiral, orbit, circle, test or a camera_path .json file, got '" + value + "'";
  });
  cmd->callback([cmd, render] {
    if (!render->assemble_dir.empty()) {
      for (const char* flag : {"--checkpoint", "--path", "--write-path", "--frames-range", "--frames", "--scale", "--png"}) {
        if (cmd->count(flag)) throw CLI::ValidationError("--assemble", std::string("encodes frames already rendered: ") + flag + " does not apply");
      }
      if (render->out_dir.empty()) throw CLI::RequiredError("-o,--out");
      return;
    }
    if (render->checkpoint.empty()) throw CLI::RequiredError("--checkpoint");
    if (render->write_path.empty() && render->out_dir.empty()) throw CLI::RequiredError("-o,--out");
    if (!render->write_path.empty() && !render->frames_range.empty()) {
      throw CLI::ValidationError("--write-path", "writes the path and renders nothing: --frames-range does not apply");
    }
  });
  return cmd;
}

CLI::App* AddExportCommand(CLI::App* app, nerf::ExportArgs* exported) {
  CLI::App* cmd = AddCommand(app, "export", "3D results in the input's world frame: mesh, point cloud or cameras",
                             exported, {{"what", "what"}, {"out", "-o,--out"}});
  cmd->get_option("what")->required();
  cmd->get_option("--checkpoint")->required()->check(CLI::ExistingFile);
  cmd->get_option("--out")->required();
  cmd->get_option("--mesh")->check(CLI::ExistingFile);
  cmd->get_option("--points-file")->check(CLI::ExistingFile);
  return cmd;
}

// Every subcommand's flags as the parser holds them, for `nerf options`.
std::vector<nerf::CommandFlags> ListCommandFlags(const CLI::App& app) {
  std::vector<nerf::CommandFlags> out;
  for (const CLI::App* cmd : app.get_subcommands([](const CLI::App*) { return true; })) {
    nerf::CommandFlags command{cmd->get_name(), cmd->get_description(), {}};
    for (const CLI::Option* option : cmd->get_options()) {
      if (option == cmd->get_help_ptr()) continue;
      command.flags.push_back({option->get_name(true, true), option->get_description(), option->get_required()});
    }
    out.push_back(command);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  nerf::ReexecWithHugePageMalloc(argv);  // same process (exec keeps it), a few ms
  // Past a file size limit (ulimit -f) a write then fails with EFBIG, which the writers report
  // naming the file, instead of the signal killing the process halfway through it.
  std::signal(SIGXFSZ, SIG_IGN);
  // Ctrl-C and SIGTERM stop long work cleanly (util/stop_request.h); a second one ends it at once.
  nerf::InstallStopHandler();
  const auto process_start = nerf::Clock::now();
  CLI::App app{"nerf: a CPU NeRF. Photos in, novel-view video out."};
  app.require_subcommand(1);
  nerf::RunArgs run;
  nerf::PosesArgs poses;
  nerf::TrainArgs train;
  nerf::EvalArgs eval;
  nerf::RenderArgs render;
  nerf::ExportArgs exported;
  CLI::App* run_cmd = AddRunCommand(&app, &run);
  CLI::App* poses_cmd = AddPosesCommand(&app, &poses);
  CLI::App* train_cmd = AddTrainCommand(&app, &train);
  CLI::App* eval_cmd = AddEvalCommand(&app, &eval);
  CLI::App* render_cmd = AddRenderCommand(&app, &render);
  CLI::App* export_cmd = AddExportCommand(&app, &exported);
  nerf::OptionsArgs options;
  CLI::App* options_cmd = AddOptionsCommand(&app, &options);
  CLI11_PARSE(app, argc, argv);
  try {
    if (*run_cmd) return nerf::RunEndToEnd(run, process_start);
    if (*poses_cmd) return nerf::RunPoses(poses);
    if (*train_cmd) return nerf::RunTrain(train, process_start);
    if (*eval_cmd) return nerf::RunEval(eval);
    if (*render_cmd) return nerf::RunRender(render);
    if (*export_cmd) return nerf::RunExport(exported);
    if (*options_cmd) return nerf::RunOptions(options, ListCommandFlags(app));
  } catch (const nerf::Interrupted& e) {
    std::fprintf(stderr, "interrupted: %s\n", e.what());
    return nerf::StopExitCode();
  } catch (const nerf::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "internal error: %s\n", e.what());
    return 3;
  }
  return 2;
}
