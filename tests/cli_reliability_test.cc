// Bad inputs refused early and runs that cannot silently train nonsense, through the command line:
// each case checks the exit code, that the message names the file and the problem, and what is left
// on disk.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "datasets/image.h"
#include "datasets/npy.h"
#include "nerf/core/checkpoint.h"
#include "tests/cli_helpers.h"
#include "util/atomic_file.h"
#include "util/folder_lock.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

const std::string kLego = std::string(NERF_DATASETS_DIR) + "/lego_small";
const std::string kFern = std::string(NERF_DATASETS_DIR) + "/fern";

CommandResult Nerf(const std::string& args) { return RunCommand(NerfBinary() + " " + args); }

// lego_small with 3 training and 2 held-out views: a few training steps leave the occupancy grid
// full, so each evaluated view costs hundreds of samples per ray; two views keep that cheap.
fs::path TinyLegoScene(const fs::path& dir, int test_views = 2, const std::string& name = "tiny_lego") {
  const fs::path scene = dir / name;
  fs::create_directories(scene);
  for (const std::string split : {"train", "test"}) {
    nlohmann::json root = nlohmann::json::parse(ReadFileToString(kLego + "/transforms_" + split + ".json"));
    root["frames"].erase(root["frames"].begin() + (split == "train" ? 3 : test_views), root["frames"].end());
    std::ofstream(scene / ("transforms_" + split + ".json")) << root.dump();
    fs::create_directory_symlink(fs::absolute(kLego + "/" + split), scene / split);
  }
  return scene;
}

// An LLFF scene of fern's first three poses and 8x6 grey pictures `names`; `nan_in` gets a NaN.
fs::path TinyLlffScene(const fs::path& dir, const std::vector<std::string>& names, const std::string& nan_in = "") {
  const fs::path scene = dir / "tiny_llff";
  fs::create_directories(scene / "images");
  NpyArray poses = ReadNpy(kFern + "/poses_bounds.npy");
  poses.shape[0] = names.size();
  poses.data.resize(names.size() * 17);
  WriteNpy((scene / "poses_bounds.npy").string(), poses);
  for (const std::string& name : names) {
    Image image(8, 6, 3);
    for (float& v : image.pixels) v = 0.5f;
    if (name == nan_in) image.at(3, 2, 1) = std::numeric_limits<float>::quiet_NaN();
    WriteImageFloat((scene / "images" / name).string(), image);
  }
  return scene;
}

// `nerf train` of `scene` into `out` for a few steps.
CommandResult TrainSteps(const fs::path& scene, const fs::path& out, int steps, const std::string& more = "") {
  return Nerf("train --data " + scene.string() + " -o " + out.string() + " --steps " + std::to_string(steps) + more);
}

void ExpectRefused(const CommandResult& r, const std::string& text) {
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(text), std::string::npos) << "expected '" << text << "' in:\n" << r.output;
}

// Case 1: budgets out of range on the command line, as in a config file.
TEST(CliReliability, BudgetsOutOfRangeAreRefused) {
  const fs::path dir = MakeTestTempDir();
  for (const std::string flag : {"--steps 0", "--steps -5", "--minutes 0", "--minutes -1"}) {
    const fs::path out = dir / "out";
    const CommandResult r = Nerf("train --data " + kLego + " -o " + out.string() + " " + flag);
    ExpectRefused(r, flag.substr(0, flag.find(' ')) + ": expected ");
    EXPECT_FALSE(fs::exists(out)) << flag;
  }
}

// Case 2: a checkpoint is refused on a scene of another kind, format or resolution, unless asked.
TEST(CliReliability, CheckpointOfAnotherSceneIsRefusedUnlessAllowed) {
  const fs::path dir = MakeTestTempDir();
  const fs::path lego = TinyLegoScene(dir);
  const CommandResult train = Nerf("train --data " + lego.string() + " -o " + (dir / "lego").string() + " --steps 5");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  const std::string checkpoint = (dir / "lego" / "final.ckpt").string();
  const std::string other = TinyLlffScene(dir, {"a.exr", "b.exr", "c.exr"}).string();
  ExpectRefused(Nerf("eval --checkpoint " + checkpoint + " --data " + kFern), "was trained on another scene");
  ExpectRefused(Nerf("eval --checkpoint " + checkpoint + " --data " + kFern), "format: trained on \"blender\"");
  ExpectRefused(Nerf("render --checkpoint " + checkpoint + " --data " + kFern + " -o " + (dir / "video").string()),
                "--allow-other-scene");
  ExpectRefused(Nerf("eval --checkpoint " + checkpoint + " --data " + kLego), "was trained on another scene");
  const CommandResult same = Nerf("eval --checkpoint " + checkpoint + " --data " + lego.string());
  EXPECT_EQ(same.exit_code, 0) << same.output;
  // The same training views with another test split: the same scene (issue 60, case 9).
  const fs::path more_tests = TinyLegoScene(dir, 3, "tiny_lego_more_tests");
  const CommandResult more = Nerf("eval --checkpoint " + checkpoint + " --data " + more_tests.string() + " --json");
  ASSERT_EQ(more.exit_code, 0) << more.output;
  EXPECT_EQ(nlohmann::json::parse(more.output.substr(more.output.find('{')))["views"].size(), 3u);
  // One training photo swapped for another: another scene.
  const fs::path swapped = TinyLegoScene(dir, 2, "tiny_lego_swapped");
  {
    nlohmann::json root = nlohmann::json::parse(ReadFileToString((swapped / "transforms_train.json").string()));
    nlohmann::json all = nlohmann::json::parse(ReadFileToString(kLego + "/transforms_train.json"));
    root["frames"][1] = all["frames"][5];
    std::ofstream(swapped / "transforms_train.json") << root.dump();
  }
  ExpectRefused(Nerf("eval --checkpoint " + checkpoint + " --data " + swapped.string()), "training_cameras: trained on");
  const CommandResult allowed = Nerf("eval --checkpoint " + checkpoint + " --data " + other + " --allow-other-scene");
  EXPECT_EQ(allowed.exit_code, 0) << allowed.output;
}

// Case 3: rotations that are not rotations, in poses_bounds.npy and transforms.json.
TEST(CliReliability, PosesThatAreNotRotationsAreRefused) {
  const fs::path dir = MakeTestTempDir();
  const NpyArray original = ReadNpy(kFern + "/poses_bounds.npy");
  for (const double factor : {0.0, 3.0}) {
    const fs::path scene = dir / ("fern_x" + std::to_string(static_cast<int>(factor)));
    fs::create_directories(scene);
    fs::create_directory_symlink(fs::absolute(kFern + "/images"), scene / "images");
    NpyArray broken = original;
    for (size_t row = 0; row < broken.shape[0]; ++row) {
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) broken.data[row * 17 + r * 5 + c] *= factor;
      }
    }
    WriteNpy((scene / "poses_bounds.npy").string(), broken);
    const fs::path out = dir / "out";
    const CommandResult r = Nerf("train --data " + scene.string() + " -o " + out.string() + " --steps 1");
    ExpectRefused(r, "poses_bounds.npy row 0: camera rotation is not a rotation");
    EXPECT_FALSE(fs::exists(out));
  }
  // A 3-row transform_matrix in a Blender scene.
  const fs::path blender = dir / "blender";
  fs::create_directories(blender);
  for (const std::string split : {"train", "test"}) {
    nlohmann::json root = nlohmann::json::parse(ReadFileToString(kLego + "/transforms_" + split + ".json"));
    if (split == "train") root["frames"][0]["transform_matrix"].erase(3);
    std::ofstream(blender / ("transforms_" + split + ".json")) << root.dump();
  }
  fs::create_directory_symlink(fs::absolute(kLego + "/train"), blender / "train");
  fs::create_directory_symlink(fs::absolute(kLego + "/test"), blender / "test");
  ExpectRefused(Nerf("train --data " + blender.string() + " -o " + (dir / "out").string() + " --steps 1"),
                "transforms_train.json frame 0: transform_matrix must be a 4x4 array (3 rows)");
}

// Case 4: --resume says what it continues from, refuses flags it would drop, and a killed resume
// leaves a folder whose config.json, last.ckpt and final checkpoints still belong together.
TEST(CliReliability, ResumeIsExplicitAndAKilledResumeLeavesAConsistentFolder) {
  const fs::path dir = MakeTestTempDir();
  const fs::path out = dir / "run";
  const std::string lego = TinyLegoScene(dir).string();
  ASSERT_EQ(Nerf("train --data " + lego + " -o " + out.string() + " --steps 20 --seed 2").exit_code, 0);
  ExpectRefused(Nerf("train --data " + lego + " -o " + out.string() + " --resume --steps 30 --seed 3"),
                "only --minutes or --steps may change, but --seed was given");
  ExpectRefused(Nerf("train --data " + lego + " -o " + out.string() + " --resume --steps 30 --model nerf"), "--model");
  const CommandResult resumed = Nerf("train --data " + lego + " -o " + out.string() + " --resume --steps 30");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("Resuming from " + (out / "last.ckpt").string() + ": step 20"), std::string::npos)
      << resumed.output;
  EXPECT_TRUE(fs::exists(out / "final_step20.ckpt"));  // the previous run's final, kept
  auto config_steps = [&] {
    return nlohmann::json::parse(ReadFileToString((out / "config.json").string()))["steps"].get<int>();
  };
  EXPECT_EQ(config_steps(), 30);

  // kill -9 a resume before it writes a checkpoint: config.json still describes last.ckpt's run.
  const std::string command = "exec " + NerfBinary() + " train --data " + lego + " -o " + out.string() +
                              " --resume --minutes 5 > " + (dir / "log").string() + " 2>&1";
  const pid_t pid = StartInBackground(command);
  ASSERT_GE(pid, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(2);
  auto log_text = [&] { return fs::exists(dir / "log") ? ReadFileToString((dir / "log").string()) : std::string(); };
  while (log_text().find("Model:") == std::string::npos &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_EQ(config_steps(), 30);
  EXPECT_FALSE(fs::exists(out / "final.ckpt"));  // not this run's: the step-30 final is kept aside
  EXPECT_TRUE(fs::exists(out / "final_step30.ckpt"));
  const CommandResult eval = Nerf("eval --checkpoint " + (out / "last.ckpt").string() + " --json");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_EQ(nlohmann::json::parse(eval.output.substr(eval.output.find('{')))["step"].get<int>(), 30);
}

// Case 5: a failed load creates no output folder; an output inside the input scene is refused.
TEST(CliReliability, FailedLoadsLeaveNothingAndOutputsStayOutsideTheScene) {
  const fs::path dir = MakeTestTempDir();
  fs::create_directories(dir / "not_a_scene");
  ExpectRefused(Nerf("train --data " + (dir / "not_a_scene").string() + " -o " + (dir / "out").string()),
                "not a scene folder");
  EXPECT_FALSE(fs::exists(dir / "out"));
  ExpectRefused(Nerf("train --data " + kLego + " -o " + kLego + " --steps 1"), "is inside the input folder");
  ExpectRefused(Nerf("train --data " + kLego + " -o " + kLego + "/runs/a --steps 1"), "is inside the input folder");
  EXPECT_FALSE(fs::exists(kLego + "/runs"));
}

// Case 6: non-finite pixels are refused at load; a run whose loss becomes non-finite stops at
// that step, keeps its last good checkpoint and exits non-zero.
TEST(CliReliability, NonFiniteValuesStopTheRun) {
  const fs::path dir = MakeTestTempDir();
  const fs::path scene = TinyLlffScene(dir, {"a.exr", "b.exr", "c.exr"}, "b.exr");
  ExpectRefused(Nerf("train --data " + scene.string() + " -o " + (dir / "out").string() + " --steps 1"),
                "b.exr: pixel (3, 2) channel 1 is not a finite number");

  // A model whose weights hold a NaN (as a diverged run would): resuming it stops at the first
  // step, names it, keeps last.ckpt as it was and writes no final checkpoint.
  const std::string lego = TinyLegoScene(dir).string();
  const fs::path run = dir / "run";
  ASSERT_EQ(Nerf("train --data " + lego + " -o " + run.string() + " --steps 5").exit_code, 0);
  Checkpoint checkpoint = LoadCheckpoint((run / "last.ckpt").string());
  std::vector<float> params = checkpoint.Tensor("field.params");
  params.back() = std::numeric_limits<float>::quiet_NaN();  // a colour MLP weight
  checkpoint.SetTensor("field.params", params.data(), params.size());
  SaveCheckpoint((run / "last.ckpt").string(), checkpoint);
  fs::remove(run / "final.ckpt");
  const CommandResult r = Nerf("train --data " + lego + " -o " + run.string() + " --resume --steps 50");
  ExpectRefused(r, "training stopped at step 6: the loss became non-finite");
  EXPECT_NE(r.output.find("The last good checkpoint is " + (run / "last.ckpt").string() + " (step 5)"),
            std::string::npos) << r.output;
  EXPECT_EQ(LoadCheckpoint((run / "last.ckpt").string()).step(), 5);
  EXPECT_FALSE(fs::exists(run / "final.ckpt"));
}

// Case 7: poses of identical photos fail with COLMAP's reason in plain words, and mark the folder.
TEST(CliReliability, IdenticalPhotosGetAPlainReason) {
  const fs::path dir = MakeTestTempDir();
  fs::create_directories(dir / "photos");
  for (int k = 0; k < 4; ++k) {
    fs::copy_file(fs::path(kFern) / "images" / "IMG_4026.JPG", dir / "photos" / ("same_" + std::to_string(k) + ".jpg"));
  }
  const CommandResult r = Nerf("poses " + (dir / "photos").string() + " -o " + (dir / "scene").string() +
                               " --sift-size 640 --max-features 1024");
  ExpectRefused(r, "COLMAP registered no images");
  EXPECT_NE(r.output.find("too little baseline"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "scene" / "colmap" / "FAILED.txt"));
  EXPECT_FALSE(fs::exists(dir / "scene" / "colmap" / "sparse"));
  EXPECT_FALSE(fs::exists(dir / "scene" / "poses_bounds.npy"));
}

// Case 8: an Adam epsilon of 0 is refused when the configuration is read.
TEST(CliReliability, AdamEpsilonZeroIsRefused) {
  const fs::path dir = MakeTestTempDir();
  std::ofstream(dir / "config.json") << R"({"fast": {"adam_epsilon": 0}})";
  ExpectRefused(Nerf("train --data " + kLego + " -o " + (dir / "out").string() + " --config " +
                     (dir / "config.json").string()),
                "fast.adam_epsilon: 0 is out of range");
}

// A second writer into a folder that another process holds is refused before it writes anything;
// once the holder is gone the folder is free again.
TEST(CliReliability, SecondWriterIntoAFolderIsRefused) {
  const fs::path dir = MakeTestTempDir();
  const fs::path scene = TinyLegoScene(dir);
  const fs::path out = dir / "out";
  fs::create_directories(out);
  {
    const FolderLock holder(out.string(), "nerf train");  // this process stands for the first run
    ExpectRefused(TrainSteps(scene, out, 2),
                  out.string() + ": another process is writing into this folder (nerf train, pid ");
    EXPECT_FALSE(fs::exists(out / "config.json"));
    ExpectRefused(Nerf("run " + scene.string() + " -o " + out.string()), "another process is writing into this folder");
  }
  const CommandResult again = TrainSteps(scene, out, 2);
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_TRUE(fs::exists(out / "final.ckpt"));
}

// A disk that fills while a checkpoint is written (a file size limit stands for it): the error
// names the checkpoint, the exit is non-zero, no partial file is left, the checkpoint from before
// is byte for byte what it was, and resuming once there is room finishes.
TEST(CliReliability, AFullDiskDuringACheckpointKeepsTheOneBefore) {
  const fs::path dir = MakeTestTempDir();
  const fs::path scene = TinyLegoScene(dir);
  const fs::path out = dir / "out";
  const CommandResult first = TrainSteps(scene, out, 2);
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const auto size_before = fs::file_size(out / "last.ckpt");
  const std::string bytes_before = ReadFileToString((out / "last.ckpt").string());
  // 20 MB: far below a checkpoint of this model.
  const CommandResult limited = RunCommand("bash -c 'ulimit -f 20000; exec " + NerfBinary() + " train --data " +
                                           scene.string() + " -o " + out.string() + " --resume --steps 4'");
  EXPECT_NE(limited.exit_code, 0) << limited.output;
  EXPECT_NE(limited.output.find(".ckpt: write failed (File too large); the file as it was before is kept"),
            std::string::npos)
      << limited.output;
  EXPECT_EQ(fs::file_size(out / "last.ckpt"), size_before);
  EXPECT_EQ(ReadFileToString((out / "last.ckpt").string()), bytes_before);
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
  // The resumed run set the first run's final checkpoint aside under its step, as it does.
  EXPECT_TRUE(fs::exists(out / "final_step2.ckpt"));
  // With room again, resuming finishes.
  const CommandResult again = TrainSteps(scene, out, 4, " --resume");
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_TRUE(fs::exists(out / "final.ckpt"));
}

// Six of the embedded fern photos: COLMAP takes a few seconds on them.
fs::path SixFernPhotos(const fs::path& dir) {
  const fs::path photos = dir / "photos";
  fs::create_directories(photos);
  for (const char* name : {"IMG_4026.JPG", "IMG_4027.JPG", "IMG_4028.JPG", "IMG_4029.JPG", "IMG_4030.JPG", "IMG_4031.JPG"}) {
    fs::copy_file(fs::path(kFern) / "images" / name, photos / name);
  }
  return photos;
}

const char kSmallSift[] = " --sift-size 640 --max-features 1024";

// Waits until `done()` or `seconds` pass; returns done().
bool WaitFor(const std::function<bool()>& done, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

// Sends `signal_number` to `pid` and returns its exit code (-1 if a signal ended it).
int StopAndWait(pid_t pid, int signal_number) {
  EXPECT_EQ(kill(pid, signal_number), 0);
  int status = 0;
  EXPECT_EQ(waitpid(pid, &status, 0), pid);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Every file under `dir` with its bytes.
std::map<std::string, std::string> FilesUnder(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) files[fs::relative(entry.path(), dir).string()] = ReadFileToString(entry.path().string());
  }
  return files;
}

// Case 8: SIGTERM while COLMAP extracts features ends COLMAP (no process of it is left), removes its
// partial database, marks the folder, exits with 143; the next run starts COLMAP over and finishes.
TEST(CliReliability, AStopDuringColmapEndsItAndTheNextRunStartsOver) {
  const fs::path dir = MakeTestTempDir();
  const fs::path photos = SixFernPhotos(dir), scene = dir / "scene", log = dir / "poses.log";
  const std::string poses = NerfBinary() + " poses " + photos.string() + " -o " + scene.string() + kSmallSift;
  const pid_t pid = StartInBackground("exec " + poses + " > " + log.string() + " 2>&1");
  ASSERT_GE(pid, 0);
  ASSERT_TRUE(WaitFor([&] { return RunningProcessesMentioning("feature_extractor --database_path " + scene.string()) > 0; }, 60))
      << ReadFileToString(log.string());
  EXPECT_EQ(StopAndWait(pid, SIGTERM), 143);
  const std::string output = ReadFileToString(log.string());
  EXPECT_NE(output.find("interrupted: " + photos.string() + ": stopped during COLMAP feature_extractor"),
            std::string::npos)
      << output;
  EXPECT_EQ(RunningProcessesMentioning(scene.string()), 0);
  EXPECT_FALSE(fs::exists(scene / "colmap" / "database.db"));
  EXPECT_FALSE(fs::exists(scene / "poses_bounds.npy"));
  EXPECT_TRUE(fs::exists(scene / "colmap" / "INTERRUPTED.txt"));

  const CommandResult again = RunCommand(poses);
  ASSERT_EQ(again.exit_code, 0) << again.output;
  EXPECT_EQ(again.output.find("model reused"), std::string::npos) << again.output;
  EXPECT_TRUE(fs::exists(scene / "poses_bounds.npy"));
  EXPECT_FALSE(fs::exists(scene / "colmap" / "INTERRUPTED.txt"));
}

// Case 8: Ctrl-C while a video renders ends ffmpeg, leaves no temporary file and the video that was
// there before, and exits with 130.
TEST(CliReliability, AStopDuringRenderingKeepsTheVideoBefore) {
  const fs::path dir = MakeTestTempDir();
  const fs::path scene = TinyLegoScene(dir), out = dir / "out", video = dir / "video", log = dir / "render.log";
  ASSERT_EQ(TrainSteps(scene, out, 2).exit_code, 0);
  const std::string render = NerfBinary() + " render --checkpoint " + (out / "final.ckpt").string() + " -o " + video.string();
  const CommandResult first = RunCommand(render + " --path circle --frames 2");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const auto before = FilesUnder(video);
  const pid_t pid = StartInBackground("exec " + render + " --path spiral --frames 60 > " + log.string() + " 2>&1");
  ASSERT_GE(pid, 0);
  // ffmpeg runs once the first frame is being rendered.
  ASSERT_TRUE(WaitFor([&] { return RunningProcessesMentioning(".video_rgb.tmp.mp4") > 0; }, 60))
      << ReadFileToString(log.string());
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(StopAndWait(pid, SIGINT), 130);
  const std::string output = ReadFileToString(log.string());
  EXPECT_NE(output.find("interrupted: " + (video / "video_rgb.mp4").string() + ": stopped; no video written"),
            std::string::npos)
      << output;
  EXPECT_EQ(RunningProcessesMentioning(video.string()), 0);
  EXPECT_EQ(FilesUnder(video), before);  // no temporary, no log, the earlier video byte for byte
}

// Case 6: a disk that fills while the scene's images or a video are written (a file size limit
// stands for it): the error names the file and the reason, the exit is non-zero, and the scene's
// images and the video from before are byte for byte what they were, with nothing partial beside.
TEST(CliReliability, AFullDiskWhileWritingImagesOrAVideoKeepsWhatWasThere) {
  const fs::path dir = MakeTestTempDir();
  const fs::path photos = SixFernPhotos(dir), scene = dir / "scene";
  const std::string poses = NerfBinary() + " poses " + photos.string() + " -o " + scene.string() + kSmallSift;
  ASSERT_EQ(RunCommand(poses).exit_code, 0);
  const auto scene_before = FilesUnder(scene);
  // 20 KiB: COLMAP's model is reused, the first image written fails.
  const CommandResult images = RunCommand("bash -c 'ulimit -f 20; exec " + poses + "'");
  ExpectRefused(images, "IMG_4026.JPG: write failed (File too large)");
  EXPECT_NE(images.output.find("the scene's images in " + (scene / "images").string() + " and its images_N are kept"),
            std::string::npos)
      << images.output;
  const auto scene_after = FilesUnder(scene);
  for (const auto& [name, bytes] : scene_before) {
    if (name.rfind("colmap/", 0) == 0) continue;  // COLMAP's logs and report
    ASSERT_TRUE(scene_after.count(name)) << name;
    EXPECT_EQ(scene_after.at(name), bytes) << name;
  }
  for (const auto& [name, bytes] : scene_after) EXPECT_TRUE(scene_before.count(name)) << name << " is new";

  const fs::path lego = TinyLegoScene(dir), out = dir / "out", video = dir / "video";
  ASSERT_EQ(TrainSteps(lego, out, 2).exit_code, 0);
  const std::string render = NerfBinary() + " render --checkpoint " + (out / "final.ckpt").string() + " -o " + video.string();
  ASSERT_EQ(RunCommand(render + " --path circle --frames 2").exit_code, 0);
  const auto video_before = FilesUnder(video);
  ASSERT_LT(fs::file_size(video / "video_rgb.mp4"), 2048u);
  // 2 KiB: the two-frame videos fit, five frames do not. ffmpeg exits 0 after a failed write; the
  // error line it prints and the frame count tell.
  const CommandResult limited = RunCommand("bash -c 'ulimit -f 2; exec " + render + " --path circle --frames 5'");
  ExpectRefused(limited, (video / "video_rgb.mp4").string() + ": ffmpeg failed (");
  EXPECT_NE(limited.output.find("File too large); no video written, the file as it was before is kept"),
            std::string::npos)
      << limited.output;
  EXPECT_EQ(FilesUnder(video), video_before);
}

// Paths with spaces, quotes and non-ASCII letters, from the scene through training, evaluation,
// the video (ffmpeg is given them too) and the export.
TEST(CliReliability, PathsWithSpacesAndAccentsGoEndToEnd) {
  const fs::path dir = MakeTestTempDir() / "a folder ü é 写真";
  fs::create_directories(dir);
  const fs::path scene = TinyLegoScene(dir, 2, "lego scène 'one'");
  const fs::path out = dir / "out dir ß";
  auto quoted = [](const fs::path& p) { return "\"" + p.string() + "\""; };
  const CommandResult train = Nerf("train --data " + quoted(scene) + " -o " + quoted(out) + " --steps 3");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  const CommandResult eval = Nerf("eval --checkpoint " + quoted(out / "final.ckpt"));
  EXPECT_EQ(eval.exit_code, 0) << eval.output;
  const CommandResult render = Nerf("render --checkpoint " + quoted(out / "final.ckpt") + " --path circle --frames 3 -o " +
                                    quoted(dir / "vidéo 1"));
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_GT(fs::file_size(dir / "vidéo 1" / "video_rgb.mp4"), 1000u);
  EXPECT_TRUE(fs::exists(dir / "vidéo 1" / "video_disparity.mp4"));
  const CommandResult cameras =
      Nerf("export cameras --checkpoint " + quoted(out / "final.ckpt") + " -o " + quoted(dir / "caméras"));
  EXPECT_EQ(cameras.exit_code, 0) << cameras.output;
  EXPECT_TRUE(fs::exists(dir / "caméras" / "transforms.json"));
}

}  // namespace
}  // namespace nerf
