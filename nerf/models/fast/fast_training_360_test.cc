// A synthetic 360 capture: a textured ball resting on a textured floor, seen by cameras walking
// round it, inside a textured background sphere far beyond the cameras (a room all around). The
// scene setup must choose the contracted space, and the fast field must learn subject and
// background: held-out views reach a stated PSNR, the background's pixels included.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>

#include "nerf/cameras/scene_setup.h"
#include "nerf/models/fast/fast_model.h"
#include "util/test_texture.h"

namespace nerf {
namespace {

constexpr double kBallRadius = 0.6, kRoomRadius = 9.0, kCameraRadius = 2.2;

// Distance along the unit ray (o, d) to the sphere of radius r around the origin: the near hit
// from outside, the far one from inside; -1 if missed.
double HitSphere(const Eigen::Vector3d& o, const Eigen::Vector3d& d, double r) {
  const double b = o.dot(d), c = o.squaredNorm() - r * r, disc = b * b - c;
  if (disc < 0) return -1;
  const double near = -b - std::sqrt(disc), far = -b + std::sqrt(disc);
  return near > 0 ? near : far > 0 ? far : -1;
}

// Colour of a point on a sphere from its direction (longitude, latitude) and a seed per sphere.
void SphereColour(const Eigen::Vector3d& p, int seed, float* rgb) {
  const double longitude = std::atan2(p.y(), p.x()), latitude = std::asin(std::clamp(p.z() / p.norm(), -1.0, 1.0));
  for (int c = 0; c < 3; ++c) rgb[c] = static_cast<float>(0.15 + 0.8 * Noise(2 * longitude, 2 * latitude, seed + 7 * c));
}

Scene MakeBallInARoom(int n_views, int width, int height) {
  Scene scene;
  scene.source = "synthetic ball in a room";
  const double focal = 0.9 * width;
  for (int v = 0; v < n_views; ++v) {
    const double angle = 2 * M_PI * v / n_views, z = v % 2 ? 0.5 : -0.1;
    const Eigen::Vector3d centre(kCameraRadius * std::cos(angle), kCameraRadius * std::sin(angle), z);
    // Look at the ball, z up (our camera axes: x right, y up, looking down -z).
    const Eigen::Vector3d backwards = centre.normalized();
    const Eigen::Vector3d right = Eigen::Vector3d::UnitZ().cross(backwards).normalized();
    View view;
    view.name = "view_" + std::to_string(v);
    view.world_from_cam.block<3, 1>(0, 0) = right;
    view.world_from_cam.block<3, 1>(0, 1) = backwards.cross(right);
    view.world_from_cam.block<3, 1>(0, 2) = backwards;
    view.world_from_cam.block<3, 1>(0, 3) = centre;
    view.camera = {width, height, focal, focal, 0.5 * width, 0.5 * height};
    view.near = kCameraRadius - kBallRadius;
    view.far = kRoomRadius + kCameraRadius;
    view.split = v % 8 == 0 ? Split::kTest : Split::kTrain;
    view.image = Image(width, height, 3);
    for (int y = 0; y < height; ++y) {
      for (int x = 0; x < width; ++x) {
        const Eigen::Vector3d d = (view.world_from_cam.block<3, 3>(0, 0) *
                                   Eigen::Vector3d((x + 0.5 - 0.5 * width) / focal, -(y + 0.5 - 0.5 * height) / focal, -1))
                                      .normalized();
        float* rgb = &view.image.pixels[3 * (static_cast<size_t>(y) * width + x)];
        const double ball = HitSphere(centre, d, kBallRadius), room = HitSphere(centre, d, kRoomRadius);
        const double floor = d.z() < 0 ? (-kBallRadius - centre.z()) / d.z() : -1;
        if (ball > 0) {
          SphereColour(centre + ball * d, 1, rgb);
        } else if (floor > 0 && floor < room) {
          const Eigen::Vector3d p = centre + floor * d;
          for (int c = 0; c < 3; ++c) rgb[c] = static_cast<float>(0.2 + 0.7 * Noise(0.5 * p.x(), 0.5 * p.y(), 90 + 5 * c));
        } else {
          SphereColour(centre + room * d, 50, rgb);
        }
      }
    }
    scene.views.push_back(std::move(view));
  }
  std::vector<Eigen::Matrix4d> poses;
  for (const View& view : scene.views) poses.push_back(view.world_from_cam);
  scene.kind = ClassifyCameraLayout(poses);
  scene.near = kCameraRadius - kBallRadius;
  scene.far = kRoomRadius + kCameraRadius;
  return scene;
}

TEST(FastTraining360, LearnsSubjectAndBackgroundInContractedSpace) {
  const Scene raw = MakeBallInARoom(48, 64, 48);
  ASSERT_EQ(raw.kind, SceneKind::k360);
  const PreparedScene scene = PrepareScene(raw, {});
  ASSERT_TRUE(scene.space.contracted);
  ASSERT_FALSE(scene.white_background);
  // Normalised: the ball at the centre, the farthest camera on the unit cube, the room beyond it.
  EXPECT_LT(FocusPoint(scene).norm(), 0.05);
  double farthest = 0;
  for (const PreparedView& view : scene.views) {
    farthest = std::max(farthest, view.world_from_cam.block<3, 1>(0, 3).lpNorm<Eigen::Infinity>());
  }
  EXPECT_NEAR(farthest, 1.0, 1e-9);
  EXPECT_GT(kRoomRadius * scene.scale, 3.0);

  FastModelConfig config;
  config.field.grid.log2_table_size = 16;
  config.field.grid.finest_resolution = 512;
  config.batch_samples = 1 << 16;
  config.seed = 5;
  FastModel model(config, &scene);
  const std::vector<int> test_views = scene.ViewsInSplit(Split::kTest);
  auto held_out_psnr = [&] {
    double mse = 0;
    for (int v : test_views) {
      const PreparedView& view = scene.views[v];
      mse += MeanSquaredError(model.Render(view.camera, view.world_from_cam).rgb, view.rgb);
    }
    return Psnr(mse / test_views.size());
  };
  const double initial = held_out_psnr();
  const auto start = std::chrono::steady_clock::now();
  for (int step = 0; step < 400; ++step) model.Step();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double final_psnr = held_out_psnr();
  std::cout << "held-out PSNR " << initial << " -> " << final_psnr << " dB in 400 steps, " << seconds << " s; "
            << model.Describe() << "\n";
  // Measured: 19.9 -> 27.8 dB in 400 steps (20 s on 2 cores), the background 28.2 dB. Without
  // the contraction's far shell the room could not be represented; a broken gradient stays near 20.
  EXPECT_GT(final_psnr, 25.0);
  // The background (every pixel that misses the ball) is learnt too, not left as fog.
  const PreparedView& view = scene.views[test_views[1]];
  const RenderedImage image = model.Render(view.camera, view.world_from_cam);
  double se = 0;
  int n = 0;
  const Eigen::Vector3d centre = raw.views[test_views[1]].world_from_cam.block<3, 1>(0, 3);
  for (int y = 0; y < view.camera.height; ++y) {
    for (int x = 0; x < view.camera.width; ++x) {
      const Eigen::Vector3d d = (raw.views[test_views[1]].world_from_cam.block<3, 3>(0, 0) *
                                 Eigen::Vector3d((x + 0.5 - 32) / view.camera.fx, -(y + 0.5 - 24) / view.camera.fy, -1))
                                    .normalized();
      if (HitSphere(centre, d, kBallRadius) > 0) continue;
      for (int c = 0; c < 3; ++c) {
        const double e = image.rgb.at(x, y, c) - view.rgb.at(x, y, c);
        se += e * e;
      }
      n += 3;
    }
  }
  ASSERT_GT(n, 1000);
  std::cout << "background PSNR " << Psnr(se / n) << " dB\n";
  EXPECT_GT(Psnr(se / n), 25.0);
}

}  // namespace
}  // namespace nerf
