// The one place where camera pose conventions are converted.
//
// OUR CONVENTION (every Scene, ray generator and renderer uses it):
//   A pose is `world_from_cam`, the 4x4 camera-to-world transform: x_world = R * x_cam + c, with the
//   camera centre c in the last column. Camera axes are OpenGL's: x right, y up, z backwards (the camera
//   looks down -z). Intrinsics are pinhole (fx, fy, cx, cy) in pixels of the loaded image.
//
// Other conventions met at the boundaries, each converted by one function pair here:
//   LLFF poses_bounds.npy: 3x5 [R | c | hwf] with rotation columns [down, right, backwards].
//   Blender / instant-ngp transforms.json: 4x4 camera-to-world, OpenGL axes (same as ours).
//   COLMAP: cam_from_world (world-to-camera) R, t with camera axes x right, y down, z forward.
#ifndef DATASETS_CAMERA_CONVENTIONS_H_
#define DATASETS_CAMERA_CONVENTIONS_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

namespace nerf {

using Matrix34d = Eigen::Matrix<double, 3, 4>;
using Matrix35d = Eigen::Matrix<double, 3, 5>;

// Checks that the rotation block of a world_from_cam is a rotation: orthonormal (every entry of
// R^T R - I within kRotationTolerance) with determinant +1 (within the same). Throws InputError
// naming `where` otherwise (a zero block, a scaled one, a reflection).
constexpr double kRotationTolerance = 1e-3;
void CheckRotation(const Eigen::Matrix4d& world_from_cam, const std::string& where);

// LLFF 3x5 [down, right, backwards | centre | hwf] -> our world_from_cam (hwf dropped).
Eigen::Matrix4d WorldFromCamFromLlff(const Matrix35d& llff);
// Our world_from_cam + (height, width, focal) -> LLFF 3x5.
Matrix35d LlffFromWorldFromCam(const Eigen::Matrix4d& world_from_cam, double height, double width,
                               double focal);

// Blender / instant-ngp transform_matrix (OpenGL axes, camera-to-world): identical to ours, kept as a
// named step so that every loader goes through this file.
Eigen::Matrix4d WorldFromCamFromOpenGl(const Eigen::Matrix4d& transform_matrix);
Eigen::Matrix4d OpenGlFromWorldFromCam(const Eigen::Matrix4d& world_from_cam);

// COLMAP cam_from_world (x right, y down, z forward) -> our world_from_cam, and back.
Eigen::Matrix4d WorldFromCamFromColmap(const Eigen::Quaterniond& cam_from_world_rotation,
                                       const Eigen::Vector3d& cam_from_world_translation);
void ColmapFromWorldFromCam(const Eigen::Matrix4d& world_from_cam,
                            Eigen::Quaterniond* cam_from_world_rotation,
                            Eigen::Vector3d* cam_from_world_translation);

}  // namespace nerf

#endif  // DATASETS_CAMERA_CONVENTIONS_H_
