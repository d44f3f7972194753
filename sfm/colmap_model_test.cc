#include "sfm/colmap_model.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "datasets/camera_conventions.h"
#include "sfm/llff_export.h"
#include "util/error.h"
#include "util/test_util.h"

namespace nerf {
namespace {
namespace fs = std::filesystem;

// Two cameras looking down -z of the world from z = 5 and z = 6, and points around the origin.
ColmapModel TwoViewModel() {
  ColmapModel model;
  model.cameras[1] = {1, "SIMPLE_RADIAL", 640, 480, {500.0, 320.0, 240.0, 0.01}};
  for (uint32_t id : {1u, 2u}) {
    ColmapImage image;
    image.image_id = id;
    image.camera_id = 1;
    image.name = id == 1 ? "b.jpg" : "a.jpg";  // names out of id order
    // COLMAP camera looking down world -z: x right, y down, z forward = world (1, -1, -1) axes.
    image.cam_from_world_rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
    const Eigen::Vector3d centre(0.1 * id, 0.0, 4.0 + id);
    image.cam_from_world_translation = -(image.cam_from_world_rotation * centre);
    model.images[id] = image;
  }
  for (uint64_t p = 0; p < 200; ++p) {
    ColmapPoint point;
    point.xyz = Eigen::Vector3d(0.01 * p - 1.0, 0.005 * p, -0.1 * static_cast<double>(p % 10));
    point.error = 0.5;
    point.image_ids = {1, 2};
    model.points[p + 1] = point;
    model.images[1].point3d_ids.push_back(p + 1);
    model.images[2].point3d_ids.push_back(p + 1);
  }
  return model;
}

TEST(ColmapModel, BinaryRoundTrip) {
  const fs::path dir = MakeTestTempDir();
  const ColmapModel model = TwoViewModel();
  WriteColmapBinaryModel(dir.string(), model);
  const ColmapModel back = ReadColmapModel(dir.string());
  ASSERT_EQ(back.cameras.size(), 1u);
  EXPECT_EQ(back.cameras.at(1).model, "SIMPLE_RADIAL");
  EXPECT_EQ(back.cameras.at(1).params, model.cameras.at(1).params);
  EXPECT_EQ(back.cameras.at(1).cx(), 320.0);
  ASSERT_EQ(back.images.size(), 2u);
  EXPECT_EQ(back.images.at(2).name, "a.jpg");
  EXPECT_TRUE(back.images.at(2).cam_from_world_rotation.isApprox(model.images.at(2).cam_from_world_rotation));
  EXPECT_EQ(back.images.at(2).point3d_ids.size(), 200u);
  EXPECT_EQ(back.points.size(), 200u);
  EXPECT_EQ(back.points.at(5).image_ids, (std::vector<uint32_t>{1, 2}));
  EXPECT_DOUBLE_EQ(back.MeanReprojectionError(), 0.5);
}

TEST(ColmapModel, ReadsTheTextModel) {
  const fs::path dir = MakeTestTempDir();
  std::ofstream(dir / "cameras.txt") << "# Camera list\n1 PINHOLE 640 480 500 510 320 240\n";
  std::ofstream(dir / "images.txt") << "# Image list\n"
                                       "1 1 0 0 0 0.5 0 0 1 first.png\n"
                                       "10.0 20.0 7 30.0 40.0 -1\n"
                                       "2 1 0 0 0 -0.5 0 0 1 second.png\n"
                                       "\n";
  std::ofstream(dir / "points3D.txt") << "# Points\n7 0.1 0.2 3.0 255 0 0 0.8 1 0 2 1\n";
  const ColmapModel model = ReadColmapModel(dir.string());
  EXPECT_EQ(model.cameras.at(1).fy(), 510.0);
  EXPECT_EQ(model.cameras.at(1).cy(), 240.0);
  ASSERT_EQ(model.images.size(), 2u);
  EXPECT_EQ(model.images.at(1).name, "first.png");
  EXPECT_EQ(model.images.at(1).num_points2d, 2u);
  EXPECT_EQ(model.images.at(1).point3d_ids, (std::vector<uint64_t>{7}));
  EXPECT_TRUE(model.images.at(2).point3d_ids.empty());
  EXPECT_EQ(model.points.at(7).image_ids, (std::vector<uint32_t>{1, 2}));
}

TEST(ColmapModel, RejectsTruncatedAndMissingModels) {
  const fs::path dir = MakeTestTempDir();
  WriteColmapBinaryModel(dir.string(), TwoViewModel());
  fs::resize_file(dir / "images.bin", fs::file_size(dir / "images.bin") / 2);
  EXPECT_INPUT_ERROR(ReadColmapModel(dir.string()), "images.bin: ");  // truncated or corrupt count
  EXPECT_INPUT_ERROR(ReadColmapModel(MakeTestTempDir().string()), "no COLMAP model");
}

TEST(LlffExport, SortsByNameAndConvertsThroughTheNamedConventions) {
  const ColmapModel model = TwoViewModel();
  const SceneIntrinsics intrinsics{640, 480, 500, 500, 320, 240, "PINHOLE"};
  const ExportedPoses poses = ExportLlffPoses(model, intrinsics);
  ASSERT_EQ(poses.names, (std::vector<std::string>{"a.jpg", "b.jpg"}));
  const ColmapImage& a = model.images.at(2);
  const Eigen::Matrix4d world_from_cam = WorldFromCamFromColmap(a.cam_from_world_rotation, a.cam_from_world_translation);
  EXPECT_TRUE(poses.poses_bounds.poses[0].isApprox(LlffFromWorldFromCam(world_from_cam, 480, 640, 500), 1e-12));
  // Camera 2 (a.jpg) sits at z = 6 looking down -z: it looks along -z, its LLFF "backwards" column is +z.
  EXPECT_NEAR(poses.poses_bounds.poses[0](2, 2), 1.0, 1e-12);
  EXPECT_NEAR(poses.poses_bounds.poses[0](2, 3), 6.0, 1e-12);
  // Depths of the points from z = 6: 6 - z in [6, 6.9].
  EXPECT_NEAR(poses.poses_bounds.bounds[0](0), 6.0, 0.01);
  EXPECT_NEAR(poses.poses_bounds.bounds[0](1), 6.9, 0.01);
  EXPECT_NE(TransformsJson(intrinsics, poses, poses.names).find("\"images/a.jpg\""), std::string::npos);
}

}  // namespace
}  // namespace nerf
