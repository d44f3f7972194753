#include "pipeline/density_surface.h"

#include <open3d/pipelines/integration/ScalableTSDFVolume.h>
#include <open3d/pipelines/integration/UniformTSDFVolume.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <vector>

#include "pipeline/mesh_raster.h"

namespace nerf {
namespace {

namespace integration = open3d::pipelines::integration;

constexpr int kUnit = 8;                              // voxels per side of a volume unit
constexpr float kNoDensity = 1e-10f;                  // the log of zero density is taken as log(kNoDensity)
constexpr float kFarFromLevel = 30;                   // |log density - log level| is clamped to this
constexpr int kLevelViews = 8;                        // ChooseSurfaceLevel: views it compares silhouettes in
constexpr int kLevelPixels = 160000;                  // ... each downscaled to at most this many pixels
constexpr int kLowestLevel = -16, kHighestLevel = 4;  // ... the candidates ln 2 / voxel 2^(k / 2)

// The intersection over union of the mesh's silhouette and the view's kept pixels (z_depth > 0),
// the view downscaled by an integer to at most kLevelPixels (each pixel the middle one of its block).
double SilhouetteIoU(const open3d::geometry::TriangleMesh& mesh, const LiftedView& view) {
  const int f = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(view.camera.width) *
                                                                 view.camera.height / kLevelPixels))));
  PinholeCamera camera = view.camera;
  camera.width /= f;
  camera.height /= f;
  camera.fx /= f;
  camera.fy /= f;
  camera.cx /= f;
  camera.cy /= f;
  const MeshRaster raster = DrawMesh(mesh.vertices_, mesh.triangles_, camera, view.world_from_cam);
  size_t both = 0, either = 0;
  for (int j = 0; j < camera.height; ++j) {
    for (int i = 0; i < camera.width; ++i) {
      const bool in_mesh = std::isfinite(raster.depth[static_cast<size_t>(j) * camera.width + i]);
      const bool in_view = view.z_depth[static_cast<size_t>(f * j + f / 2) * view.camera.width + f * i + f / 2] > 0;
      both += in_mesh && in_view;
      either += in_mesh || in_view;
    }
  }
  return either == 0 ? 1.0 : static_cast<double>(both) / either;
}

// Voxel centres min + (i + 0.5) voxel, i in [0, n) per axis.
struct VoxelLattice {
  Eigen::Vector3d min;
  double voxel;
  Eigen::Vector3i n;
  void AppendCentre(int i, int j, int k, std::vector<float>* points) const {
    points->push_back(static_cast<float>(min.x() + (i + 0.5) * voxel));
    points->push_back(static_cast<float>(min.y() + (j + 0.5) * voxel));
    points->push_back(static_cast<float>(min.z() + (k + 0.5) * voxel));
  }
};

// The log densities of points (3 floats each) into *log_density; false where the model gives none.
bool LogDensities(const TrainableModel& model, const std::vector<float>& points, std::vector<float>* log_density) {
  log_density->resize(points.size() / 3);
  if (!model.VolumeDensityAt(points.data(), log_density->size(), log_density->data())) return false;
  for (float& d : *log_density) d = std::log(std::max(d, kNoDensity));
  return true;
}

// The coarse pass: the fine voxels with even indices, evaluated a slab of x at a time.
struct CoarseGrid {
  Eigen::Vector3i n;
  std::vector<float> log_density;
  float at(int i, int j, int k) const { return log_density[(static_cast<size_t>(i) * n.y() + j) * n.z() + k]; }
};

bool CoarseLogDensities(const TrainableModel& model, const VoxelLattice& lattice, CoarseGrid* coarse) {
  coarse->n = (lattice.n.array() + 1) / 2;
  const Eigen::Vector3i& n = coarse->n;
  coarse->log_density.resize(static_cast<size_t>(n.x()) * n.y() * n.z());
  std::vector<float> points, values;
  for (int x = 0; x < n.x(); x += 8) {
    const int x_end = std::min(n.x(), x + 8);
    points.clear();
    for (int i = x; i < x_end; ++i) {
      for (int j = 0; j < n.y(); ++j) {
        for (int k = 0; k < n.z(); ++k) lattice.AppendCentre(2 * i, 2 * j, 2 * k, &points);
      }
    }
    if (!LogDensities(model, points, &values)) return false;
    std::copy(values.begin(), values.end(), coarse->log_density.begin() + static_cast<size_t>(x) * n.y() * n.z());
  }
  return true;
}

// The units around every coarse cell that the level crosses: the cell spans fine voxels
// 2i .. 2i + 2, and two more each way are taken, so that every crossed cube has its 8 corners.
std::vector<Eigen::Vector3i> UnitsNearTheLevel(const VoxelLattice& lattice, const CoarseGrid& coarse, float log_level) {
  const Eigen::Vector3i units = (lattice.n.array() + kUnit - 1) / kUnit;
  auto unit_index = [&](int ux, int uy, int uz) { return (static_cast<size_t>(ux) * units.y() + uy) * units.z() + uz; };
  std::vector<char> active(static_cast<size_t>(units.x()) * units.y() * units.z(), 0);
  for (int i = 0; i + 1 < coarse.n.x(); ++i) {
    for (int j = 0; j + 1 < coarse.n.y(); ++j) {
      for (int k = 0; k + 1 < coarse.n.z(); ++k) {
        float lo = coarse.at(i, j, k), hi = lo;
        for (int c = 1; c < 8; ++c) {
          const float v = coarse.at(i + (c & 1), j + (c >> 1 & 1), k + (c >> 2 & 1));
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
        if (!(lo < log_level && hi >= log_level)) continue;
        const Eigen::Vector3i cell(i, j, k);
        Eigen::Vector3i first, last;
        for (int a = 0; a < 3; ++a) {
          first[a] = std::max(0, 2 * cell[a] - 2) / kUnit;
          last[a] = std::min(lattice.n[a] - 1, 2 * cell[a] + 4) / kUnit;
        }
        for (int ux = first.x(); ux <= last.x(); ++ux) {
          for (int uy = first.y(); uy <= last.y(); ++uy) {
            for (int uz = first.z(); uz <= last.z(); ++uz) active[unit_index(ux, uy, uz)] = 1;
          }
        }
      }
    }
  }
  std::vector<Eigen::Vector3i> active_units;
  for (int ux = 0; ux < units.x(); ++ux) {
    for (int uy = 0; uy < units.y(); ++uy) {
      for (int uz = 0; uz < units.z(); ++uz) {
        if (active[unit_index(ux, uy, uz)]) active_units.emplace_back(ux, uy, uz);
      }
    }
  }
  return active_units;
}

// The fine pass: every voxel of `units`, in batches, into the volume (negative inside, where the
// density is above the level; voxels past the box keep weight 0, so no cube uses them). Returns
// the points evaluated.
size_t FillUnits(const TrainableModel& model, const VoxelLattice& lattice, const std::vector<Eigen::Vector3i>& units,
                 float log_level, integration::ScalableTSDFVolume* volume) {
  const size_t batch = 256;
  const double voxel = lattice.voxel;
  std::vector<float> points, values;
  size_t evaluated = 0;
  for (size_t b = 0; b < units.size(); b += batch) {
    const size_t b_end = std::min(units.size(), b + batch);
    points.clear();
    for (size_t u = b; u < b_end; ++u) {
      const Eigen::Vector3i first = units[u] * kUnit;
      for (int x = 0; x < kUnit; ++x) {
        for (int y = 0; y < kUnit; ++y) {
          for (int z = 0; z < kUnit; ++z) lattice.AppendCentre(first.x() + x, first.y() + y, first.z() + z, &points);
        }
      }
    }
    LogDensities(model, points, &values);
    evaluated += values.size();
    for (size_t u = b; u < b_end; ++u) {
      const Eigen::Vector3i& index = units[u];
      integration::ScalableTSDFVolume::VolumeUnit& unit = volume->volume_units_[index];
      unit.index_ = index;
      unit.volume_ = std::make_shared<integration::UniformTSDFVolume>(kUnit * voxel, kUnit, 3 * voxel,
                                                                      integration::TSDFVolumeColorType::NoColor,
                                                                      index.cast<double>() * kUnit * voxel);
      const float* unit_values = &values[(u - b) * kUnit * kUnit * kUnit];
      for (int x = 0; x < kUnit; ++x) {
        for (int y = 0; y < kUnit; ++y) {
          for (int z = 0; z < kUnit; ++z) {
            const Eigen::Vector3i global = index * kUnit + Eigen::Vector3i(x, y, z);
            if ((global.array() >= lattice.n.array()).any()) continue;
            open3d::geometry::TSDFVoxel& v = unit.volume_->voxels_[unit.volume_->IndexOf(x, y, z)];
            v.tsdf_ = std::clamp(log_level - unit_values[(x * kUnit + y) * kUnit + z], -kFarFromLevel, kFarFromLevel);
            v.weight_ = 1;
          }
        }
      }
    }
  }
  return evaluated;
}

}  // namespace

bool ChooseSurfaceLevel(const TrainableModel& model, const std::vector<LiftedView>& views, const SubjectRegion& subject,
                        double voxel, SurfaceLevelChoice* choice) {
  std::vector<const LiftedView*> compared;
  for (int k = 0; k < kLevelViews && k < static_cast<int>(views.size()); ++k) {
    compared.push_back(&views[k * views.size() / std::min<size_t>(kLevelViews, views.size())]);
  }
  const float centre[3] = {static_cast<float>(subject.min.x() + subject.max.x()) / 2,
                           static_cast<float>(subject.min.y() + subject.max.y()) / 2,
                           static_cast<float>(subject.min.z() + subject.max.z()) / 2};
  float density = 0;
  if (!model.VolumeDensityAt(centre, 1, &density)) return false;
  const double base = std::log(2.0) / voxel;
  std::map<int, double> iou_of;  // by k
  auto iou = [&](int k) {
    if (!iou_of.count(k)) {
      DensitySurface surface;
      SurfaceFromDensity(model, subject, voxel, base * std::exp2(0.5 * k), &surface);
      std::vector<double> each(compared.size());
#pragma omp parallel for schedule(dynamic)
      for (int v = 0; v < static_cast<int>(compared.size()); ++v) each[v] = SilhouetteIoU(*surface.mesh, *compared[v]);
      iou_of[k] = std::accumulate(each.begin(), each.end(), 0.0) / std::max<size_t>(1, compared.size());
    }
    return iou_of[k];
  };
  // Every fourth k, then climbing by one from the best (the match rises to one peak and falls).
  int best = kLowestLevel;
  for (int k = kLowestLevel; k <= kHighestLevel; k += 4) {
    if (iou(k) > iou(best)) best = k;
  }
  for (bool moved = true; moved;) {
    moved = false;
    for (int k : {best - 1, best + 1}) {
      if (k >= kLowestLevel && k <= kHighestLevel && iou(k) > iou(best)) {
        best = k;
        moved = true;
      }
    }
  }
  choice->level = base * std::exp2(0.5 * best);
  choice->iou = iou(best);
  return true;
}

bool SurfaceFromDensity(const TrainableModel& model, const SubjectRegion& subject, double voxel, double level,
                        DensitySurface* surface) {
  const VoxelLattice lattice{subject.min, voxel,
                             ((subject.max - subject.min) / voxel).array().ceil().cast<int>().max(2).matrix()};
  const float log_level = static_cast<float>(std::log(level));
  CoarseGrid coarse;
  if (!CoarseLogDensities(model, lattice, &coarse)) return false;
  surface->evaluated = coarse.log_density.size();
  surface->level = level;
  const std::vector<Eigen::Vector3i> units = UnitsNearTheLevel(lattice, coarse, log_level);
  if (units.empty()) {  // the level is crossed nowhere
    surface->mesh = std::make_shared<open3d::geometry::TriangleMesh>();
    return true;
  }
  // Open3D's voxel g has its centre at (g + 0.5) voxel: its frame is the lattice's shifted by -min.
  integration::ScalableTSDFVolume volume(voxel, 3 * voxel, integration::TSDFVolumeColorType::NoColor, kUnit);
  surface->evaluated += FillUnits(model, lattice, units, log_level, &volume);
  surface->mesh = volume.ExtractTriangleMesh();
  for (Eigen::Vector3d& vertex : surface->mesh->vertices_) vertex += lattice.min;
  return true;
}

}  // namespace nerf
