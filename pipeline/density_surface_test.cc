#include "pipeline/density_surface.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "nerf/models/stub_model.h"

namespace nerf {
namespace {

// A model whose field is a given density function of the prepared frame.
class DensityFunctionModel : public StubModel {
 public:
  explicit DensityFunctionModel(std::function<double(const Eigen::Vector3d&)> density, bool gives_densities = true)
      : density_(std::move(density)), gives_densities_(gives_densities) {}
  bool VolumeDensityAt(const float* points, size_t n, float* density) const override {
    if (!gives_densities_) return false;
    for (size_t k = 0; k < n; ++k) {
      density[k] = static_cast<float>(density_(Eigen::Vector3d(points[3 * k], points[3 * k + 1], points[3 * k + 2])));
    }
    return true;
  }

 private:
  std::function<double(const Eigen::Vector3d&)> density_;
  bool gives_densities_;
};

SubjectRegion Cube() {
  SubjectRegion subject;
  subject.bounded = true;
  subject.min = Eigen::Vector3d::Constant(-1);
  subject.max = Eigen::Vector3d::Constant(1);
  subject.description = "the cube [-1, 1]^3";
  return subject;
}

// log density k (r - |p - c|): the level set is the sphere of radius r - ln(level) / k.
TEST(DensitySurfaceTest, SphereStandsWhereTheDensityCrossesTheLevel) {
  const Eigen::Vector3d centre(0.1, -0.05, 0.02);
  const double k = 20, r = 0.6, voxel = 2.0 / 128;
  const DensityFunctionModel model([&](const Eigen::Vector3d& p) { return std::exp(k * (r - (p - centre).norm())); });
  DensitySurface surface;
  const double level = 50;
  ASSERT_TRUE(SurfaceFromDensity(model, Cube(), voxel, level, &surface));
  EXPECT_EQ(surface.level, level);
  const double radius = r - std::log(level) / k;
  ASSERT_GT(surface.mesh->vertices_.size(), 1000u);
  double worst = 0;
  for (const Eigen::Vector3d& v : surface.mesh->vertices_)
    worst = std::max(worst, std::abs((v - centre).norm() - radius));
  EXPECT_LT(worst, 0.05 * voxel);
  EXPECT_NEAR(surface.mesh->GetSurfaceArea(), 4 * M_PI * radius * radius, 0.01 * 4 * M_PI * radius * radius);
  EXPECT_TRUE(surface.mesh->IsWatertight());
  // Only the blocks near the surface were evaluated, and the coarse grid: far fewer than the
  // 128^3 voxels.
  EXPECT_LT(surface.evaluated, 128u * 128 * 128 / 3);
}

// A solid sphere of radius 2.5 voxels (a step of density), far from the coarse grid's points
// except a few, is found; its box's edges are not a surface.
TEST(DensitySurfaceTest, FindsSmallSolidsBetweenCoarsePoints) {
  const double voxel = 2.0 / 64;
  const Eigen::Vector3d centre(0.31, -0.27, 0.53);
  const DensityFunctionModel model(
      [&](const Eigen::Vector3d& p) { return (p - centre).norm() < 2.5 * voxel ? 1e4 : 0.0; });
  DensitySurface surface;
  ASSERT_TRUE(SurfaceFromDensity(model, Cube(), voxel, 100, &surface));
  ASSERT_FALSE(surface.mesh->vertices_.empty());
  for (const Eigen::Vector3d& v : surface.mesh->vertices_) EXPECT_LT((v - centre).norm(), 3.5 * voxel);
  EXPECT_TRUE(surface.mesh->IsWatertight());
}

// A foggy sphere (log density k (r - |p|)) whose rendered silhouettes are those of the level set
// ln 2 / voxel / 2^2.5: that candidate wins.
TEST(DensitySurfaceTest, LevelWhoseSilhouettesMatchTheViews) {
  const double k = 8, r = 0.7, voxel = 2.0 / 64;
  const DensityFunctionModel model([&](const Eigen::Vector3d& p) { return std::exp(k * (r - p.norm())); });
  const double wanted = std::log(2.0) / voxel / std::exp2(2.5);
  const double radius = r - std::log(wanted) / k;
  ASSERT_GT(radius, 0.3);
  std::vector<LiftedView> views(3);
  for (int v = 0; v < 3; ++v) {
    LiftedView& view = views[v];
    view.camera = PinholeCamera{120, 120, 150, 150, 60, 60};
    // Cameras 3 units away on the x, y and z axes, looking at the centre (OpenGL axes: down -z).
    view.world_from_cam = Eigen::Matrix4d::Identity();
    const Eigen::Vector3d centre = 3 * Eigen::Vector3d::Unit(v);
    const Eigen::Vector3d back = centre.normalized(), up = Eigen::Vector3d::Unit((v + 1) % 3);
    view.world_from_cam.block<3, 1>(0, 0) = up.cross(back);
    view.world_from_cam.block<3, 1>(0, 1) = up;
    view.world_from_cam.block<3, 1>(0, 2) = back;
    view.world_from_cam.block<3, 1>(0, 3) = centre;
    view.z_depth.assign(120 * 120, 0);
    for (int j = 0; j < 120; ++j) {
      for (int i = 0; i < 120; ++i) {
        // The pixel's ray passes the centre at a distance 3 sin(angle).
        const Eigen::Vector3d ray((i + 0.5 - 60) / 150, -(j + 0.5 - 60) / 150, -1);
        const double distance = 3 * std::sin(std::acos(-ray.z() / ray.norm()));
        if (distance < radius) view.z_depth[j * 120 + i] = 2;
      }
    }
  }
  SurfaceLevelChoice choice;
  ASSERT_TRUE(ChooseSurfaceLevel(model, views, Cube(), voxel, &choice));
  EXPECT_DOUBLE_EQ(choice.level, wanted);
  EXPECT_GT(choice.iou, 0.95);
}

TEST(DensitySurfaceTest, ModelWithoutDensitiesAndEmptyFields) {
  DensitySurface surface;
  const DensityFunctionModel no_densities([](const Eigen::Vector3d&) { return 1e4; }, false);
  EXPECT_FALSE(SurfaceFromDensity(no_densities, Cube(), 0.05, 10, &surface));
  EXPECT_EQ(surface.mesh, nullptr);
  SurfaceLevelChoice choice;
  EXPECT_FALSE(ChooseSurfaceLevel(no_densities, {LiftedView()}, Cube(), 0.05, &choice));
  const DensityFunctionModel empty([](const Eigen::Vector3d&) { return 1.0; });
  ASSERT_TRUE(SurfaceFromDensity(empty, Cube(), 0.05, 10, &surface));
  EXPECT_TRUE(surface.mesh->triangles_.empty());
}

}  // namespace
}  // namespace nerf
