#include "pipeline/camera_path_file.h"

#include <Eigen/Dense>
#include <cmath>
#include <nlohmann/json.hpp>

#include "pipeline/camera_export.h"
#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace {

const nlohmann::json& Field(const nlohmann::json& object, const std::string& key, const std::string& file,
                            const std::string& where) {
  CheckInput(object.is_object(), file, where.empty() ? "expected a JSON object" : where + ": expected a JSON object");
  CheckInput(object.contains(key), file, "missing field ", where.empty() ? key : where + "." + key);
  return object[key];
}

double Number(const nlohmann::json& value, const std::string& file, const std::string& name) {
  CheckInput(value.is_number(), file, name, ": expected a number, got ", value.dump());
  const double number = value.get<double>();
  CheckInput(std::isfinite(number), file, name, ": not a finite number");
  return number;
}

int PositiveSize(const nlohmann::json& object, const std::string& key, const std::string& file) {
  const double value = Number(Field(object, key, file, ""), file, key);
  CheckInput(value >= 1 && value <= 65536 && value == std::floor(value), file, key,
             ": expected a whole number of pixels in [1, 65536], got ", value);
  return static_cast<int>(value);
}

Eigen::Matrix4d RigidMatrix(const nlohmann::json& value, const std::string& file, const std::string& name) {
  // Flat, row by row (nerfstudio's form), or as 4 rows of 4.
  std::vector<double> entries;
  if (value.is_array() && value.size() == 4 && value[0].is_array()) {
    for (const auto& row : value) {
      CheckInput(row.is_array() && row.size() == 4, file, name, ": expected 4 rows of 4 numbers");
      for (const auto& v : row) entries.push_back(Number(v, file, name));
    }
  } else {
    CheckInput(value.is_array() && value.size() == 16, file, name,
               ": expected 16 numbers (a 4x4 matrix row by row), got ", value.is_array() ? value.size() : 0);
    for (const auto& v : value) entries.push_back(Number(v, file, name));
  }
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m(r, c) = entries[4 * r + c];
  }
  CheckInput((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() < 1e-9, file, name,
             ": last row must be 0 0 0 1 (the matrix is read row by row)");
  const Eigen::Matrix3d r = m.block<3, 3>(0, 0);
  const double off = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm();
  CheckInput(off < 1e-5 && r.determinant() > 0, file, name,
             ": not a rigid transform (its rotation part is not a rotation: |R^T R - I| = ", off, ", det ",
             r.determinant(), ")");
  return m;
}

}  // namespace

double VerticalFovDegrees(const PinholeCamera& camera) {
  return 2 * std::atan(0.5 * camera.height / camera.fy) * 180 / M_PI;
}

CameraPathFile ReadCameraPathFile(const std::string& path) {
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(ReadFileToString(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(StrCat(path, ": not valid JSON (", e.what(), ")"));
  }
  CheckInput(json.is_object(), path, "expected a JSON object (nerfstudio's camera_path.json)");
  if (json.contains("camera_type")) {
    CheckInput(json["camera_type"] == "perspective", path, "camera_type ", json["camera_type"].dump(),
               ": only perspective cameras are rendered");
  }
  CameraPathFile file;
  file.width = PositiveSize(json, "render_width", path);
  file.height = PositiveSize(json, "render_height", path);
  if (json.contains("fps")) {
    file.fps = Number(json["fps"], path, "fps");
    CheckInput(file.fps > 0 && file.fps <= 240, path, "fps: expected a rate in (0, 240], got ", file.fps);
  }
  const nlohmann::json& cameras = Field(json, "camera_path", path, "");
  CheckInput(cameras.is_array() && !cameras.empty(), path, "camera_path: expected a non-empty list of cameras");
  for (size_t i = 0; i < cameras.size(); ++i) {
    const std::string where = StrCat("camera_path[", i, "]");
    PathCamera camera;
    camera.camera_to_world =
        RigidMatrix(Field(cameras[i], "camera_to_world", path, where), path, where + ".camera_to_world");
    camera.fov_degrees = Number(Field(cameras[i], "fov", path, where), path, where + ".fov");
    CheckInput(camera.fov_degrees > 0 && camera.fov_degrees < 180, path, where,
               ".fov: expected a vertical field of view in degrees in (0, 180), got ", camera.fov_degrees);
    file.cameras.push_back(camera);
  }
  return file;
}

void WriteCameraPathFile(const std::string& path, const CameraPathFile& file) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const PathCamera& camera : file.cameras) {
    std::vector<double> flat;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) flat.push_back(camera.camera_to_world(r, c));
    }
    cameras.push_back({{"camera_to_world", flat},
                       {"fov", camera.fov_degrees},
                       {"aspect", static_cast<double>(file.width) / file.height}});
  }
  const nlohmann::json json = {{"camera_type", "perspective"},
                               {"render_width", file.width},
                               {"render_height", file.height},
                               {"fps", file.fps},
                               {"seconds", file.cameras.size() / file.fps},
                               {"camera_path", cameras}};
  WriteStringAtomically(path, json.dump(1) + "\n");
}

CameraPathFile PathFileFromPoses(const PreparedScene& scene, const std::vector<Eigen::Matrix4d>& normalised_poses,
                                 int width, int height, double fov_degrees) {
  CameraPathFile file;
  file.width = width;
  file.height = height;
  for (const Eigen::Matrix4d& pose : normalised_poses) {
    PathCamera camera;
    camera.camera_to_world = WorldPoseFromNormalised(scene, pose);
    // The normalisation is a similarity; take out the rounding it leaves in the rotation.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(camera.camera_to_world.block<3, 3>(0, 0),
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    camera.camera_to_world.block<3, 3>(0, 0) = svd.matrixU() * svd.matrixV().transpose();
    camera.camera_to_world.row(3) << 0, 0, 0, 1;
    camera.fov_degrees = fov_degrees;
    file.cameras.push_back(camera);
  }
  return file;
}

std::vector<RenderFrame> RenderFramesOf(const CameraPathFile& file, const PreparedScene& scene, double scale) {
  std::vector<RenderFrame> frames;
  const int width = std::max(2, static_cast<int>(std::lround(file.width * scale)));
  const int height = std::max(2, static_cast<int>(std::lround(file.height * scale)));
  for (const PathCamera& path_camera : file.cameras) {
    RenderFrame frame;
    frame.camera.width = width;
    frame.camera.height = height;
    frame.camera.fx = frame.camera.fy = 0.5 * height / std::tan(0.5 * path_camera.fov_degrees * M_PI / 180);
    frame.camera.cx = 0.5 * width;
    frame.camera.cy = 0.5 * height;
    frame.world_from_cam = NormalisedPoseFromWorld(scene, path_camera.camera_to_world);
    frames.push_back(frame);
  }
  return frames;
}

}  // namespace nerf
