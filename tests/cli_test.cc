// `nerf train` + `nerf eval` + `nerf render` on the embedded lego, and the command line's answers to
// bad input: a clear message, a non-zero exit, and no half-written outputs.
#include <gtest/gtest.h>

#include <cmath>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "tests/cli_helpers.h"
#include "util/atomic_file.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

const std::string kLego = std::string(NERF_DATASETS_DIR) + "/lego_small";

// One test, since each ctest entry is its own process: train once, then evaluate and render.
TEST(CliLego, TrainEvalRender) {
  const fs::path dir = fs::temp_directory_path() / "nerf_cli_test_lego";
  fs::remove_all(dir);
  const CommandResult train =
      RunCommand(NerfBinary() + " train --data " + kLego + " -o " + dir.string() + " --steps 300 --seed 1");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_TRUE(fs::exists(dir / "final.ckpt"));
  EXPECT_TRUE(fs::exists(dir / "config.json"));
  EXPECT_TRUE(fs::exists(dir / "report" / "psnr_vs_time.png"));
  const std::string csv = ReadFileToString((dir / "report" / "metrics.csv").string());
  EXPECT_EQ(csv.rfind("step,wall_seconds,train_psnr,heldout_psnr,heldout_ssim,heldout_measured_on\n", 0), 0u);
  const auto setup = nlohmann::json::parse(ReadFileToString((dir / "setup.json").string()));
  EXPECT_EQ(setup["scene_kind"], "synthetic");
  // The setup says what it chose and why.
  EXPECT_NE(train.output.find("white_background   on"), std::string::npos) << train.output;
  EXPECT_NE(train.output.find("space              box"), std::string::npos) << train.output;
  EXPECT_NE(train.output.find("Training ended: the budget of 300 steps"), std::string::npos) << train.output;

  const CommandResult eval = RunCommand(NerfBinary() + " eval --checkpoint " + (dir / "final.ckpt").string() + " --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto json = nlohmann::json::parse(eval.output.substr(eval.output.find('{')));
  EXPECT_EQ(json["views"].size(), 25u);
  // 300 fast-field steps on the 100x100 lego measure ~29 dB; 22 dB leaves room for platforms, not
  // for a broken model (an untrained one scores ~9 dB).
  EXPECT_GT(json["psnr"].get<double>(), 22.0);
  EXPECT_GT(json["ssim"].get<double>(), 0.7);

  const fs::path out = dir / "video";
  const CommandResult render = RunCommand(NerfBinary() + " render --checkpoint " + (dir / "final.ckpt").string() +
                                          " --path circle --frames 8 -o " + out.string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  const CommandResult probe = RunCommand("ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                                         "stream=width,height,nb_read_frames -of csv=p=0 " +
                                         (out / "video_rgb.mp4").string());
  EXPECT_EQ(probe.output, "100,100,8\n");
  EXPECT_TRUE(fs::exists(out / "video_disparity.mp4"));
}

// Training ends before its budget once the held-out estimate stops rising (stop_when_flat_minutes):
// here a window of 3 seconds and a gain it cannot reach, so it ends at the first estimate that has
// one 3 seconds before it; the output, the summary and the page say why, and the model is saved
// and evaluates.
TEST(CliLego, TrainingEndsOnceTheHeldOutCurveIsFlat) {
  const fs::path dir = fs::temp_directory_path() / "nerf_cli_test_flat";
  fs::remove_all(dir);
  const CommandResult train =
      RunCommand(NerfBinary() + " train --data " + kLego + " -o " + dir.string() +
                 " --steps 1000000 --stop-when-flat 0.05 --set stop_when_flat_db=100 --set eval_every_seconds=1");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_NE(train.output.find("training ends at "), std::string::npos) << train.output;
  EXPECT_NE(train.output.find("Training ended: at "), std::string::npos) << train.output;
  EXPECT_NE(train.output.find("before the budget: the held-out estimate gained"), std::string::npos) << train.output;
  const auto summary = nlohmann::json::parse(ReadFileToString((dir / "report" / "summary.json").string()));
  EXPECT_NE(summary["training_end"].get<std::string>().find("stop_when_flat_minutes 0.05"), std::string::npos);
  EXPECT_NE(ReadFileToString((dir / "report" / "index.html").string()).find("Training ended: at "), std::string::npos);
  const CommandResult eval = RunCommand(NerfBinary() + " eval --checkpoint " + (dir / "final.ckpt").string() + " --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_LT(nlohmann::json::parse(eval.output.substr(eval.output.find('{')))["step"].get<int64_t>(), 1000000);
}

// A checkpoint of the format before named values (version 2: one parameter list, one list of model
// state read by position), kept in the repository: a tiny fast field with camera refinement and a
// baked rendering grid, trained 120 steps on the embedded lego by the program of that day, whose
// `nerf eval` gave 14.632250445378904 dB over the 25 held-out views. Today's program loads it,
// scores it the same and renders it.
TEST(CliCheckpoint, AVersionTwoCheckpointStillLoadsEvalsAndRenders) {
  const std::string checkpoint = std::string(NERF_SOURCE_DIR) + "/tests/data/fast_v2_lego_small.ckpt";
  const CommandResult eval =
      RunCommand(NerfBinary() + " eval --checkpoint " + checkpoint + " --data " + kLego + " --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto json = nlohmann::json::parse(eval.output.substr(eval.output.find('{')));
  EXPECT_EQ(json["views"].size(), 25u);
  EXPECT_EQ(json["step"], 120);
  EXPECT_NEAR(json["psnr"].get<double>(), 14.632250445378904, 1e-3);
  EXPECT_NEAR(json["ssim"].get<double>(), 0.49101203838602403, 1e-4);

  const fs::path out = MakeTestTempDir() / "video";
  const CommandResult render = RunCommand(NerfBinary() + " render --checkpoint " + checkpoint + " --data " + kLego +
                                          " --path circle --frames 3 -o " + out.string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_TRUE(fs::exists(out / "video_rgb.mp4"));
}

TEST(Cli, BadInputGetsAClearMessageAndNonZeroExit) {
  const fs::path dir = MakeTestTempDir();
  auto expect = [](const std::string& args, const std::string& text) {
    const CommandResult r = RunCommand(NerfBinary() + " " + args);
    EXPECT_NE(r.exit_code, 0) << args;
    EXPECT_NE(r.output.find(text), std::string::npos) << args << "\n" << r.output;
  };
  expect("train --data /no/such/folder -o " + (dir / "a").string(), "/no/such/folder");
  fs::create_directories(dir / "empty");
  expect("train --data " + (dir / "empty").string() + " -o " + (dir / "b").string(), "not a scene folder");
  expect("poses " + (dir / "empty").string() + " -o " + (dir / "c").string(), "contains no images");
  std::ofstream(dir / "empty" / "readme.txt") << "hello";
  expect("run " + (dir / "empty").string() + " -o " + (dir / "d").string(), "contains no images");
  expect("train --data " + kLego + " -o " + (dir / "e").string() + " --minutes 1 --steps 5", "excludes");
  // Corrupt and truncated checkpoints.
  std::ofstream(dir / "bad.ckpt") << "definitely not a checkpoint";
  expect("eval --checkpoint " + (dir / "bad.ckpt").string(), "not a checkpoint");
  expect("render --checkpoint " + (dir / "bad.ckpt").string() + " -o " + (dir / "f").string(), "not a checkpoint");
  // An output folder that cannot be created.
  std::ofstream(dir / "file") << "x";
  expect("train --data " + kLego + " -o " + (dir / "file" / "sub").string() + " --steps 1", "cannot create output folder");
  // Out-of-range and unknown config values.
  std::ofstream(dir / "config.json") << R"({"fast": {"learning_rate": -1}})";
  expect("train --data " + kLego + " -o " + (dir / "g").string() + " --config " + (dir / "config.json").string(),
         "fast.learning_rate: -1 is out of range");
  std::ofstream(dir / "config2.json") << R"({"leraning_rate": 1})";
  expect("train --data " + kLego + " -o " + (dir / "h").string() + " --config " + (dir / "config2.json").string(),
         "unknown option 'leraning_rate'");
  // Refused inputs leave nothing behind: no output folder is made before the inputs are checked.
  for (const char* out : {"a", "b", "e", "f", "g", "h"}) EXPECT_FALSE(fs::exists(dir / out)) << out;
}

// Ctrl-C (SIGINT) during training saves OUT/last.ckpt and exits with 130 (SIGTERM: 143) and no final.ckpt; --resume
// continues from the saved step to the requested total.
// After two steps the field is still fog, whose held-out views take seconds each to render: a stop
// then must not wait for the whole evaluation. The model is already saved when it starts.
TEST(CliFern, StopDuringTheFinalEvaluationExitsAndKeepsTheModel) {
  const fs::path dir = MakeTestTempDir();
  const fs::path out = dir / "train", log = dir / "train.log";
  const std::string command = "exec " + NerfBinary() + " train --data " + std::string(NERF_DATASETS_DIR) +
                              "/fern -o " + out.string() + " --steps 2 > " + log.string() + " 2>&1";
  const pid_t pid = StartInBackground(command);
  ASSERT_GE(pid, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (!fs::exists(out / "final.ckpt") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_TRUE(fs::exists(out / "final.ckpt")) << ReadFileToString(log.string());
  const auto stopped_at = std::chrono::steady_clock::now();
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - stopped_at).count();
  const std::string output = ReadFileToString(log.string());
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 143) << output;
  EXPECT_NE(output.find("Stopped during the final evaluation"), std::string::npos) << output;
  EXPECT_LT(seconds, 60) << output;
  EXPECT_TRUE(fs::exists(out / "final.ckpt")) << output;
}

TEST(CliLego, CtrlCSavesACheckpointAndResumeContinues) {
  const fs::path dir = MakeTestTempDir();
  const fs::path out = dir / "train", log = dir / "train.log";
  const std::string command = "exec " + NerfBinary() + " train --data " + kLego + " -o " + out.string() +
                              " --minutes 10 --seed 1 > " + log.string() + " 2>&1";
  const pid_t pid = StartInBackground(command);
  ASSERT_GE(pid, 0);
  // The first metrics row is written ~10 s into training, after the stop handler is installed.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (!fs::exists(out / "report" / "metrics.csv") && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_TRUE(fs::exists(out / "report" / "metrics.csv")) << ReadFileToString(log.string());
  ASSERT_EQ(kill(pid, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  const std::string output = ReadFileToString(log.string());
  ASSERT_TRUE(WIFEXITED(status)) << output;
  EXPECT_EQ(WEXITSTATUS(status), 130) << output;
  EXPECT_TRUE(fs::exists(out / "last.ckpt")) << output;
  EXPECT_FALSE(fs::exists(out / "final.ckpt")) << output;
  const size_t at = output.find("Stopped at step ");
  ASSERT_NE(at, std::string::npos) << output;
  const int stopped_step = std::stoi(output.substr(at + 16));
  EXPECT_GT(stopped_step, 0);

  const int total = stopped_step + 20;
  const CommandResult resumed = RunCommand(NerfBinary() + " train --data " + kLego + " -o " + out.string() +
                                           " --resume --steps " + std::to_string(total));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const CommandResult eval =
      RunCommand(NerfBinary() + " eval --checkpoint " + (out / "final.ckpt").string() + " --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  const auto json = nlohmann::json::parse(eval.output.substr(eval.output.find('{')));
  EXPECT_EQ(json["step"].get<int>(), total);
}

// The seed model (--model nerf) through the command line, eval on each split, and every render path
// with PNG frames.
TEST(CliLego, SeedModelSplitsAndRenderPaths) {
  const fs::path dir = MakeTestTempDir();
  // A small seed model, so that evaluating 125 views stays quick.
  std::ofstream(dir / "small.json") << R"({"nerf": {"netdepth": 6, "netwidth": 16, "netdepth_fine": 6,
      "netwidth_fine": 16, "N_samples": 8, "N_importance": 8, "N_rand": 256}})";
  const CommandResult train = RunCommand(NerfBinary() + " train --data " + kLego + " -o " + (dir / "nerf").string() +
                                         " --model nerf --steps 3 --half-res --config " + (dir / "small.json").string());
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_NE(train.output.find("hierarchical sampling"), std::string::npos) << train.output;
  const std::string checkpoint = (dir / "nerf" / "final.ckpt").string();
  for (const std::string split : {"test", "train", "val"}) {
    const CommandResult eval = RunCommand(NerfBinary() + " eval --checkpoint " + checkpoint + " --json --split " + split);
    if (split == "val") {  // lego_small has no validation views
      EXPECT_NE(eval.exit_code, 0);
      EXPECT_NE(eval.output.find("has no val views"), std::string::npos) << eval.output;
      continue;
    }
    ASSERT_EQ(eval.exit_code, 0) << eval.output;
    const auto json = nlohmann::json::parse(eval.output.substr(eval.output.find('{')));
    EXPECT_EQ(json["split"], split);
    EXPECT_EQ(json["views"].size(), split == "test" ? 25u : 100u);
    EXPECT_TRUE(std::isfinite(json["psnr"].get<double>()));
  }
  for (const std::string path : {"auto", "capture", "spiral", "circle", "orbit", "test"}) {
    const fs::path out = dir / ("render_" + path);
    const CommandResult render = RunCommand(NerfBinary() + " render --checkpoint " + checkpoint + " --path " + path +
                                            " --frames 3 --png -o " + out.string());
    ASSERT_EQ(render.exit_code, 0) << path << "\n" << render.output;
    const int frames = path == "test" ? 25 : 3;
    auto frame = [&](int i) {
      char name[32];
      std::snprintf(name, sizeof(name), "rgb_%05d.png", i);
      return out / "frames" / name;
    };
    EXPECT_TRUE(fs::exists(out / "video_rgb.mp4")) << path;
    EXPECT_TRUE(fs::exists(frame(0))) << path;
    EXPECT_TRUE(fs::exists(frame(frames - 1))) << path;
    EXPECT_FALSE(fs::exists(frame(frames))) << path;
  }
}

TEST(Cli, HelpListsTheSubcommands) {
  const CommandResult r = RunCommand(NerfBinary() + " --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* name : {"run", "poses", "train", "eval", "render"}) {
    EXPECT_NE(r.output.find(std::string("  ") + name + " "), std::string::npos) << name;
  }
}

// Camera refinement end to end on the embedded lego (small and quick; its cameras are exact, so this
// checks the plumbing): the setup says it is on, training writes the refined cameras in the poses
// step's layouts and says how far they moved, and eval fits the held-out poses on request and says so.
TEST(CliLego, RefineCamerasWritesCamerasAndEvalFitsTestPoses) {
  const fs::path dir = fs::temp_directory_path() / "nerf_cli_test_refine";
  fs::remove_all(dir);
  fs::create_directories(dir);
  WriteStringAtomically((dir / "small.json").string(),
                        R"({"blender_test_skip": 5, "fast": {"cameras": {"start_step": 10}, "pose_fit_steps": 5}})");
  const fs::path out = dir / "train";
  const CommandResult train =
      RunCommand(NerfBinary() + " train --data " + kLego + " -o " + out.string() +
                 " --steps 40 --refine-cameras on --config " + (dir / "small.json").string());
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_NE(train.output.find("camera_refinement  on"), std::string::npos) << train.output;
  EXPECT_TRUE(fs::exists(out / "cameras" / "poses_bounds.npy"));
  const auto transforms = nlohmann::json::parse(ReadFileToString((out / "cameras" / "transforms.json").string()));
  EXPECT_EQ(transforms["frames"].size(), 105u);  // every view: 100 training, every 5th of 25 held out
  // How far the cameras moved, in figures no choice of frame changes: printed and in refinement.json.
  EXPECT_NE(train.output.find("moved from the input poses by "), std::string::npos) << train.output;
  const auto refinement = nlohmann::json::parse(ReadFileToString((out / "cameras" / "refinement.json").string()));
  EXPECT_EQ(refinement["training_views_moved_from_input"]["cameras"], 100);
  EXPECT_GE(refinement["training_views_moved_from_input"]["mean_pairwise_rotation_deg"].get<double>(), 0.0);

  const std::string checkpoint = (out / "final.ckpt").string();
  const CommandResult stored = RunCommand(NerfBinary() + " eval --checkpoint " + checkpoint + " --json");
  ASSERT_EQ(stored.exit_code, 0) << stored.output;
  EXPECT_EQ(nlohmann::json::parse(stored.output.substr(stored.output.find('{')))["poses"], "as stored");
  const CommandResult fitted =
      RunCommand(NerfBinary() + " eval --checkpoint " + checkpoint + " --json --refine-test-poses");
  ASSERT_EQ(fitted.exit_code, 0) << fitted.output;
  const auto json = nlohmann::json::parse(fitted.output.substr(fitted.output.find('{')));
  EXPECT_EQ(json["poses"], "fitted to each held-out photo, model frozen");
  EXPECT_EQ(json["pose_fit_steps"], 5);
  ASSERT_EQ(json["views"].size(), 5u);
  EXPECT_TRUE(json["views"][0].contains("pose_fit"));
}

}  // namespace
}  // namespace nerf
