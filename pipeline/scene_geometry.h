// 3D results of a trained model, in the input's world frame (the frame of the scene folder's
// poses_bounds.npy / transforms.json, of OUT/cameras/ and of camera_path.json), through Open3D.
//
// Both come from the field as the training cameras see it: each training view is rendered (colour,
// depth, opacity) and its pixels that the field makes opaque (opacity >= 0.5) are lifted to points
// at their depth (NDC depth taken back to the world for forward-facing scenes). Only what the space
// holds as the subject is kept: a box scene's box; a 360 capture's unit cube around the subject
// (its contracted background only with `with_background`); a forward-facing scene's points between
// its near and far bounds.
// - Points: those points with their rendered colours, thinned to at most `points`, statistical
//   outliers removed (Open3D: 20 neighbours, 2 standard deviations), normals from their neighbours
//   turned towards the camera that saw each point.
// - Mesh: `resolution` voxels across the subject's extent (by default as fine as `triangles` allow).
//   A bounded subject's surface is the
//   field's density level set (pipeline/density_surface.h); a forward-facing scene's, whose NDC
//   density has no fixed level in the world, and a model that gives no densities get the views'
//   depth maps fused into a truncated signed distance volume (Open3D's ScalableTSDFVolume,
//   truncation 4 voxels). Either by marching cubes, cropped to the subject, decimated (quadric) to
//   at most `triangles`, each vertex then coloured by the training views that see it (the mean of
//   their rendered colours where the vertex lies within two voxels of the view's depth), at the
//   views' full size; vertices no view sees are grey.
#ifndef PIPELINE_SCENE_GEOMETRY_H_
#define PIPELINE_SCENE_GEOMETRY_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "nerf/models/model.h"
#include "pipeline/session.h"

namespace nerf {

constexpr int kLevelResolution = 256;  // the density surface's level is chosen at this resolution
constexpr int kProbeResolution = 256;  // its triangles counted at this one
constexpr int kFusionResolution = 512;

struct GeometryExportOptions {
  // mesh: voxels across the subject's extent, in [32, 2048]; 0: a density surface as fine as fits
  // `triangles` without decimation (a probe at kProbeResolution, its triangles growing with the
  // square of the resolution), depth fusion kFusionResolution
  int resolution = 0;
  int triangles = 1000000;        // mesh: at most this many triangles, in [1000, 20000000]
  int points = 1000000;           // points: at most this many, in [1000, 50000000]
  int max_view_pixels = 1000000;  // views are rendered at most this large (downscaled by an integer)
  int fusion_pixels = 250000;     // mesh: their depth maps are fused at most this large
  int max_views = 50;             // at most this many training views, evenly spread over them (0: all)
  bool with_background = false;   // 360 captures: keep the contracted background beyond the unit cube
  void Check() const;             // throws InputError naming the flag and its range
};

// What is kept as the subject, in the prepared scene's (normalised) frame.
struct SubjectRegion {
  bool bounded = false;  // false: a forward-facing scene, kept between its depth bounds
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();
  std::string description;
};

struct GeometryExportResult {
  std::string path;
  size_t vertices = 0, triangles = 0, points = 0;
  int views = 0;
  double seconds = 0;
  std::string subject;  // what was kept, e.g. "the box [-1.5, 1.5]^3"
  std::string method;   // mesh: how its surface was found, e.g. "the field's density at level 115"
  int resolution = 0;   // mesh: voxels across the subject
};

// The point of the prepared scene's frame at ray depth `t` (a rendered depth over its opacity) of
// pixel (i, j): along the pinhole ray, or along the NDC ray and back out of NDC.
Eigen::Vector3d PointAtRayDepth(const PreparedScene& scene, const PinholeCamera& camera,
                                const Eigen::Matrix4d& world_from_cam, int i, int j, double t);

// The training views rendered and lifted to points (see above), in the prepared scene's frame.
struct LiftedView {
  PinholeCamera camera;                          // the rendered (possibly downscaled) camera
  Eigen::Matrix4d world_from_cam;                // prepared scene's frame
  std::vector<Eigen::Vector3d> points, colours;  // the kept pixels' points and rendered colours
  std::vector<float> z_depth;                    // per pixel: the kept point's depth along the view, else 0
  std::vector<unsigned char> rgb8;               // per pixel: the rendered colour
};
std::vector<LiftedView> LiftTrainingViews(const TrainableModel& model, const PreparedScene& scene,
                                          const SubjectRegion& subject, const GeometryExportOptions& options);

// Writes a mesh (.ply, .obj or .glb, by the extension) atomically.
GeometryExportResult ExportMesh(const TrainableModel& model, const std::vector<LiftedView>& views,
                                const LoadedScene& loaded,
                                const SubjectRegion& subject, const std::string& path,
                                const GeometryExportOptions& options);
// Writes a binary PLY point cloud with colours and normals atomically.
GeometryExportResult ExportPoints(const std::vector<LiftedView>& views, const LoadedScene& loaded,
                                  const SubjectRegion& subject, const std::string& path,
                                  const GeometryExportOptions& options);

}  // namespace nerf

#endif  // PIPELINE_SCENE_GEOMETRY_H_
