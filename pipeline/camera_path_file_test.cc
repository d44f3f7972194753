#include "pipeline/camera_path_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "nerf/cameras/rays.h"
#include "pipeline/camera_export.h"
#include "pipeline/session.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

// Pictures of a unit sphere at the origin, ray-cast: colour = its normal * 0.5 + 0.5, white where
// the ray misses. A known scene that needs no training.
RenderedImage RenderUnitSphere(const PinholeCamera& camera, const Eigen::Matrix4d& world_from_cam) {
  RenderedImage image(camera.width, camera.height);
  for (int j = 0; j < camera.height; ++j) {
    for (int i = 0; i < camera.width; ++i) {
      const Ray<double> ray = CameraRay(camera, world_from_cam, i, j, RaySpace{});
      const Eigen::Vector3d o(ray.origin[0], ray.origin[1], ray.origin[2]);
      const Eigen::Vector3d d = Eigen::Vector3d(ray.direction[0], ray.direction[1], ray.direction[2]).normalized();
      const double b = o.dot(d), disc = b * b - (o.squaredNorm() - 1);
      for (int c = 0; c < 3; ++c) image.rgb.at(i, j, c) = 1.0f;
      if (disc < 0) continue;
      const Eigen::Vector3d normal = o + (-b - std::sqrt(disc)) * d;
      for (int c = 0; c < 3; ++c) image.rgb.at(i, j, c) = static_cast<float>(0.5 * normal[c] + 0.5);
    }
  }
  return image;
}

std::string Write(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
  return path.string();
}

// A hand-written path: two cameras 3 units from a unit sphere, a 90-degree vertical field of view,
// the first on +z looking down -z, the second on +x turned to look down -x (its x axis -z). Each
// sees the sphere as a disc of radius f tan(asin(1/3)) pixels (f = H / 2 for 90 degrees) about the
// image centre, and at the centre the sphere's point that faces it: normal +z, then +x.
TEST(CameraPathFile, HandWrittenPathRendersWhatItSays) {
  const fs::path dir = MakeTestTempDir();
  const std::string file = Write(dir / "path.json", R"({
    "camera_type": "perspective", "render_width": 64, "render_height": 48, "fps": 24,
    "keyframes": [], "seconds": 1,
    "camera_path": [
      {"camera_to_world": [1, 0, 0, 0,   0, 1, 0, 0,   0, 0, 1, 3,   0, 0, 0, 1], "fov": 90, "aspect": 1.333},
      {"camera_to_world": [0, 0, 1, 3,   0, 1, 0, 0,  -1, 0, 0, 0,   0, 0, 0, 1], "fov": 90, "aspect": 1.333}
    ]})");
  const CameraPathFile path = ReadCameraPathFile(file);
  ASSERT_EQ(path.cameras.size(), 2u);
  EXPECT_EQ(path.fps, 24);
  PreparedScene scene;  // a synthetic scene: its frame is the input's
  const std::vector<RenderFrame> frames = RenderFramesOf(path, scene);
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].camera.width, 64);
  EXPECT_EQ(frames[0].camera.height, 48);
  EXPECT_NEAR(frames[0].camera.fy, 24.0, 1e-12);
  EXPECT_NEAR(frames[0].camera.fx, 24.0, 1e-12);
  const double radius = 24.0 * std::tan(std::asin(1.0 / 3));
  for (int f = 0; f < 2; ++f) {
    const RenderedImage image = RenderUnitSphere(frames[f].camera, frames[f].world_from_cam);
    // Pixel centres are at i + 0.5: (31, 23) and (32, 24) straddle the image centre (32, 24).
    const float facing = image.rgb.at(32, 24, f == 0 ? 2 : 0);
    EXPECT_NEAR(facing, 1.0, 0.01) << f;
    EXPECT_NEAR(image.rgb.at(32, 24, 1), 0.5, 0.05) << f;
    int inside = 0;
    for (int j = 0; j < 48; ++j) {
      for (int i = 0; i < 64; ++i)
        inside += image.rgb.at(i, j, 0) + image.rgb.at(i, j, 1) + image.rgb.at(i, j, 2) < 2.999;
    }
    EXPECT_NEAR(inside, M_PI * radius * radius, 0.06 * M_PI * radius * radius) << f;
    // Up is up: the top of the disc shows normals with +y, the bottom -y.
    EXPECT_GT(image.rgb.at(32, static_cast<int>(24 - 0.8 * radius), 1), 0.7) << f;
    EXPECT_LT(image.rgb.at(32, static_cast<int>(24 + 0.8 * radius), 1), 0.3) << f;
  }
  // 4x4 rows are read alike.
  const std::string rows = Write(dir / "rows.json", R"({"render_width": 8, "render_height": 8, "camera_path": [
      {"camera_to_world": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 3], [0, 0, 0, 1]], "fov": 90}]})");
  EXPECT_EQ(ReadCameraPathFile(rows).cameras[0].camera_to_world, path.cameras[0].camera_to_world);
}

// The frames of a path written and read back are the same to the bit, in a scene whose
// normalisation is not the identity (the embedded fern: scaled and re-centred).
TEST(CameraPathFile, WrittenAndReadBackGivesTheSameFramesBitForBit) {
  PipelineConfig config;
  config.llff_downsample = 1;
  const LoadedScene loaded = LoadSceneForTraining(EmbeddedDataDir() + "/fern", config, /*load_images=*/false);
  const PreparedScene& scene = loaded.prepared;
  ASSERT_NE(scene.scale, 1.0);
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  const CameraPathFile written = PathFileFromPoses(scene, poses, 120, 90, 47.5);
  // In the input's frame: the loaded scene's poses.
  for (size_t v = 0; v < poses.size(); ++v) {
    EXPECT_LT((written.cameras[v].camera_to_world - loaded.scene.views[v].world_from_cam).norm(), 1e-9);
  }
  const fs::path file = MakeTestTempDir() / "camera_path.json";
  WriteCameraPathFile(file.string(), written);
  const CameraPathFile read = ReadCameraPathFile(file.string());
  const std::vector<RenderFrame> a = RenderFramesOf(written, scene), b = RenderFramesOf(read, scene);
  ASSERT_EQ(a.size(), b.size());
  for (size_t f = 0; f < a.size(); ++f) {
    EXPECT_EQ(a[f].world_from_cam, b[f].world_from_cam) << f;  // exact
    EXPECT_EQ(a[f].camera.fy, b[f].camera.fy) << f;
    EXPECT_EQ(a[f].camera.width, 120);
    EXPECT_LT((a[f].world_from_cam - poses[f]).norm(), 1e-9);  // and where the cameras were
  }
}

// Each bad file is refused with the file and the entry named.
TEST(CameraPathFile, BadFilesAreRefusedNamingTheEntry) {
  const fs::path dir = MakeTestTempDir();
  const std::string good_camera = R"({"camera_to_world": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1], "fov": 60})";
  auto expect_refused = [&](const std::string& name, const std::string& text, const std::string& message) {
    const std::string file = Write(dir / name, text);
    try {
      ReadCameraPathFile(file);
      ADD_FAILURE() << name << " was accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(file), std::string::npos) << what;
      EXPECT_NE(what.find(message), std::string::npos) << what;
    }
  };
  const std::string head = R"({"render_width": 8, "render_height": 8, "camera_path": [)" + good_camera + ", ";
  expect_refused("scaled.json",
                 head + R"({"camera_to_world": [2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1], "fov": 60}]})",
                 "camera_path[1].camera_to_world: not a rigid transform");
  expect_refused("mirrored.json",
                 head + R"({"camera_to_world": [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1], "fov": 60}]})",
                 "camera_path[1].camera_to_world: not a rigid transform");
  expect_refused("columns.json",
                 head + R"({"camera_to_world": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 3, 1], "fov": 60}]})",
                 "camera_path[1].camera_to_world: last row must be 0 0 0 1");
  expect_refused("short.json", head + R"({"camera_to_world": [1, 0, 0], "fov": 60}]})",
                 "camera_path[1].camera_to_world: expected 16 numbers");
  expect_refused("no_fov.json", head + R"({"camera_to_world": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1]}]})",
                 "missing field camera_path[1].fov");
  expect_refused("no_matrix.json", head + R"({"fov": 60}]})", "missing field camera_path[1].camera_to_world");
  expect_refused("fov0.json",
                 head + R"({"camera_to_world": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1], "fov": 0}]})",
                 "camera_path[1].fov: expected a vertical field of view in degrees in (0, 180), got 0");
  expect_refused("fov180.json",
                 head + R"({"camera_to_world": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 3, 0, 0, 0, 1], "fov": 180}]})",
                 "camera_path[1].fov: expected a vertical field of view in degrees in (0, 180), got 180");
  expect_refused("no_width.json", R"({"render_height": 8, "camera_path": [)" + good_camera + "]}",
                 "missing field render_width");
  expect_refused("zero_height.json", R"({"render_width": 8, "render_height": 0, "camera_path": [)" + good_camera + "]}",
                 "render_height: expected a whole number of pixels");
  expect_refused("empty.json", R"({"render_width": 8, "render_height": 8, "camera_path": []})",
                 "camera_path: expected a non-empty list");
  expect_refused(
      "fisheye.json",
      R"({"camera_type": "fisheye", "render_width": 8, "render_height": 8, "camera_path": [)" + good_camera + "]}",
      "only perspective cameras");
  expect_refused("broken.json", R"({"render_width": 8,)", "not valid JSON");
}

}  // namespace
}  // namespace nerf
