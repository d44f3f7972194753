// How good an exported mesh is, against a scene's held-out photos and the field it came from:
//   mesh_quality MESH CHECKPOINT [DATA] [OUT_PNG] [VIEWER_PNG]
// For every held-out view, the mesh is drawn from the view's camera by a z-buffer over its triangles
// (Open3D 0.16's RaycastingScene, as Debian builds it, returns no hit for any ray: see
// docs/EVIDENCE.md):
// - silhouette IoU against the photo's alpha mask (> 0.5; RGBA scenes only),
// - median |mesh depth - field depth| where both see a surface (the field's depth is its expected
//   depth over its opacity, where that is >= 0.5; NDC depth taken back to the world), as a percentage
//   of the scene's size (the unit cube's side for 360 captures, the sampling box's largest side, or
//   a forward-facing scene's depth range),
// - PSNR of the mesh's vertex colours (interpolated, the background where it misses) against the
//   photo with its background applied.
// Prints one line per view and the means; writes photo | mesh | field of the first view to OUT_PNG.
// VIEWER_PNG: a screenshot of the viewer page (#silhouette, the window the first training camera's
// size): its silhouette against the field's opacity (>= 0.5) from that camera, as IoU.
#include <open3d/Open3D.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "nerf/cameras/rays.h"
#include "nerf/models/fast/fast_model_config.h"
#include "pipeline/mesh_raster.h"
#include "pipeline/scene_geometry.h"
#include "pipeline/session.h"
#include "util/median.h"

using namespace nerf;

namespace {

// The mesh, moved into the prepared scene's frame: x = N (scale x_world).
bool LoadMeshInSceneFrame(const char* path, const PreparedScene& scene, open3d::geometry::TriangleMesh* mesh) {
  if (!open3d::io::ReadTriangleMesh(path, *mesh) || mesh->triangles_.empty()) return false;
  for (Eigen::Vector3d& v : mesh->vertices_)
    v = (scene.normalized_from_world * (scene.scale * v).homogeneous()).head<3>();
  return true;
}

// The scene's size: the unit cube's side (360), the box's largest side, or (NDC) its depth range.
double SceneSize(const PreparedScene& scene, const FastModelConfig& fast) {
  if (scene.space.ndc) return scene.max_bound - 0.9 * scene.min_bound;
  if (scene.space.contracted) return 2.0;
  const SamplingBox box = MakeSamplingBox(scene, fast);
  return (box.max - box.min).maxCoeff();
}

struct ViewScore {
  double iou = std::nan(""), psnr = 0;
  int hits = 0;
  std::vector<double> depth_errors;
  Image mesh_image;
};

// The mesh drawn from the view's camera against its photo (alpha, colours) and the field's depth.
ViewScore ScoreView(const open3d::geometry::TriangleMesh& mesh, const PreparedScene& scene, const PreparedView& view,
                    const RenderedImage& field) {
  const PinholeCamera& camera = view.camera;
  const int w = camera.width, h = camera.height;
  const MeshRaster raster = DrawMesh(mesh.vertices_, mesh.triangles_, camera, view.world_from_cam);
  ViewScore score;
  score.mesh_image = Image(w, h, 3);
  int both = 0, either = 0;
  double sq = 0;
  const float background = scene.white_background ? 1.0f : 0.0f;
  for (size_t p = 0; p < static_cast<size_t>(w) * h; ++p) {
    const bool hit = std::isfinite(raster.depth[p]);
    score.hits += hit;
    if (!view.alpha.empty()) {
      const bool inside = view.alpha[p] > 0.5f;
      both += hit && inside;
      either += hit || inside;
    }
    if (hit && field.opacity[p] >= 0.5f) {  // both as z-depths along the camera's axis
      const Eigen::Vector3d point =
          PointAtRayDepth(scene, camera, view.world_from_cam, p % w, p / w, field.depth[p] / field.opacity[p]);
      const double z =
          -(view.world_from_cam.block<3, 3>(0, 0).transpose() * (point - view.world_from_cam.block<3, 1>(0, 3))).z();
      score.depth_errors.push_back(std::abs(raster.depth[p] - z));
    }
    for (int c = 0; c < 3; ++c) {
      float value = background;
      if (hit && mesh.HasVertexColors()) {
        const Eigen::Vector3i& tri = mesh.triangles_[raster.triangle[p]];
        const double u = raster.weights[2 * p], v = raster.weights[2 * p + 1];
        value = static_cast<float>((1 - u - v) * mesh.vertex_colors_[tri[0]][c] + u * mesh.vertex_colors_[tri[1]][c] +
                                   v * mesh.vertex_colors_[tri[2]][c]);
      }
      score.mesh_image.pixels[3 * p + c] = value;
      const double d = value - view.rgb.pixels[3 * p + c];
      sq += d * d;
    }
  }
  score.psnr = Psnr(sq / (3.0 * w * h));
  if (either > 0) score.iou = static_cast<double>(both) / either;
  return score;
}

// photo | mesh | field, side by side.
void WriteStrip(const char* path, const PreparedView& view, const Image& mesh_image, const RenderedImage& field) {
  const int w = view.camera.width, h = view.camera.height;
  cv::Mat strip(h, 3 * w, CV_8UC3);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) {
      const size_t p = static_cast<size_t>(j) * w + i;
      const float* sources[3] = {&view.rgb.pixels[3 * p], &mesh_image.pixels[3 * p], &field.rgb.pixels[3 * p]};
      for (int k = 0; k < 3; ++k) {
        for (int c = 0; c < 3; ++c) {
          strip.at<cv::Vec3b>(j, k * w + i)[2 - c] =
              static_cast<unsigned char>(std::clamp(sources[k][c], 0.0f, 1.0f) * 255 + 0.5f);
        }
      }
    }
  }
  cv::imwrite(path, strip);
}

// The viewer screenshot's silhouette (all but the key colour 0xff00ff) against the field's opacity
// from the first training camera; -1 if the screenshot's size is not that camera's.
double ViewerIoU(const char* path, const PreparedScene& scene, TrainableModel* model) {
  const cv::Mat shot = cv::imread(path, cv::IMREAD_COLOR);
  const PreparedView& first = scene.views[scene.ViewsInSplit(Split::kTrain)[0]];
  if (shot.cols != first.camera.width || shot.rows != first.camera.height) {
    std::fprintf(stderr, "%s: %dx%d, the first training camera %dx%d\n", path, shot.cols, shot.rows,
                 first.camera.width, first.camera.height);
    return -1;
  }
  const RenderedImage field = model->Render(first.camera, first.world_from_cam);
  int both = 0, either = 0;
  for (int y = 0; y < shot.rows; ++y) {
    for (int x = 0; x < shot.cols; ++x) {
      const cv::Vec3b bgr = shot.at<cv::Vec3b>(y, x);
      const bool viewer = !(bgr[0] > 200 && bgr[1] < 60 && bgr[2] > 200);
      const bool opaque = field.opacity[static_cast<size_t>(y) * shot.cols + x] >= 0.5f;
      both += viewer && opaque;
      either += viewer || opaque;
    }
  }
  std::printf("viewer silhouette from %s against the field's opacity: IoU %.4f\n", first.name.c_str(),
              either ? static_cast<double>(both) / either : 0.0);
  return either ? static_cast<double>(both) / either : 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: mesh_quality MESH CHECKPOINT [DATA] [OUT_PNG] [VIEWER_PNG]\n");
    return 2;
  }
  const Checkpoint checkpoint = LoadCheckpoint(argv[2]);
  const CheckpointInfo info = ParseCheckpointMetadata(checkpoint, argv[2]);
  const std::string data_dir = argc > 3 && std::string(argv[3]) != "-" ? argv[3] : info.data_dir;
  const LoadedScene loaded = LoadSceneForTraining(data_dir, info.config, /*load_images=*/true);
  const PreparedScene& scene = loaded.prepared;
  std::unique_ptr<TrainableModel> model = MakeCheckpointModel(info, &scene);
  model->LoadState(checkpoint);
  model->PrepareForRendering();
  open3d::geometry::TriangleMesh mesh;
  if (!LoadMeshInSceneFrame(argv[1], scene, &mesh)) {
    std::fprintf(stderr, "%s: cannot read a mesh\n", argv[1]);
    return 1;
  }
  const double size = SceneSize(scene, info.config.fast);
  double sum_iou = 0, sum_psnr = 0;
  std::vector<double> all_depth_errors;
  int n = 0;
  for (int v : scene.ViewsInSplit(Split::kTest)) {
    const PreparedView& view = scene.views[v];
    const RenderedImage field = model->Render(view.camera, view.world_from_cam);
    const ViewScore score = ScoreView(mesh, scene, view, field);
    const double depth = score.depth_errors.empty() ? std::nan("") : UpperMedian(score.depth_errors);
    all_depth_errors.insert(all_depth_errors.end(), score.depth_errors.begin(), score.depth_errors.end());
    std::printf("%s: %d mesh hits, IoU %.4f, median |depth - field| %.3f %% of the scene's size, colour PSNR %.2f dB\n",
                view.name.c_str(), score.hits, score.iou, 100 * depth / size, score.psnr);
    if (n == 0 && argc > 4) WriteStrip(argv[4], view, score.mesh_image, field);
    sum_iou += score.iou;
    sum_psnr += score.psnr;
    ++n;
  }
  if (argc > 5 && ViewerIoU(argv[5], scene, model.get()) < 0) return 1;
  std::printf(
      "mean over %d views: IoU %.4f, median |depth - field| %.3f %% of the scene's size (%.4g), colour PSNR %.2f dB\n",
      n, sum_iou / n, all_depth_errors.empty() ? std::nan("") : 100 * UpperMedian(all_depth_errors) / size, size,
      sum_psnr / n);
  return 0;
}
