#include "sfm/isolated_cameras.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "datasets/camera_conventions.h"

namespace nerf {
namespace {

// n cameras on a circle of radius 4 around the origin, as a walk around a subject.
std::vector<Eigen::Vector3d> Ring(int n) {
  std::vector<Eigen::Vector3d> centres;
  for (int i = 0; i < n; ++i) {
    const double angle = 2 * M_PI * i / n;
    centres.emplace_back(4 * std::cos(angle), 4 * std::sin(angle), 0.1 * (i % 3));
  }
  return centres;
}

TEST(FindIsolatedCameras, FindsTheCameraFarFromTheWalk) {
  // Spacing ~0.42; one camera inside the ring, above the subject.
  std::vector<Eigen::Vector3d> centres = Ring(60);
  centres.insert(centres.begin() + 17, Eigen::Vector3d(0.5, -1.0, 2.5));
  const std::vector<IsolatedCamera> isolated = FindIsolatedCameras(centres, 5);
  ASSERT_EQ(isolated.size(), 1u);
  EXPECT_EQ(isolated[0].index, 17u);
  EXPECT_GT(isolated[0].isolation, 5);
}

TEST(FindIsolatedCameras, KeepsEvenWalksTwoGroupsAndSmallSets) {
  EXPECT_TRUE(FindIsolatedCameras(Ring(60), 5).empty());
  // Two separate walks (the subject shot from two sides): every camera has neighbours.
  std::vector<Eigen::Vector3d> two = Ring(30);
  for (const Eigen::Vector3d& c : Ring(30)) two.push_back(c + Eigen::Vector3d(40, 0, 0));
  EXPECT_TRUE(FindIsolatedCameras(two, 5).empty());
  // Too few cameras for a typical spacing, and the test turned off.
  std::vector<Eigen::Vector3d> few = Ring(6);
  few.emplace_back(30, 0, 0);
  EXPECT_TRUE(FindIsolatedCameras(few, 5).empty());
  std::vector<Eigen::Vector3d> far = Ring(60);
  far.emplace_back(30, 0, 0);
  EXPECT_EQ(FindIsolatedCameras(far, 5).size(), 1u);
  EXPECT_TRUE(FindIsolatedCameras(far, 0).empty());
}

TEST(FindIsolatedCameras, PhotosFromOneSpotHaveNoneIsolated) {
  std::vector<Eigen::Vector3d> centres(10, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(FindIsolatedCameras(centres, 5).empty());
  EXPECT_TRUE(FindCaptureOrderJumps(centres, 5).empty());
}

TEST(FindCaptureOrderJumps, FindsTheCameraThatLandsAcrossTheWalk) {
  // Camera 17 of a walk registered on the far side of the ring, next to camera 47: it has a close
  // neighbour, so it is not isolated, but it is ~8 m from the photos taken before and after it.
  std::vector<Eigen::Vector3d> centres = Ring(60);
  centres[17] = centres[47] + Eigen::Vector3d(0.05, 0.05, 0);
  EXPECT_TRUE(FindIsolatedCameras(centres, 5).empty());
  const std::vector<IsolatedCamera> jumps = FindCaptureOrderJumps(centres, 5);
  ASSERT_EQ(jumps.size(), 1u);
  EXPECT_EQ(jumps[0].index, 17u);
  EXPECT_GT(jumps[0].isolation, 5);
  EXPECT_TRUE(FindCaptureOrderJumps(centres, 0).empty());
}

TEST(FindCaptureOrderJumps, KeepsEvenWalksASecondSweepAndTheEnds) {
  EXPECT_TRUE(FindCaptureOrderJumps(Ring(60), 5).empty());
  // A second sweep begun elsewhere: one long step between two walks, which no camera makes twice.
  std::vector<Eigen::Vector3d> two = Ring(30);
  for (const Eigen::Vector3d& c : Ring(30)) two.push_back(c + Eigen::Vector3d(0, 0, 10));
  EXPECT_TRUE(FindCaptureOrderJumps(two, 5).empty());
  // A video that holds still, then moves fast: long steps, but each photo's walk goes on.
  std::vector<Eigen::Vector3d> pan;
  for (int i = 0; i < 40; ++i) pan.emplace_back(0.001 * i, 0, 0);
  for (int i = 1; i <= 20; ++i) pan.emplace_back(0.04 + 0.5 * i, 0.01 * (i % 2), 0);
  EXPECT_TRUE(FindCaptureOrderJumps(pan, 5).empty());
  // The last camera far away has one neighbour in capture order (FindIsolatedCameras' case).
  std::vector<Eigen::Vector3d> far_end = Ring(60);
  far_end.back() = Eigen::Vector3d(0, 0, 30);
  EXPECT_TRUE(FindCaptureOrderJumps(far_end, 5).empty());
}

// A COLMAP model of cameras at `centres`, each turned to look at the origin, so that COLMAP's
// cam_from_world translation (-R c) differs from the centre.
ColmapModel ModelOfCameras(const std::vector<Eigen::Vector3d>& centres) {
  ColmapModel model;
  for (size_t i = 0; i < centres.size(); ++i) {
    const Eigen::Vector3d backwards = centres[i].normalized();
    const Eigen::Vector3d right = Eigen::Vector3d::UnitZ().cross(backwards).normalized();
    Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
    world_from_cam.block<3, 1>(0, 0) = right;  // OpenGL axes: x right, y up, z backwards
    world_from_cam.block<3, 1>(0, 1) = backwards.cross(right);
    world_from_cam.block<3, 1>(0, 2) = backwards;
    world_from_cam.block<3, 1>(0, 3) = centres[i];
    ColmapImage image;
    image.image_id = static_cast<uint32_t>(i + 1);
    char name[32];
    std::snprintf(name, sizeof(name), "photo_%03zu.jpg", i);  // names that sort in capture order
    image.name = name;
    ColmapFromWorldFromCam(world_from_cam, &image.cam_from_world_rotation, &image.cam_from_world_translation);
    model.images[image.image_id] = image;
  }
  return model;
}

TEST(RemoveIsolatedImages, RemovesTheImageOfTheIsolatedCameraCentre) {
  std::vector<Eigen::Vector3d> centres = Ring(40);
  centres.emplace_back(0.3, 0.2, 3.0);  // above the subject, inside the ring
  ColmapModel model = ModelOfCameras(centres);
  const std::vector<RemovedImage> removed = RemoveIsolatedImages(5, /*in_capture_order=*/false, &model);
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_EQ(removed[0].name, "photo_040.jpg");
  EXPECT_GT(removed[0].isolation, 5);
  EXPECT_FALSE(removed[0].capture_order_jump);
  EXPECT_EQ(model.images.size(), 40u);
  EXPECT_EQ(model.images.count(41), 0u);

  ColmapModel ring = ModelOfCameras(Ring(40));
  EXPECT_TRUE(RemoveIsolatedImages(5, /*in_capture_order=*/true, &ring).empty());
  EXPECT_EQ(ring.images.size(), 40u);
}

TEST(RemoveIsolatedImages, RemovesTheCameraThatJumpsAcrossTheWalkOnlyForPhotosInCaptureOrder) {
  std::vector<Eigen::Vector3d> centres = Ring(40);
  centres[12] = centres[32] + Eigen::Vector3d(0.05, 0.05, 0);
  // Ids out of name order (COLMAP numbers images as it registers them): the order is the names'.
  ColmapModel unordered = ModelOfCameras(centres);
  EXPECT_TRUE(RemoveIsolatedImages(5, /*in_capture_order=*/false, &unordered).empty());
  ColmapModel model;
  for (const auto& [id, image] : ModelOfCameras(centres).images) {
    ColmapImage renumbered = image;
    renumbered.image_id = 1000 - id;
    model.images[renumbered.image_id] = renumbered;
  }
  const std::vector<RemovedImage> removed = RemoveIsolatedImages(5, /*in_capture_order=*/true, &model);
  ASSERT_EQ(removed.size(), 1u);
  EXPECT_EQ(removed[0].name, "photo_012.jpg");
  EXPECT_GT(removed[0].isolation, 5);
  EXPECT_TRUE(removed[0].capture_order_jump);
  EXPECT_EQ(model.images.size(), 39u);
}

}  // namespace
}  // namespace nerf
