// Camera paths as nerfstudio's camera_path.json, the one form every rendered path takes.
//
// The file: {"camera_type": "perspective", "render_width": W, "render_height": H, "fps": F,
// "camera_path": [{"camera_to_world": [16 numbers, a 4x4 matrix row by row], "fov": degrees}, ...]}.
// - camera_to_world: the camera's pose in the input's world frame, the frame of the scene folder's
//   poses_bounds.npy / transforms.json (what `nerf poses` writes, or a Blender scene's own) and of
//   OUT/cameras/: rotation columns are the camera's x (right), y (up) and z (backwards: the camera
//   looks down -z, OpenGL's and nerfstudio's axes), the last column its centre. Rigid: no scale.
// - fov: the vertical field of view in degrees, in (0, 180); square pixels, the principal point at
//   the image centre (fx = fy = H / 2 / tan(fov / 2)).
// - keyframes, aspect, seconds and the rest that nerfstudio's editor writes are not needed and are
//   ignored.
// Every path `nerf render` renders goes through this form (the generated ones too), so a path
// written with --write-path and read back renders the same frames bit for bit.
#ifndef PIPELINE_CAMERA_PATH_FILE_H_
#define PIPELINE_CAMERA_PATH_FILE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "nerf/cameras/scene_setup.h"

namespace nerf {

struct PathCamera {
  Eigen::Matrix4d camera_to_world = Eigen::Matrix4d::Identity();  // input world frame
  double fov_degrees = 50;                                        // vertical
};

struct CameraPathFile {
  int width = 0, height = 0;  // render_width, render_height
  double fps = 30;
  std::vector<PathCamera> cameras;
};

// A frame as the model renders it: pinhole intrinsics and the pose in the prepared (normalised)
// scene's frame.
struct RenderFrame {
  PinholeCamera camera;
  Eigen::Matrix4d world_from_cam;
};

// Throws InputError naming the file and the entry (camera_path[3].fov, ...) for a missing field,
// a matrix that is not rigid, a fov outside (0, 180), a size that is not positive, or a camera type
// other than perspective.
CameraPathFile ReadCameraPathFile(const std::string& path);
// Writes atomically; doubles as they are (the JSON keeps every bit).
void WriteCameraPathFile(const std::string& path, const CameraPathFile& file);

// Poses of the prepared scene (its normalised frame) as a path file of `width` x `height` with a
// vertical field of view of `fov_degrees`.
CameraPathFile PathFileFromPoses(const PreparedScene& scene, const std::vector<Eigen::Matrix4d>& normalised_poses,
                                 int width, int height, double fov_degrees);
// The frames to render, `scale` times the file's size.
std::vector<RenderFrame> RenderFramesOf(const CameraPathFile& file, const PreparedScene& scene, double scale = 1.0);

// The vertical field of view of a camera, in degrees.
double VerticalFovDegrees(const PinholeCamera& camera);

}  // namespace nerf

#endif  // PIPELINE_CAMERA_PATH_FILE_H_
