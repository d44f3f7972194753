// COLMAP's sparse reconstruction read into memory: our own reader of the binary model
// (cameras.bin, images.bin, points3D.bin) and of the text model (cameras.txt, images.txt,
// points3D.txt), in COLMAP's own conventions (cam_from_world, x right, y down, z forward).
#ifndef SFM_COLMAP_MODEL_H_
#define SFM_COLMAP_MODEL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace nerf {

struct ColmapCamera {
  uint32_t camera_id = 0;
  std::string model;  // e.g. "SIMPLE_RADIAL"
  uint64_t width = 0, height = 0;
  std::vector<double> params;
  // Focal lengths (fx, fy) and principal point of any supported model.
  double fx() const;
  double fy() const;
  double cx() const;
  double cy() const;

 private:
  bool HasTwoFocals() const;
};

struct ColmapImage {
  uint32_t image_id = 0;
  uint32_t camera_id = 0;
  std::string name;
  Eigen::Quaterniond cam_from_world_rotation;
  Eigen::Vector3d cam_from_world_translation;
  size_t num_points2d = 0;
  std::vector<uint64_t> point3d_ids;  // of the observed points with a 3D point
};

struct ColmapPoint {
  Eigen::Vector3d xyz;
  double error = 0;
  std::vector<uint32_t> image_ids;  // the track
};

struct ColmapModel {
  std::map<uint32_t, ColmapCamera> cameras;
  std::map<uint32_t, ColmapImage> images;
  std::map<uint64_t, ColmapPoint> points;
  double MeanReprojectionError() const;
};

// Reads `dir` holding either the binary or the text model (binary preferred). Throws InputError
// naming the file for missing, truncated or malformed data.
ColmapModel ReadColmapModel(const std::string& dir);
ColmapModel ReadColmapBinaryModel(const std::string& dir);
// The same from the three files' bytes; `dir` names them in errors.
ColmapModel ParseColmapBinaryModel(const std::string& cameras_bin, const std::string& images_bin,
                                   const std::string& points3d_bin, const std::string& dir);
ColmapModel ReadColmapTextModel(const std::string& dir);

// Writes the binary model (used by tests to make models and by nothing else).
void WriteColmapBinaryModel(const std::string& dir, const ColmapModel& model);

}  // namespace nerf

#endif  // SFM_COLMAP_MODEL_H_
