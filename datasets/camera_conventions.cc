#include "datasets/camera_conventions.h"

#include <cmath>

#include "util/error.h"

namespace nerf {

Eigen::Matrix4d WorldFromCamFromLlff(const Matrix35d& llff) {
  // LLFF columns are [down, right, backwards]; ours are [right, up, backwards] = [col1, -col0, col2].
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.block<3, 1>(0, 0) = llff.col(1);
  world_from_cam.block<3, 1>(0, 1) = -llff.col(0);
  world_from_cam.block<3, 1>(0, 2) = llff.col(2);
  world_from_cam.block<3, 1>(0, 3) = llff.col(3);
  return world_from_cam;
}

Matrix35d LlffFromWorldFromCam(const Eigen::Matrix4d& world_from_cam, double height, double width,
                               double focal) {
  Matrix35d llff;
  llff.col(0) = -world_from_cam.block<3, 1>(0, 1);  // down = -up
  llff.col(1) = world_from_cam.block<3, 1>(0, 0);   // right
  llff.col(2) = world_from_cam.block<3, 1>(0, 2);   // backwards
  llff.col(3) = world_from_cam.block<3, 1>(0, 3);
  llff.col(4) << height, width, focal;
  return llff;
}

Eigen::Matrix4d WorldFromCamFromOpenGl(const Eigen::Matrix4d& transform_matrix) {
  return transform_matrix;
}

Eigen::Matrix4d OpenGlFromWorldFromCam(const Eigen::Matrix4d& world_from_cam) {
  return world_from_cam;
}

Eigen::Matrix4d WorldFromCamFromColmap(const Eigen::Quaterniond& cam_from_world_rotation,
                                       const Eigen::Vector3d& cam_from_world_translation) {
  // Invert world->camera, then turn COLMAP's camera axes (x right, y down, z forward) into OpenGL's
  // (x right, y up, z backwards) by negating the y and z columns.
  const Eigen::Matrix3d world_from_cam_rotation =
      cam_from_world_rotation.normalized().toRotationMatrix().transpose();
  Eigen::Matrix4d world_from_cam = Eigen::Matrix4d::Identity();
  world_from_cam.block<3, 3>(0, 0) = world_from_cam_rotation;
  world_from_cam.block<3, 1>(0, 1) *= -1.0;
  world_from_cam.block<3, 1>(0, 2) *= -1.0;
  world_from_cam.block<3, 1>(0, 3) = -world_from_cam_rotation * cam_from_world_translation;
  return world_from_cam;
}

void ColmapFromWorldFromCam(const Eigen::Matrix4d& world_from_cam,
                            Eigen::Quaterniond* cam_from_world_rotation,
                            Eigen::Vector3d* cam_from_world_translation) {
  Eigen::Matrix3d world_from_colmap_cam = world_from_cam.block<3, 3>(0, 0);
  world_from_colmap_cam.col(1) *= -1.0;
  world_from_colmap_cam.col(2) *= -1.0;
  const Eigen::Matrix3d rotation = world_from_colmap_cam.transpose();
  *cam_from_world_rotation = Eigen::Quaterniond(rotation);
  *cam_from_world_translation = -rotation * world_from_cam.block<3, 1>(0, 3);
}

void CheckRotation(const Eigen::Matrix4d& world_from_cam, const std::string& where) {
  const Eigen::Matrix3d r = world_from_cam.block<3, 3>(0, 0);
  const double off = (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = r.determinant();
  CheckInput(r.allFinite() && off <= kRotationTolerance && std::abs(det - 1.0) <= kRotationTolerance, where,
             "camera rotation is not a rotation (R^T R differs from the identity by ", off, ", determinant ", det,
             "; both must be within ", kRotationTolerance, " of a rotation's)");
}

}  // namespace nerf
