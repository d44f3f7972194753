#include "nerf/cameras/camera_path.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace nerf {

std::vector<Eigen::Matrix4d> SpiralPath(const PreparedScene& scene, int n_frames, double rotations,
                                        double zrate) {
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  const Eigen::Matrix4d average = AveragePose(poses);
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const Eigen::Matrix4d& pose : poses) up += pose.block<3, 1>(0, 1);
  up.normalize();
  const double close_depth = 0.9 * scene.min_bound, inf_depth = 5.0 * scene.max_bound;
  const double focal = 1.0 / (0.25 / close_depth + 0.75 / inf_depth);
  // 90th percentile of |centre| per axis, in the average pose's frame (nerf-pytorch uses the
  // recentred poses, whose frame this is).
  Eigen::Vector3d radii;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> values;
    for (const Eigen::Matrix4d& pose : poses) {
      values.push_back(std::abs((average.inverse() * pose)(k, 3)));
    }
    std::sort(values.begin(), values.end());
    const double position = 0.9 * (values.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(position));
    const size_t hi = std::min(values.size() - 1, lo + 1);
    radii[k] = values[lo] + (position - lo) * (values[hi] - values[lo]);
  }
  std::vector<Eigen::Matrix4d> path;
  for (int i = 0; i < n_frames; ++i) {
    const double theta = 2 * M_PI * rotations * i / n_frames;
    const Eigen::Vector4d offset(std::cos(theta) * radii[0], -std::sin(theta) * radii[1],
                                 -std::sin(theta * zrate) * radii[2], 1.0);
    const Eigen::Vector3d centre = (average * offset).head<3>();
    const Eigen::Vector3d target = (average * Eigen::Vector4d(0, 0, -focal, 1)).head<3>();
    path.push_back(ViewMatrix(centre - target, up, centre));
  }
  return path;
}

std::vector<Eigen::Matrix4d> CirclePath(const PreparedScene& scene, int n_frames) {
  const Eigen::Vector3d focus = FocusPoint(scene);
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const PreparedView& view : scene.views) up += view.world_from_cam.block<3, 1>(0, 1);
  up.normalize();
  // Mean height above the focus along `up` and mean horizontal distance.
  double height = 0, radius = 0;
  for (const PreparedView& view : scene.views) {
    const Eigen::Vector3d offset = view.world_from_cam.block<3, 1>(0, 3) - focus;
    const double h = offset.dot(up);
    height += h;
    radius += (offset - h * up).norm();
  }
  height /= scene.views.size();
  radius /= scene.views.size();
  // A horizontal basis.
  Eigen::Vector3d e1 = up.unitOrthogonal();
  const Eigen::Vector3d e2 = up.cross(e1);
  std::vector<Eigen::Matrix4d> path;
  for (int i = 0; i < n_frames; ++i) {
    const double theta = 2 * M_PI * i / n_frames;
    const Eigen::Vector3d centre = focus + height * up + radius * (std::cos(theta) * e1 + std::sin(theta) * e2);
    path.push_back(ViewMatrix(centre - focus, up, centre));
  }
  return path;
}

std::vector<Eigen::Matrix4d> OrbitPath(const PreparedScene& scene, int n_frames) {
  std::vector<Eigen::Matrix4d> poses;
  for (const PreparedView& view : scene.views) poses.push_back(view.world_from_cam);
  const Eigen::Vector3d focus = FocusPoint(scene);
  const Eigen::Vector3d up = CameraUpDirection(poses);
  // Horizontal axes: e1 along the centres' widest horizontal spread.
  Eigen::Matrix3d spread = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix4d& pose : poses) {
    Eigen::Vector3d offset = pose.block<3, 1>(0, 3) - focus;
    offset -= offset.dot(up) * up;
    spread += offset * offset.transpose();
  }
  Eigen::Vector3d e1 = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(spread).eigenvectors().col(2);
  e1 = (e1 - e1.dot(up) * up);
  if (e1.norm() < 1e-9) e1 = up.unitOrthogonal();
  e1.normalize();
  const Eigen::Vector3d e2 = up.cross(e1);
  // Least squares a x^2 + 2 b x y + c y^2 = 1 over the centres' horizontal coordinates.
  Eigen::MatrixXd design(poses.size(), 3);
  double height = 0, radius = 0, turning = 0;
  std::vector<Eigen::Vector2d> flat;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d offset = poses[i].block<3, 1>(0, 3) - focus;
    const Eigen::Vector2d p(offset.dot(e1), offset.dot(e2));
    flat.push_back(p);
    design.row(i) << p.x() * p.x(), 2 * p.x() * p.y(), p.y() * p.y();
    height += offset.dot(up);
    radius += p.norm();
    if (i > 0) turning += flat[i - 1].x() * p.y() - flat[i - 1].y() * p.x();
  }
  height /= poses.size();
  radius /= poses.size();
  const Eigen::Vector3d abc = design.colPivHouseholderQr().solve(Eigen::VectorXd::Ones(poses.size()));
  Eigen::Matrix2d conic;
  conic << abc(0), abc(1), abc(1), abc(2);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> axes(conic);
  const bool ellipse = axes.eigenvalues().minCoeff() > 0 && abc.allFinite();
  const double direction = turning < 0 ? -1.0 : 1.0;
  // Start where the first camera stands.
  double start = std::atan2(flat[0].y(), flat[0].x());
  if (ellipse) {
    const Eigen::Vector2d q = axes.eigenvectors().transpose() * flat[0];
    start = std::atan2(q.y() * std::sqrt(axes.eigenvalues()(1)), q.x() * std::sqrt(axes.eigenvalues()(0)));
  }
  std::vector<Eigen::Matrix4d> path;
  for (int i = 0; i < n_frames; ++i) {
    const double theta = start + direction * 2 * M_PI * i / n_frames;
    Eigen::Vector2d p(radius * std::cos(theta), radius * std::sin(theta));
    if (ellipse) {
      p = axes.eigenvectors() * Eigen::Vector2d(std::cos(theta) / std::sqrt(axes.eigenvalues()(0)),
                                                std::sin(theta) / std::sqrt(axes.eigenvalues()(1)));
    }
    const Eigen::Vector3d centre = focus + height * up + p.x() * e1 + p.y() * e2;
    path.push_back(ViewMatrix(centre - focus, up, centre));
  }
  return path;
}

}  // namespace nerf
