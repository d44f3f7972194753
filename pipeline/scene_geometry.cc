#include "pipeline/scene_geometry.h"

#include <open3d/Open3D.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>

#include "nerf/cameras/rays.h"
#include "pipeline/camera_export.h"
#include "pipeline/density_surface.h"
#include "pipeline/progress.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

void GeometryExportOptions::Check() const {
  CheckInput(resolution == 0 || (resolution >= 32 && resolution <= 2048), "--resolution",
             "expected voxels across the subject in [32, 2048] (0: as fine as --triangles allows), got ", resolution);
  CheckInput(triangles >= 1000 && triangles <= 20000000, "--triangles", "expected a count in [1000, 20000000], got ",
             triangles);
  CheckInput(points >= 1000 && points <= 50000000, "--points", "expected a count in [1000, 50000000], got ", points);
  CheckInput(max_view_pixels >= 1000, "--view-pixels", "expected at least 1000");
  CheckInput(fusion_pixels >= 1000, "fusion_pixels", "expected at least 1000");
  CheckInput(max_views >= 0, "--views", "expected a count of training views (0: all), got ", max_views);
}

namespace {

// A point of NDC space back in the normalised world (nerf-pytorch's ndc_rays, inverted).
Eigen::Vector3d FromNdc(const RaySpace& space, const Eigen::Vector3d& p) {
  const double z = 2 * space.ndc_near / (p.z() - 1);
  return {-p.x() * z * (0.5 * space.ndc_width) / space.ndc_fx, -p.y() * z * (0.5 * space.ndc_height) / space.ndc_fy, z};
}

bool Keep(const SubjectRegion& subject, const PreparedScene& scene, const Eigen::Vector3d& p, double z) {
  if (subject.bounded) return (p.array() >= subject.min.array()).all() && (p.array() <= subject.max.array()).all();
  return z >= 0.9 * scene.min_bound && z <= scene.max_bound;
}

LiftedView LiftView(const TrainableModel& model, const PreparedScene& scene, const PreparedView& view,
                    const SubjectRegion& subject, int max_view_pixels) {
  LiftedView lifted;
  // Downscaled by an integer to at most max_view_pixels.
  const int factor = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(view.camera.width) *
                                                                      view.camera.height / max_view_pixels))));
  PinholeCamera camera = view.camera;
  camera.width = view.camera.width / factor;
  camera.height = view.camera.height / factor;
  camera.fx /= factor;
  camera.fy /= factor;
  camera.cx /= factor;
  camera.cy /= factor;
  lifted.camera = camera;
  lifted.world_from_cam = view.world_from_cam;
  const RenderedImage image = model.Render(camera, view.world_from_cam);
  const size_t pixels = static_cast<size_t>(camera.width) * camera.height;
  lifted.z_depth.assign(pixels, 0.0f);
  lifted.rgb8.assign(3 * pixels, 0);
  const Eigen::Matrix3d cam_from_world_rotation = view.world_from_cam.block<3, 3>(0, 0).transpose();
  const Eigen::Vector3d centre = view.world_from_cam.block<3, 1>(0, 3);
  // Rows on every core, each row's points kept in order, then joined in row order.
  std::vector<std::vector<Eigen::Vector3d>> row_points(camera.height), row_colours(camera.height);
#pragma omp parallel for schedule(dynamic, 8)
  for (int j = 0; j < camera.height; ++j) {
    for (int i = 0; i < camera.width; ++i) {
      const size_t p = static_cast<size_t>(j) * camera.width + i;
      for (int c = 0; c < 3; ++c) {
        lifted.rgb8[3 * p + c] =
            static_cast<unsigned char>(std::clamp(image.rgb.pixels[3 * p + c], 0.0f, 1.0f) * 255 + 0.5f);
      }
      if (image.opacity[p] < 0.5f) continue;
      const Eigen::Vector3d point =
          PointAtRayDepth(scene, camera, view.world_from_cam, i, j, image.depth[p] / image.opacity[p]);
      const double z = -(cam_from_world_rotation * (point - centre)).z();
      if (!(z > 0) || !point.allFinite() || !Keep(subject, scene, point, z)) continue;
      lifted.z_depth[p] = static_cast<float>(z);
      row_points[j].push_back(point);
      row_colours[j].push_back(
          Eigen::Vector3d(image.rgb.pixels[3 * p], image.rgb.pixels[3 * p + 1], image.rgb.pixels[3 * p + 2])
              .cwiseMax(0.0)
              .cwiseMin(1.0));
    }
  }
  size_t kept = 0;
  for (const auto& row : row_points) kept += row.size();
  lifted.points.reserve(kept);
  lifted.colours.reserve(kept);
  for (int j = 0; j < camera.height; ++j) {
    lifted.points.insert(lifted.points.end(), row_points[j].begin(), row_points[j].end());
    lifted.colours.insert(lifted.colours.end(), row_colours[j].begin(), row_colours[j].end());
  }
  return lifted;
}

}  // namespace

Eigen::Vector3d PointAtRayDepth(const PreparedScene& scene, const PinholeCamera& camera,
                                const Eigen::Matrix4d& world_from_cam, int i, int j, double t) {
  const Ray<double> ray = CameraRay(camera, world_from_cam, i, j, scene.space);
  const Eigen::Vector3d point(ray.origin[0] + t * ray.direction[0], ray.origin[1] + t * ray.direction[1],
                              ray.origin[2] + t * ray.direction[2]);
  return scene.space.ndc ? FromNdc(scene.space, point) : point;
}

std::vector<LiftedView> LiftTrainingViews(const TrainableModel& model, const PreparedScene& scene,
                                          const SubjectRegion& subject, const GeometryExportOptions& options) {
  model.PrepareForRendering();
  const std::vector<int> training = scene.ViewsInSplit(Split::kTrain);
  std::vector<int> views = training;
  if (options.max_views > 0 && static_cast<int>(training.size()) > options.max_views) {
    views.clear();
    for (int k = 0; k < options.max_views; ++k) views.push_back(training[k * training.size() / options.max_views]);
  }
  std::vector<LiftedView> lifted;
  Progress progress("export: render training views", views.size(), "views");
  for (size_t k = 0; k < views.size(); ++k) {
    lifted.push_back(LiftView(model, scene, scene.views[views[k]], subject, options.max_view_pixels));
    progress.Update(k + 1);
  }
  progress.Finish();
  return lifted;
}

namespace {

// x_world = N^-1 x_normalised / scale (pipeline/camera_export.h), for points.
Eigen::Vector3d WorldPoint(const PreparedScene& scene, const Eigen::Vector3d& normalised) {
  const Eigen::Vector4d p = scene.normalized_from_world.inverse() * normalised.homogeneous();
  return p.head<3>() / scene.scale;
}

Eigen::Vector3d WorldDirection(const PreparedScene& scene, const Eigen::Vector3d& normalised) {
  return (scene.normalized_from_world.block<3, 3>(0, 0).inverse() * normalised).normalized();
}

// Writes through a temporary file of the same extension beside `path` (Open3D picks the format by it).
template <typename Write>
void WriteGeometryAtomically(const std::string& path, const Write& write) {
  const fs::path target(path);
  const fs::path temp = target.parent_path() / ("." + target.stem().string() + ".tmp" + target.extension().string());
  if (!target.parent_path().empty()) fs::create_directories(target.parent_path());
  if (!write(temp.string())) {
    std::error_code ignored;
    fs::remove(temp, ignored);
    throw InputError(StrCat(path, ": cannot write it (Open3D failed; is the folder writable and the disk not full?)"));
  }
  fs::rename(temp, target);
}

// Each vertex the mean rendered colour of the views that see it: it projects into the view where
// the view kept a point, within `tolerance` of that point's depth. The colour is read between the
// four nearest pixels (bilinear), and each view weighs by how squarely it sees the surface (the
// squared cosine between the vertex normal and the ray; grazing views smear the colours along
// the surface). Vertices no view sees keep theirs.
void ColourFromViews(const std::vector<LiftedView>& views, double tolerance, open3d::geometry::TriangleMesh* mesh) {
  mesh->ComputeVertexNormals();
  const int n = static_cast<int>(mesh->vertices_.size());
#pragma omp parallel for schedule(static)
  for (int k = 0; k < n; ++k) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    double weights = 0;
    for (const LiftedView& view : views) {
      const Eigen::Vector3d centre = view.world_from_cam.block<3, 1>(0, 3);
      const Eigen::Vector3d c = view.world_from_cam.block<3, 3>(0, 0).transpose() * (mesh->vertices_[k] - centre);
      const double z = -c.z();
      if (!(z > 0)) continue;
      // Pixel centres at integers + 0.5.
      const double x = view.camera.fx * c.x() / z + view.camera.cx - 0.5;
      const double y = -view.camera.fy * c.y() / z + view.camera.cy - 0.5;
      const int i = static_cast<int>(std::floor(x)), j = static_cast<int>(std::floor(y));
      if (i < 0 || j < 0 || i + 1 >= view.camera.width || j + 1 >= view.camera.height) continue;
      const size_t p = static_cast<size_t>(j) * view.camera.width + i;
      const size_t nearest = static_cast<size_t>(j + (y - j >= 0.5)) * view.camera.width + i + (x - i >= 0.5);
      if (view.z_depth[nearest] <= 0 || std::abs(view.z_depth[nearest] - z) > tolerance) continue;
      const double fx = x - i, fy = y - j;
      const size_t corners[4] = {p, p + 1, p + view.camera.width, p + view.camera.width + 1};
      const double corner_weights[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
      Eigen::Vector3d colour = Eigen::Vector3d::Zero();
      for (int q = 0; q < 4; ++q) {
        for (int ch = 0; ch < 3; ++ch) colour[ch] += corner_weights[q] * view.rgb8[3 * corners[q] + ch] / 255.0;
      }
      const double cosine = std::abs(mesh->vertex_normals_[k].dot((centre - mesh->vertices_[k]).normalized()));
      const double w = std::max(0.0025, cosine * cosine);
      sum += w * colour;
      weights += w;
    }
    if (weights > 0) mesh->vertex_colors_[k] = sum / weights;
  }
}

// The subject's largest side: its region's, or where a forward-facing scene's points lie (2nd to
// 98th percentile per axis, so that a few far points do not coarsen the voxels).
double SubjectExtent(const std::vector<LiftedView>& views, const SubjectRegion& subject, const std::string& path) {
  Eigen::Vector3d lo = subject.min, hi = subject.max;
  if (!subject.bounded) {
    std::vector<double> axis[3];
    for (const LiftedView& view : views) {
      for (size_t k = 0; k < view.points.size(); k += 7) {
        for (int a = 0; a < 3; ++a) axis[a].push_back(view.points[k][a]);
      }
    }
    CheckInput(!axis[0].empty(), path, "the field is empty between the scene's depth bounds: no surface to export");
    for (int a = 0; a < 3; ++a) {
      std::sort(axis[a].begin(), axis[a].end());
      lo[a] = axis[a][axis[a].size() / 50];
      hi[a] = axis[a][axis[a].size() * 49 / 50];
    }
  }
  const double extent = (hi - lo).maxCoeff();
  CheckInput(extent > 0, path, "the subject has no extent: no surface to export");
  return extent;
}

// Every view's depth map and colours into the volume, every f-th pixel of every f-th row (the
// middle one of each f x f block) so that at most fusion_pixels go in per view.
void FuseDepthMaps(const std::vector<LiftedView>& views, int fusion_pixels,
                   open3d::pipelines::integration::ScalableTSDFVolume* volume) {
  Progress progress("export: fuse depth maps", views.size(), "views");
  for (size_t v = 0; v < views.size(); ++v) {
    const LiftedView& view = views[v];
    const int f = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(view.camera.width) *
                                                                   view.camera.height / fusion_pixels))));
    const int o = f / 2;
    const int w = view.camera.width / f, h = view.camera.height / f;
    open3d::geometry::Image colour, depth;
    colour.Prepare(w, h, 3, 1);
    depth.Prepare(w, h, 1, 4);
    float* depth_data = reinterpret_cast<float*>(depth.data_.data());
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const size_t from = static_cast<size_t>(f * j + o) * view.camera.width + (f * i + o);
        const size_t to = static_cast<size_t>(j) * w + i;
        depth_data[to] = view.z_depth[from];
        for (int c = 0; c < 3; ++c) colour.data_[3 * to + c] = view.rgb8[3 * from + c];
      }
    }
    const auto rgbd = open3d::geometry::RGBDImage::CreateFromColorAndDepth(colour, depth, 1.0, 1e30, false);
    // Open3D's cameras: x right, y down, looking down +z, pixel centres at integers; pixel i of the
    // fused image is pixel f i + o of the view.
    const open3d::camera::PinholeCameraIntrinsic intrinsic(
        w, h, view.camera.fx / f, view.camera.fy / f, (view.camera.cx - 0.5 - o) / f, (view.camera.cy - 0.5 - o) / f);
    Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
    flip(1, 1) = flip(2, 2) = -1;
    volume->Integrate(*rgbd, intrinsic, flip * view.world_from_cam.inverse());
    progress.Update(v + 1);
  }
  progress.Finish();
}

// The density surface at the level ChooseSurfaceLevel picks (at kLevelResolution or the resolution
// asked for, whichever is coarser), options.resolution
// voxels across or as fine as options.triangles allow (triangles grow with the square of the
// resolution; 5 % is kept in hand for the probe's error); false for a model that gives no densities.
bool DensityMesh(const TrainableModel& model, const std::vector<LiftedView>& views, const SubjectRegion& subject,
                 double extent, const GeometryExportOptions& options, DensitySurface* surface, int* resolution,
                 SurfaceLevelChoice* level) {
  const int level_resolution = options.resolution == 0 ? kLevelResolution : std::min(kLevelResolution, options.resolution);
  if (!ChooseSurfaceLevel(model, views, subject, extent / level_resolution, level)) return false;
  *resolution = options.resolution;
  if (*resolution == 0) {
    SurfaceFromDensity(model, subject, extent / kProbeResolution, level->level, surface);
    const double probe_triangles = std::max<size_t>(1, surface->mesh->triangles_.size());
    *resolution = std::clamp(static_cast<int>(kProbeResolution * std::sqrt(0.95 * options.triangles / probe_triangles)),
                             32, 2048);
    if (*resolution == kProbeResolution) return true;
  }
  return SurfaceFromDensity(model, subject, extent / *resolution, level->level, surface);
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

GeometryExportResult ExportPoints(const std::vector<LiftedView>& views, const LoadedScene& loaded,
                                  const SubjectRegion& subject, const std::string& path,
                                  const GeometryExportOptions& options) {
  options.Check();
  CheckInput(fs::path(path).extension() == ".ply", path, "point clouds are written as binary PLY: give a .ply path");
  const auto start = std::chrono::steady_clock::now();
  const PreparedScene& scene = loaded.prepared;
  open3d::geometry::PointCloud cloud;
  std::vector<Eigen::Vector3d> seen_from;
  size_t total = 0;
  for (const LiftedView& view : views) total += view.points.size();
  CheckInput(total > 0, path, "the field is empty in ", subject.description, ": no point to export");
  // Thin evenly at random (fixed seed: the same checkpoint gives the same cloud).
  const double keep = std::min(1.0, 1.5 * options.points / static_cast<double>(total));
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (const LiftedView& view : views) {
    for (size_t k = 0; k < view.points.size(); ++k) {
      if (keep < 1 && uniform(random) >= keep) continue;
      cloud.points_.push_back(view.points[k]);
      cloud.colors_.push_back(view.colours[k]);
      seen_from.push_back(view.world_from_cam.block<3, 1>(0, 3));
    }
  }
  auto [inliers, kept] = cloud.RemoveStatisticalOutliers(20, 2.0);
  if (kept.size() > static_cast<size_t>(options.points)) {
    std::shuffle(kept.begin(), kept.end(), random);
    kept.resize(options.points);
    std::sort(kept.begin(), kept.end());
    inliers = cloud.SelectByIndex(kept);
  }
  inliers->EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(16));
  for (size_t k = 0; k < kept.size(); ++k) {
    Eigen::Vector3d& normal = inliers->normals_[k];
    if (normal.dot(seen_from[kept[k]] - inliers->points_[k]) < 0) normal = -normal;
    inliers->points_[k] = WorldPoint(scene, inliers->points_[k]);
    normal = WorldDirection(scene, normal);
  }
  // A named reference, not the structured binding: clang lets lambdas capture bindings only from C++20.
  const open3d::geometry::PointCloud& written = *inliers;
  WriteGeometryAtomically(path, [&](const std::string& temp) {
    open3d::io::WritePointCloudOption write;
    write.write_ascii = open3d::io::WritePointCloudOption::IsAscii::Binary;
    return open3d::io::WritePointCloud(temp, written, write);
  });
  GeometryExportResult result;
  result.path = path;
  result.points = inliers->points_.size();
  result.views = static_cast<int>(views.size());
  result.subject = subject.description;
  result.seconds = Seconds(start);
  return result;
}

GeometryExportResult ExportMesh(const TrainableModel& model, const std::vector<LiftedView>& views,
                                const LoadedScene& loaded, const SubjectRegion& subject, const std::string& path,
                                const GeometryExportOptions& options) {
  options.Check();
  const std::string extension = fs::path(path).extension().string();
  CheckInput(extension == ".ply" || extension == ".obj" || extension == ".glb", path,
             "meshes are written as .ply, .obj or .glb: give one of those extensions");
  const auto start = std::chrono::steady_clock::now();
  const PreparedScene& scene = loaded.prepared;
  const double extent = SubjectExtent(views, subject, path);
  GeometryExportResult result;
  DensitySurface surface;
  std::shared_ptr<open3d::geometry::TriangleMesh> mesh;
  SurfaceLevelChoice level;
  const bool from_density =
      subject.bounded && DensityMesh(model, views, subject, extent, options, &surface, &result.resolution, &level);
  if (!from_density) result.resolution = options.resolution == 0 ? kFusionResolution : options.resolution;
  const double voxel = extent / result.resolution;
  if (from_density) {
    mesh = surface.mesh;
    char level_text[64];
    std::snprintf(level_text, sizeof(level_text), "%.4g (silhouette IoU %.3f)", level.level, level.iou);
    result.method = StrCat("from the field's density at level ", level_text, ", ", result.resolution, " voxels across");
  } else {
    open3d::pipelines::integration::ScalableTSDFVolume volume(
        voxel, 4 * voxel, open3d::pipelines::integration::TSDFVolumeColorType::RGB8);
    FuseDepthMaps(views, options.fusion_pixels, &volume);
    mesh = volume.ExtractTriangleMesh();
    result.method = StrCat("fused from the depth maps of ", views.size(), " training views, ", result.resolution,
                           " voxels across");
  }
  CheckInput(!mesh->triangles_.empty(), path, "no surface in ", subject.description);
  if (subject.bounded) {
    mesh = mesh->Crop(open3d::geometry::AxisAlignedBoundingBox(subject.min, subject.max));
  }
  mesh->RemoveDegenerateTriangles();
  mesh->RemoveUnreferencedVertices();
  if (mesh->triangles_.size() > static_cast<size_t>(options.triangles)) {
    mesh = mesh->SimplifyQuadricDecimation(options.triangles, std::numeric_limits<double>::infinity(), 1.0);
  }
  if (!mesh->HasVertexColors()) mesh->vertex_colors_.assign(mesh->vertices_.size(), Eigen::Vector3d::Constant(0.5));
  ColourFromViews(views, 2 * voxel, mesh.get());
  for (Eigen::Vector3d& vertex : mesh->vertices_) vertex = WorldPoint(scene, vertex);
  mesh->ComputeVertexNormals();
  WriteGeometryAtomically(path, [&](const std::string& temp) {
    return open3d::io::WriteTriangleMesh(temp, *mesh, /*write_ascii=*/false, /*compressed=*/false,
                                         /*write_vertex_normals=*/true, /*write_vertex_colors=*/true,
                                         /*write_triangle_uvs=*/false);
  });
  result.path = path;
  result.vertices = mesh->vertices_.size();
  result.triangles = mesh->triangles_.size();
  result.views = static_cast<int>(views.size());
  result.subject = subject.description;
  result.seconds = Seconds(start);
  return result;
}

}  // namespace nerf
