// `nerf`: photos in, novel-view video out. Thin over the libraries: parse, check, call, exit code.
#include <CLI/CLI.hpp>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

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
  return option->check(CLI::Range(flag_min.value_or(info.lo), info.hi));
}

void AddConfigOptions(CLI::App* app, nerf::ConfigOverrides* o, bool with_budget) {
  app->add_option("--config", o->config_file, "JSON file setting any option (nerf options lists them)")
      ->check(CLI::ExistingFile);
  if (with_budget) {
    CLI::Option* minutes = AddOptionFlag(app, "--minutes", "minutes", o, 1e-3);
    CLI::Option* steps = AddOptionFlag(app, "--steps", "steps", o, 1);
    minutes->excludes(steps);
    steps->excludes(minutes);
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

void AddPoseOptions(CLI::App* cmd, nerf::PosesArgs* target) {
  cmd->add_option("--sift-size", target->sift_size, "longest image side for SIFT (default 1600)")
      ->check(CLI::Range(100, 10000));
  cmd->add_option("--max-features", target->max_features, "SIFT features per image (default 4096)")
      ->check(CLI::Range(100, 100000));
  cmd->add_option("--matcher", target->matcher,
                  "auto (exhaustive up to 40 photos, else sequential for photos in capture order and "
                  "vocab_tree for others), exhaustive, sequential or vocab_tree")
      ->check(CLI::IsMember({"auto", "exhaustive", "sequential", "vocab_tree"}));
  cmd->add_option("--max-camera-isolation", target->max_camera_isolation,
                  "leave out a photo whose camera COLMAP put more than this many times the typical spacing from "
                  "every other camera or, for photos in capture order, from both the photos before and after it "
                  "(a misregistration); 0 keeps every photo (default 5)")
      ->check(CLI::Range(0.0, 1e6));
}

CLI::App* AddRunCommand(CLI::App* app, nerf::RunArgs* run) {
  auto* cmd = app->add_subcommand(
      "run", "poses -> scene setup -> training -> novel-view video (nerf render --path auto), end to end");
  cmd->add_option("images", run->images_dir, "folder of photos, or a video file")->required()->check(CLI::ExistingPath);
  cmd->add_option("-o,--out", run->out_dir, "output folder")->required();
  cmd->add_option("--frames", run->frames, "video frames (default 120)")->check(CLI::Range(1, 10000));
  cmd->add_option("--video-scale", run->video_scale, "video resolution relative to training (default 1)")
      ->check(CLI::Range(0.05, 4.0));
  cmd->add_option("--mesh-resolution", run->geometry.resolution,
                  "3D export: voxels across the subject, 32 to 2048 (default 0: as fine as the triangle budget allows; nerf export mesh --resolution)")
      ->check(CLI::Range(32, 2048));
  cmd->add_option("--export-views", run->geometry.max_views,
                  "3D export: at most this many training views, evenly spread (default 50; 0: all)")
      ->check(CLI::Range(0, 1000000));
  cmd->add_option("--path", run->video_path,
                  "the video's camera path, as nerf render's --path (default auto: the choice and its reason are "
                  "printed and in the report)")
      ->check(CLI::IsMember({"auto", "capture", "spiral", "orbit", "circle"}));
  AddConfigOptions(cmd, &run->overrides, true);
  AddPoseOptions(cmd, &run->poses);
  return cmd;
}

CLI::App* AddPosesCommand(CLI::App* app, nerf::PosesArgs* poses) {
  auto* cmd = app->add_subcommand("poses", "recover camera poses with COLMAP; write a scene folder");
  cmd->add_option("images", poses->images_dir, "folder of photos, or a video file")->required()->check(CLI::ExistingPath);
  cmd->add_option("-o,--out", poses->scene_dir, "scene folder to write")->required();
  AddPoseOptions(cmd, poses);
  return cmd;
}

CLI::App* AddTrainCommand(CLI::App* app, nerf::TrainArgs* train) {
  auto* cmd = app->add_subcommand("train", "train on a scene folder (LLFF or Blender)");
  cmd->add_option("--data", train->data_dir, "scene folder")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("-o,--out", train->out_dir, "output folder")->required();
  cmd->add_flag("--resume", train->resume, "continue from OUT/last.ckpt");
  AddConfigOptions(cmd, &train->overrides, true);
  return cmd;
}

CLI::App* AddEvalCommand(CLI::App* app, nerf::EvalArgs* eval) {
  auto* cmd = app->add_subcommand("eval", "PSNR and SSIM of a checkpoint on held-out views");
  cmd->add_option("--checkpoint", eval->checkpoint, "checkpoint file")->required()->check(CLI::ExistingFile);
  cmd->add_option("--data", eval->data_dir, "scene folder (default: the one trained on)");
  cmd->add_option("--split", eval->split, "test (default), train or val")->check(CLI::IsMember({"test", "train", "val"}));
  cmd->add_flag("--json", eval->json, "print one JSON object");
  cmd->add_option("--out", eval->out_dir, "also write the rendered views here");
  cmd->add_flag("--refine-test-poses", eval->refine_test_poses,
                "fit each held-out camera's pose to its photo (model frozen, fast.pose_fit_steps steps) before scoring");
  cmd->add_option("--pose-fit-steps", eval->pose_fit_steps,
                  "steps of --refine-test-poses' fit (default: fast.pose_fit_steps of the checkpoint, 200)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_flag("--allow-other-scene", eval->allow_other_scene,
                "evaluate on a scene of another kind, format or resolution than the one trained on");
  return cmd;
}

CLI::App* AddOptionsCommand(CLI::App* app, bool* markdown) {
  auto* cmd = app->add_subcommand("options", "every training option: key, default, values and what it sets");
  cmd->add_flag("--markdown", *markdown, "as docs/OPTIONS.md's table");
  return cmd;
}

CLI::App* AddRenderCommand(CLI::App* app, nerf::RenderArgs* render) {
  auto* cmd = app->add_subcommand(
      "render", "render a camera path to MP4 (RGB and disparity), or shards of it as frames, or assemble frames");
  cmd->add_option("--checkpoint", render->checkpoint, "checkpoint file (not needed with --assemble)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--path", render->path,
                  "auto (spiral for forward-facing scenes, circle for synthetic ones; for 360 captures the orbit "
                  "where it stays near the cameras, else capture), capture (along the training cameras in capture "
                  "order), spiral, orbit, circle, test, or a camera_path.json file (nerfstudio's format)")
      ->check([](const std::string& value) -> std::string {
        for (const char* name : {"auto", "capture", "spiral", "orbit", "circle", "test"}) {
          if (value == name) return "";
        }
        if (value.size() > 5 && value.substr(value.size() - 5) == ".json") return CLI::ExistingFile(value);
        return "expected auto, capture, spiral, orbit, circle, test or a camera_path .json file, got '" + value + "'";
      });
  cmd->add_option("-o,--out", render->out_dir, "output folder (not needed with --write-path)");
  cmd->add_option("--frames", render->frames, "frames on a generated path (default 120; a path file has its own)")
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--scale", render->scale,
                  "resolution relative to training, or to a path file's size, up to 4 (default 1)")
      ->check(CLI::Range(0.05, 4.0));
  cmd->add_option("--fps", render->fps, "frames per second of the videos (default 30)")->check(CLI::Range(1, 240));
  cmd->add_flag("--png", render->png, "also write every frame to OUT/frames/ (rgb_NNNNN.png, disparity_NNNNN.tif)");
  cmd->add_option("--write-path", render->write_path,
                  "write the camera path to this camera_path.json (nerfstudio's format) and render nothing");
  cmd->add_option("--frames-range", render->frames_range,
                  "A:B: render frames A to B-1 of the path into OUT/frames/ and no video (a shard for a render farm)");
  cmd->add_option("--assemble", render->assemble_dir,
                  "encode the frames in this folder (from --frames-range shards or --png) into OUT's videos");
  cmd->add_option("--data", render->data_dir, "scene folder (default: the one trained on)");
  cmd->add_flag("--allow-other-scene", render->allow_other_scene,
                "render with the cameras of a scene other than the one trained on");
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
  auto* cmd = app->add_subcommand("export", "3D results in the input's world frame: mesh, point cloud or cameras");
  cmd->add_option("what", exported->what,
                  "mesh (.ply, .obj, .glb), points (.ply), cameras (a folder), viewer (a folder: the page showing "
                  "--mesh and --points-file), or all (OUT/export/ with the three, and OUT/viewer/)")
      ->required()
      ->check(CLI::IsMember({"mesh", "points", "cameras", "viewer", "all"}));
  cmd->add_option("--checkpoint", exported->checkpoint, "checkpoint file")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--out", exported->out, "the file to write (cameras: the folder)")->required();
  cmd->add_option("--data", exported->data_dir, "scene folder (default: the one trained on)");
  cmd->add_option("--resolution", exported->geometry.resolution,
                  "mesh: voxels across the subject, 32 to 2048 (default 0: a density surface as fine as --triangles "
                  "allows, depth fusion 512)");
  cmd->add_option("--triangles", exported->geometry.triangles,
                  "mesh: at most this many triangles, decimated, 1000 to 20000000 (default 1000000)");
  cmd->add_option("--points", exported->geometry.points, "points: at most this many, 1000 to 50000000 (default 1000000)");
  cmd->add_option("--view-pixels", exported->geometry.max_view_pixels,
                  "render the views for the geometry at most this large, downscaled by an integer (default 1000000)")
      ->check(CLI::Range(1000, 100000000));
  cmd->add_option("--views", exported->geometry.max_views,
                  "at most this many training views, evenly spread, to render for the geometry (default 50; 0: all)")
      ->check(CLI::Range(0, 1000000));
  cmd->add_option("--mesh", exported->viewer_mesh, "viewer: the mesh to show (.ply)")->check(CLI::ExistingFile);
  cmd->add_option("--points-file", exported->viewer_points, "viewer: the point cloud to show (.ply)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--with-background", exported->geometry.with_background,
                "360 captures: keep the background beyond the unit cube around the subject");
  return cmd;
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
  bool markdown = false;
  CLI::App* options_cmd = AddOptionsCommand(&app, &markdown);
  CLI11_PARSE(app, argc, argv);
  try {
    if (*run_cmd) return nerf::RunEndToEnd(run, process_start);
    if (*poses_cmd) return nerf::RunPoses(poses);
    if (*train_cmd) return nerf::RunTrain(train, process_start);
    if (*eval_cmd) return nerf::RunEval(eval);
    if (*render_cmd) return nerf::RunRender(render);
    if (*export_cmd) return nerf::RunExport(exported);
    if (*options_cmd) return nerf::RunOptions(markdown);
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
