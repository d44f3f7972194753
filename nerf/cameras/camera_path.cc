#include "nerf/cameras/camera_path.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "util/median.h"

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

std::vector<Eigen::Matrix4d> TrainingCameraPoses(const PreparedScene& scene) {
  std::vector<Eigen::Matrix4d> poses;
  for (int v : scene.ViewsInSplit(Split::kTrain)) poses.push_back(scene.views[v].world_from_cam);
  return poses;
}

namespace {

// A camera of the capture path's key sequence: its centre and its rotation as a quaternion.
struct KeyCamera {
  Eigen::Vector3d centre;
  Eigen::Vector4d rotation;  // quaternion (x, y, z, w), sign-aligned with its predecessor
};

std::vector<KeyCamera> SmoothedKeyCameras(const std::vector<Eigen::Matrix4d>& poses, double sigma) {
  std::vector<KeyCamera> raw(poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    raw[i].centre = poses[i].block<3, 1>(0, 3);
    raw[i].rotation = Eigen::Quaterniond(Eigen::Matrix3d(poses[i].block<3, 3>(0, 0))).normalized().coeffs();
    if (i > 0 && raw[i].rotation.dot(raw[i - 1].rotation) < 0) raw[i].rotation = -raw[i].rotation;
  }
  const int reach = static_cast<int>(std::ceil(3 * sigma));
  std::vector<KeyCamera> smoothed(raw.size());
  for (int i = 0; i < static_cast<int>(raw.size()); ++i) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    Eigen::Vector4d rotation = Eigen::Vector4d::Zero();
    double total = 0;
    for (int j = std::max(0, i - reach); j <= std::min<int>(raw.size() - 1, i + reach); ++j) {
      const double w = std::exp(-0.5 * (j - i) * (j - i) / (sigma * sigma));
      centre += w * raw[j].centre;
      rotation += w * raw[j].rotation;
      total += w;
    }
    smoothed[i].centre = centre / total;
    smoothed[i].rotation = rotation.normalized();
  }
  return smoothed;
}

// Uniform Catmull-Rom between b and c (u in [0, 1]), a and d their outer neighbours.
template <typename Vector>
Vector CatmullRom(const Vector& a, const Vector& b, const Vector& c, const Vector& d, double u) {
  const double u2 = u * u, u3 = u2 * u;
  return 0.5 * ((2 * b) + (c - a) * u + (2 * a - 5 * b + 4 * c - d) * u2 + (3 * b - a - 3 * c + d) * u3);
}

double RotationAngle(const Eigen::Vector4d& a, const Eigen::Vector4d& b) {
  return 2 * std::acos(std::min(1.0, std::abs(a.dot(b))));
}

}  // namespace

std::vector<Eigen::Matrix4d> CapturePath(const PreparedScene& scene, int n_frames) {
  const std::vector<Eigen::Matrix4d> poses = TrainingCameraPoses(scene);
  if (poses.size() < 2) return std::vector<Eigen::Matrix4d>(n_frames, poses.empty() ? Eigen::Matrix4d::Identity() : poses[0]);
  const double sigma = std::max(1.0, static_cast<double>(poses.size()) / n_frames);
  const std::vector<KeyCamera> keys = SmoothedKeyCameras(poses, sigma);
  const size_t n = keys.size();
  // Each step's length: translation plus rotation, the rotation in units of the median step.
  std::vector<double> moves(n - 1), turns(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) {
    moves[i] = (keys[i + 1].centre - keys[i].centre).norm();
    turns[i] = RotationAngle(keys[i].rotation, keys[i + 1].rotation);
  }
  const double median_move = UpperMedian(moves), median_turn = UpperMedian(turns);
  const double turn_weight = median_turn > 1e-12 ? median_move / median_turn : 0.0;
  std::vector<double> start(n, 0.0);  // the time at which the path reaches key i
  for (size_t i = 0; i + 1 < n; ++i) start[i + 1] = start[i] + std::sqrt(moves[i] + turn_weight * turns[i]);
  const double total = start[n - 1];
  if (!(total > 0)) return std::vector<Eigen::Matrix4d>(n_frames, poses[0]);
  auto key = [&](int i) { return keys[std::clamp<int>(i, 0, n - 1)]; };
  std::vector<Eigen::Matrix4d> path;
  size_t segment = 0;
  for (int f = 0; f < n_frames; ++f) {
    const double t = n_frames == 1 ? 0.0 : total * f / (n_frames - 1);
    while (segment + 2 < n && start[segment + 1] <= t) ++segment;
    const double length = start[segment + 1] - start[segment];
    const double u = length > 0 ? std::clamp((t - start[segment]) / length, 0.0, 1.0) : 0.0;
    const int i = static_cast<int>(segment);
    // Beyond the ends the sequence continues straight (a mirrored point), so it does not bend back.
    const KeyCamera a = i == 0 ? KeyCamera{2 * keys[0].centre - keys[1].centre, keys[0].rotation} : key(i - 1);
    const KeyCamera b = key(i), c = key(i + 1);
    const KeyCamera d = i + 2 >= static_cast<int>(n) ? KeyCamera{2 * c.centre - b.centre, c.rotation} : key(i + 2);
    const Eigen::Vector3d centre = CatmullRom(a.centre, b.centre, c.centre, d.centre, u);
    const Eigen::Vector4d q = CatmullRom(a.rotation, b.rotation, c.rotation, d.rotation, u).normalized();
    Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();
    pose.block<3, 3>(0, 0) = Eigen::Quaterniond(q(3), q(0), q(1), q(2)).toRotationMatrix();
    pose.block<3, 1>(0, 3) = centre;
    path.push_back(pose);
  }
  return path;
}

}  // namespace nerf
