// `nerf export` on the embedded lego: a mesh, a point cloud and the cameras in the input's frame, the
// viewer page in headless Chromium against the mesh's and the field's silhouettes, and answers to
// bad input.
#include <gtest/gtest.h>
#include <open3d/Open3D.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "pipeline/mesh_raster.h"
#include "pipeline/session.h"
#include "tests/browser_check.h"
#include "tests/cli_helpers.h"
#include "util/atomic_file.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

const std::string kLego = std::string(NERF_DATASETS_DIR) + "/lego_small";

// The PLY header's vertex count and property names.
struct PlyHeader {
  std::string format;
  long vertices = -1, faces = 0;
  std::string properties;
};

PlyHeader ReadPlyHeader(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  PlyHeader header;
  std::string line;
  while (std::getline(in, line) && line != "end_header") {
    if (line.rfind("format ", 0) == 0) header.format = line.substr(7);
    if (line.rfind("element vertex ", 0) == 0) header.vertices = std::stol(line.substr(15));
    if (line.rfind("element face ", 0) == 0) header.faces = std::stol(line.substr(13));
    if (line.rfind("property ", 0) == 0) header.properties += line.substr(line.rfind(' ') + 1) + " ";
  }
  return header;
}

// One test (each ctest entry is its own process): train once, then export every way.
TEST(CliExport, MeshPointsCamerasAndViewer) {
  const fs::path dir = MakeTestTempDir();
  const std::string nerf = NerfBinary();
  // The scene copied, so that the test can move it away afterwards.
  fs::copy(kLego, dir / "lego", fs::copy_options::recursive);
  const CommandResult train = RunCommand(nerf + " train --data " + (dir / "lego").string() + " -o " +
                                         (dir / "train").string() + " --steps 300 --seed 1");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  const std::string checkpoint = (dir / "train" / "final.ckpt").string();

  for (const char* extension : {".glb"}) {
    const fs::path out = dir / (std::string("mesh") + extension);
    const CommandResult other = RunCommand(nerf + " export mesh --checkpoint " + checkpoint +
                                           " --triangles 5000 --views 20 -o " + out.string());
    ASSERT_EQ(other.exit_code, 0) << other.output;
    // The voxels as fine as the triangle budget allows.
    std::smatch mesh_line;
    ASSERT_TRUE(std::regex_search(other.output, mesh_line,
                                  std::regex("Mesh: \\d+ vertices, (\\d+) triangles of the scene's box, from the "
                                             "field's density at level [0-9.e+-]+ \\(silhouette IoU [0-9.]+\\), (\\d+) voxels across")))
        << other.output;
    EXPECT_LE(std::stoi(mesh_line[1]), 5000);
    EXPECT_GT(std::stoi(mesh_line[1]), 2500);
    EXPECT_GE(std::stoi(mesh_line[2]), 32);
    EXPECT_GT(fs::file_size(out), 10000u) << out;
  }

  const CommandResult points = RunCommand(nerf + " export points --checkpoint " + checkpoint +
                                          " --points 5000 --views 20 -o " + (dir / "points.ply").string());
  ASSERT_EQ(points.exit_code, 0) << points.output;
  const PlyHeader points_header = ReadPlyHeader(dir / "points.ply");
  EXPECT_EQ(points_header.format.rfind("binary_little_endian", 0), 0u);
  EXPECT_GT(points_header.vertices, 2000);
  EXPECT_LE(points_header.vertices, 5000);
  EXPECT_NE(points_header.properties.find("nx ny nz"), std::string::npos) << points_header.properties;
  EXPECT_NE(points_header.properties.find("red green blue"), std::string::npos) << points_header.properties;

  // Cameras in the input's frame: the same matrices as the scene's own transforms.
  const CommandResult cameras =
      RunCommand(nerf + " export cameras --checkpoint " + checkpoint + " -o " + (dir / "cameras").string());
  ASSERT_EQ(cameras.exit_code, 0) << cameras.output;
  EXPECT_TRUE(fs::exists(dir / "cameras" / "poses_bounds.npy"));
  const auto exported = nlohmann::json::parse(ReadFileToString((dir / "cameras" / "transforms.json").string()));
  const auto input = nlohmann::json::parse(ReadFileToString(kLego + "/transforms_train.json"));
  ASSERT_EQ(exported["frames"].size(), 125u);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      EXPECT_NEAR(exported["frames"][0]["transform_matrix"][r][c].get<double>(),
                  input["frames"][0]["transform_matrix"][r][c].get<double>(), 1e-6);
    }
  }

  // Everything, and the viewer in a browser: it loads with no error, draws something, and its view
  // from the first training camera shows the mesh where the field is opaque.
  const CommandResult all = RunCommand(nerf + " export all --checkpoint " + checkpoint +
                                       " --resolution 128 --points 20000 -o " + (dir / "all").string());
  ASSERT_EQ(all.exit_code, 0) << all.output;
  for (const char* file : {"export/mesh.ply", "export/points.ply", "export/cameras/transforms.json",
                           "viewer/index.html", "viewer/lib/three.min.js", "viewer/data_mesh.js"}) {
    EXPECT_TRUE(fs::exists(dir / "all" / file)) << file;
  }
  const PlyHeader mesh_header = ReadPlyHeader(dir / "all" / "export" / "mesh.ply");
  EXPECT_EQ(mesh_header.format.rfind("binary_little_endian", 0), 0u) << mesh_header.format;
  EXPECT_GT(mesh_header.vertices, 1000);
  EXPECT_GT(mesh_header.faces, 1000);
  EXPECT_NE(mesh_header.properties.find("red green blue"), std::string::npos) << mesh_header.properties;
  const fs::path page = dir / "all" / "viewer" / "index.html";
  const BrowserResult browser = LoadInBrowser(page, dir / "browser");
  ASSERT_TRUE(browser.ran) << browser.log;
  for (const std::string& line : browser.console) EXPECT_EQ(line.find("rror"), std::string::npos) << line;
  EXPECT_NE(browser.dom.find("ok: mesh"), std::string::npos) << browser.dom.substr(0, 2000);
  const cv::Mat shot = cv::imread(browser.screenshot.string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(shot.empty());
  cv::Scalar mean, deviation;
  cv::meanStdDev(shot, mean, deviation);
  EXPECT_GT(deviation[0], 10.0) << "blank screenshot";

  const int scale = 4;  // lego_small is 100x100; the window 400x400
  const fs::path silhouette_png = dir / "silhouette.png";
  RunCommand(ChromiumCommand(dir / "profile_silhouette") + " --window-size=400,400 --screenshot=" +
             silhouette_png.string() + " 'file://" + fs::absolute(page).string() + "#silhouette'");
  const cv::Mat silhouette = cv::imread(silhouette_png.string(), cv::IMREAD_COLOR);
  ASSERT_EQ(silhouette.cols, 400);
  ASSERT_EQ(silhouette.rows, 400);
  const Checkpoint loaded_checkpoint = LoadCheckpoint(checkpoint);
  const CheckpointInfo info = ParseCheckpointMetadata(loaded_checkpoint, checkpoint);
  const LoadedScene scene = LoadSceneForTraining(info.data_dir, info.config, /*load_images=*/false);
  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &scene.prepared);
  model->LoadState(loaded_checkpoint);
  const PreparedView& first = scene.prepared.views[scene.prepared.ViewsInSplit(Split::kTrain)[0]];
  PinholeCamera camera = first.camera;
  camera.width *= scale;
  camera.height *= scale;
  camera.fx *= scale;
  camera.fy *= scale;
  camera.cx *= scale;
  camera.cy *= scale;
  const RenderedImage field = model->Render(camera, first.world_from_cam);
  // The viewer draws the mesh where it is (its own z-buffer silhouette from that camera), and the
  // mesh stands where the field is opaque. On this 100x100 scene after 300 steps (a step costs what
  // it costs on the 800x800 lego) the field's edges are still fog, which the level chosen by the
  // training views' silhouettes follows (pipeline/density_surface.h); the 800x800 lego's figures,
  // against the photos' alpha and the field, are in docs/EVIDENCE.md.
  open3d::geometry::TriangleMesh mesh_file;
  ASSERT_TRUE(open3d::io::ReadTriangleMesh((dir / "all" / "export" / "mesh.ply").string(), mesh_file));
  const MeshRaster raster = DrawMesh(mesh_file.vertices_, mesh_file.triangles_, camera, first.world_from_cam);
  int viewer_and_mesh = 0, viewer_or_mesh = 0, mesh_and_field = 0, mesh_or_field = 0;
  int viewer_and_field = 0, viewer_or_field = 0;
  for (int y = 0; y < 400; ++y) {
    for (int x = 0; x < 400; ++x) {
      const cv::Vec3b bgr = silhouette.at<cv::Vec3b>(y, x);
      const bool viewer_here = !(bgr[0] > 200 && bgr[1] < 60 && bgr[2] > 200);  // not the key colour 0xff00ff
      const bool mesh_here = std::isfinite(raster.depth[y * 400 + x]);
      const bool field_here = field.opacity[y * 400 + x] >= 0.5f;
      viewer_and_mesh += viewer_here && mesh_here;
      viewer_or_mesh += viewer_here || mesh_here;
      mesh_and_field += mesh_here && field_here;
      mesh_or_field += mesh_here || field_here;
      viewer_and_field += viewer_here && field_here;
      viewer_or_field += viewer_here || field_here;
    }
  }
  ASSERT_GT(viewer_or_mesh, 1000);
  EXPECT_GE(static_cast<double>(viewer_and_mesh) / viewer_or_mesh, 0.95) << viewer_and_mesh << " / " << viewer_or_mesh;
  EXPECT_GE(static_cast<double>(mesh_and_field) / mesh_or_field, 0.9) << mesh_and_field << " / " << mesh_or_field;
  EXPECT_GE(static_cast<double>(viewer_and_field) / viewer_or_field, 0.9)
      << viewer_and_field << " / " << viewer_or_field;
  std::printf("first camera, IoU: viewer-mesh %.4f, mesh-field %.4f, viewer-field %.4f\n",
              static_cast<double>(viewer_and_mesh) / viewer_or_mesh, static_cast<double>(mesh_and_field) / mesh_or_field,
              static_cast<double>(viewer_and_field) / viewer_or_field);

  // Bad input: named, with the accepted range; an existing output replaced whole.
  auto expect_refused = [&](const std::string& args, const std::string& message) {
    const CommandResult result = RunCommand(nerf + " export " + args);
    EXPECT_NE(result.exit_code, 0) << args;
    EXPECT_NE(result.output.find(message), std::string::npos) << args << "\n" << result.output;
  };
  expect_refused("mesh --checkpoint " + checkpoint + " --resolution 10 -o " + (dir / "bad.ply").string(),
                 "--resolution: expected voxels across the subject in [32, 2048] (0: as fine as --triangles allows), got 10");
  expect_refused("mesh --checkpoint " + checkpoint + " --triangles 5 -o " + (dir / "bad.ply").string(),
                 "--triangles: expected an integer in [1000, 20000000], got 5");
  expect_refused("points --checkpoint " + checkpoint + " -o " + (dir / "bad.obj").string(), "give a .ply path");
  EXPECT_FALSE(fs::exists(dir / "bad.ply"));
  const auto before = fs::file_size(dir / "mesh.glb");
  ASSERT_EQ(RunCommand(nerf + " export mesh --checkpoint " + checkpoint +
                       " --resolution 48 --triangles 2000 --views 10 -o " + (dir / "mesh.glb").string())
                .exit_code,
            0);
  EXPECT_LT(fs::file_size(dir / "mesh.glb"), before);  // replaced whole by the smaller mesh
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
  fs::rename(dir / "lego", dir / "lego_moved");
  expect_refused("mesh --checkpoint " + checkpoint + " -o " + (dir / "moved.ply").string(),
                 "give the folder where it is now with --data");
  const CommandResult moved = RunCommand(nerf + " export cameras --checkpoint " + checkpoint + " --data " +
                                         (dir / "lego_moved").string() + " -o " + (dir / "moved_cameras").string());
  EXPECT_EQ(moved.exit_code, 0) << moved.output;
}

}  // namespace
}  // namespace nerf
