#include "sfm/colmap_model.h"

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "util/atomic_file.h"
#include "util/error.h"

namespace nerf {
namespace fs = std::filesystem;

namespace {

struct ModelInfo {
  int id;
  const char* name;
  int num_params;
};
// COLMAP's camera models (src/base/camera_models.h).
constexpr ModelInfo kModels[] = {
    {0, "SIMPLE_PINHOLE", 3}, {1, "PINHOLE", 4},        {2, "SIMPLE_RADIAL", 4},
    {3, "RADIAL", 5},         {4, "OPENCV", 8},         {5, "OPENCV_FISHEYE", 8},
    {6, "FULL_OPENCV", 12},   {7, "FOV", 5},            {8, "SIMPLE_RADIAL_FISHEYE", 4},
    {9, "RADIAL_FISHEYE", 5}, {10, "THIN_PRISM_FISHEYE", 12}};

const ModelInfo* ModelById(int id) {
  for (const ModelInfo& m : kModels) {
    if (m.id == id) return &m;
  }
  return nullptr;
}
const ModelInfo* ModelByName(const std::string& name) {
  for (const ModelInfo& m : kModels) {
    if (name == m.name) return &m;
  }
  return nullptr;
}

class BinaryReader {
 public:
  BinaryReader(const std::string& bytes, const std::string& path) : path_(path), bytes_(bytes) {}
  template <typename T>
  T Read() {
    CheckInput(offset_ + sizeof(T) <= bytes_.size(), path_, "truncated COLMAP file at byte ", offset_);
    T value;
    std::memcpy(&value, bytes_.data() + offset_, sizeof(T));
    offset_ += sizeof(T);
    return value;
  }
  std::string ReadString() {
    const size_t end = bytes_.find('\0', offset_);
    CheckInput(end != std::string::npos, path_, "truncated COLMAP file (unterminated name)");
    std::string s = bytes_.substr(offset_, end - offset_);
    offset_ = end + 1;
    return s;
  }
  void Skip(size_t n) {
    CheckInput(offset_ + n <= bytes_.size(), path_, "truncated COLMAP file at byte ", offset_);
    offset_ += n;
  }
  // Guards counts read from the file against absurd values before allocating.
  void CheckCount(uint64_t count, size_t min_bytes_each) {
    CheckInput(count <= (bytes_.size() - offset_) / std::max<size_t>(1, min_bytes_each), path_,
               "corrupt COLMAP file (count ", count, " exceeds the file size)");
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  const std::string& bytes_;
  size_t offset_ = 0;
};

template <typename T>
void Append(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

std::vector<std::string> DataLines(const std::string& path) {
  std::istringstream in(ReadFileToString(path));
  std::vector<std::string> lines;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    lines.push_back(line);
  }
  return lines;
}

}  // namespace

bool ColmapCamera::HasTwoFocals() const {
  return model == "PINHOLE" || model == "OPENCV" || model == "OPENCV_FISHEYE" || model == "FULL_OPENCV" ||
         model == "FOV" || model == "THIN_PRISM_FISHEYE";
}
double ColmapCamera::fx() const { return params.empty() ? 0.0 : params[0]; }
double ColmapCamera::fy() const { return HasTwoFocals() ? params[1] : fx(); }
double ColmapCamera::cx() const { return params[HasTwoFocals() ? 2 : 1]; }
double ColmapCamera::cy() const { return params[HasTwoFocals() ? 3 : 2]; }

double ColmapModel::MeanReprojectionError() const {
  double sum = 0;
  for (const auto& [id, point] : points) sum += point.error;
  return points.empty() ? 0.0 : sum / points.size();
}

ColmapModel ReadColmapBinaryModel(const std::string& dir) {
  auto read = [&](const char* name) { return ReadFileToString((fs::path(dir) / name).string()); };
  return ParseColmapBinaryModel(read("cameras.bin"), read("images.bin"), read("points3D.bin"), dir);
}

ColmapModel ParseColmapBinaryModel(const std::string& cameras_bin, const std::string& images_bin,
                                   const std::string& points3d_bin, const std::string& dir) {
  ColmapModel model;
  {
    BinaryReader in(cameras_bin, (fs::path(dir) / "cameras.bin").string());
    const uint64_t n = in.Read<uint64_t>();
    in.CheckCount(n, 24);
    for (uint64_t i = 0; i < n; ++i) {
      ColmapCamera camera;
      camera.camera_id = in.Read<uint32_t>();
      const int model_id = in.Read<int32_t>();
      const ModelInfo* info = ModelById(model_id);
      CheckInput(info != nullptr, in.path(), "unknown camera model id ", model_id);
      camera.model = info->name;
      camera.width = in.Read<uint64_t>();
      camera.height = in.Read<uint64_t>();
      for (int p = 0; p < info->num_params; ++p) camera.params.push_back(in.Read<double>());
      model.cameras[camera.camera_id] = camera;
    }
  }
  {
    BinaryReader in(images_bin, (fs::path(dir) / "images.bin").string());
    const uint64_t n = in.Read<uint64_t>();
    in.CheckCount(n, 64);
    for (uint64_t i = 0; i < n; ++i) {
      ColmapImage image;
      image.image_id = in.Read<uint32_t>();
      const double qw = in.Read<double>(), qx = in.Read<double>(), qy = in.Read<double>(), qz = in.Read<double>();
      image.cam_from_world_rotation = Eigen::Quaterniond(qw, qx, qy, qz);
      for (int k = 0; k < 3; ++k) image.cam_from_world_translation[k] = in.Read<double>();
      image.camera_id = in.Read<uint32_t>();
      image.name = in.ReadString();
      image.num_points2d = in.Read<uint64_t>();
      in.CheckCount(image.num_points2d, 24);
      for (size_t p = 0; p < image.num_points2d; ++p) {
        in.Skip(16);  // x, y
        const uint64_t id = in.Read<uint64_t>();
        if (id != static_cast<uint64_t>(-1)) image.point3d_ids.push_back(id);
      }
      CheckInput(model.cameras.count(image.camera_id), in.path(), "image ", image.name,
                 " refers to missing camera ", image.camera_id);
      model.images[image.image_id] = image;
    }
  }
  {
    BinaryReader in(points3d_bin, (fs::path(dir) / "points3D.bin").string());
    const uint64_t n = in.Read<uint64_t>();
    in.CheckCount(n, 43);
    for (uint64_t i = 0; i < n; ++i) {
      const uint64_t id = in.Read<uint64_t>();
      ColmapPoint point;
      for (int k = 0; k < 3; ++k) point.xyz[k] = in.Read<double>();
      in.Skip(3);  // colour
      point.error = in.Read<double>();
      const uint64_t track = in.Read<uint64_t>();
      in.CheckCount(track, 8);
      for (uint64_t t = 0; t < track; ++t) {
        point.image_ids.push_back(in.Read<uint32_t>());
        in.Skip(4);  // point2D index
      }
      model.points[id] = point;
    }
  }
  return model;
}

ColmapModel ReadColmapTextModel(const std::string& dir) {
  ColmapModel model;
  const std::string cameras_path = (fs::path(dir) / "cameras.txt").string();
  for (const std::string& line : DataLines(cameras_path)) {
    std::istringstream in(line);
    ColmapCamera camera;
    in >> camera.camera_id >> camera.model >> camera.width >> camera.height;
    const ModelInfo* info = ModelByName(camera.model);
    CheckInput(static_cast<bool>(in) && info != nullptr, cameras_path, "malformed line '", line, "'");
    double p;
    while (in >> p) camera.params.push_back(p);
    CheckInput(static_cast<int>(camera.params.size()) == info->num_params, cameras_path, "camera ",
               camera.camera_id, " has ", camera.params.size(), " parameters, ", camera.model, " needs ",
               info->num_params);
    model.cameras[camera.camera_id] = camera;
  }
  const std::string images_path = (fs::path(dir) / "images.txt").string();
  // Two lines per image (pose, then observations); the second may be empty, so keep empty lines.
  std::vector<std::string> lines;
  {
    std::istringstream in(ReadFileToString(images_path));
    std::string line;
    while (std::getline(in, line)) {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (!line.empty() && line[0] == '#') continue;
      lines.push_back(line);
    }
    while (!lines.empty() && lines.back().empty() && lines.size() % 2 == 1) lines.pop_back();
  }
  for (size_t i = 0; i + 1 < lines.size() || (i < lines.size() && !lines[i].empty()); i += 2) {
    if (lines[i].empty()) continue;
    std::istringstream in(lines[i]);
    ColmapImage image;
    double qw, qx, qy, qz;
    in >> image.image_id >> qw >> qx >> qy >> qz >> image.cam_from_world_translation[0] >>
        image.cam_from_world_translation[1] >> image.cam_from_world_translation[2] >> image.camera_id;
    CheckInput(static_cast<bool>(in), images_path, "malformed image line '", lines[i], "'");
    std::getline(in >> std::ws, image.name);
    CheckInput(!image.name.empty(), images_path, "image ", image.image_id, " has no name");
    image.cam_from_world_rotation = Eigen::Quaterniond(qw, qx, qy, qz);
    if (i + 1 < lines.size()) {
      std::istringstream points(lines[i + 1]);
      double x, y;
      long long point_id;
      while (points >> x >> y >> point_id) {
        ++image.num_points2d;
        if (point_id >= 0) image.point3d_ids.push_back(static_cast<uint64_t>(point_id));
      }
    }
    CheckInput(model.cameras.count(image.camera_id), images_path, "image ", image.name,
               " refers to missing camera ", image.camera_id);
    model.images[image.image_id] = image;
  }
  const std::string points_path = (fs::path(dir) / "points3D.txt").string();
  for (const std::string& line : DataLines(points_path)) {
    std::istringstream in(line);
    uint64_t id;
    ColmapPoint point;
    int r, g, b;
    in >> id >> point.xyz[0] >> point.xyz[1] >> point.xyz[2] >> r >> g >> b >> point.error;
    CheckInput(static_cast<bool>(in), points_path, "malformed line '", line, "'");
    uint32_t image_id, point2d;
    while (in >> image_id >> point2d) point.image_ids.push_back(image_id);
    model.points[id] = point;
  }
  return model;
}

ColmapModel ReadColmapModel(const std::string& dir) {
  CheckInput(fs::is_directory(dir), dir, "COLMAP model folder not found");
  if (fs::exists(fs::path(dir) / "cameras.bin")) return ReadColmapBinaryModel(dir);
  if (fs::exists(fs::path(dir) / "cameras.txt")) return ReadColmapTextModel(dir);
  throw InputError(StrCat(dir, ": no COLMAP model (cameras.bin or cameras.txt)"));
}

void WriteColmapBinaryModel(const std::string& dir, const ColmapModel& model) {
  std::string cameras, images, points;
  Append(&cameras, static_cast<uint64_t>(model.cameras.size()));
  for (const auto& [id, camera] : model.cameras) {
    Append(&cameras, camera.camera_id);
    Append(&cameras, static_cast<int32_t>(ModelByName(camera.model)->id));
    Append(&cameras, camera.width);
    Append(&cameras, camera.height);
    for (double p : camera.params) Append(&cameras, p);
  }
  Append(&images, static_cast<uint64_t>(model.images.size()));
  for (const auto& [id, image] : model.images) {
    Append(&images, image.image_id);
    const Eigen::Quaterniond& q = image.cam_from_world_rotation;
    for (double v : {q.w(), q.x(), q.y(), q.z()}) Append(&images, v);
    for (int k = 0; k < 3; ++k) Append(&images, image.cam_from_world_translation[k]);
    Append(&images, image.camera_id);
    images += image.name;
    images += '\0';
    Append(&images, static_cast<uint64_t>(image.point3d_ids.size()));
    for (uint64_t point_id : image.point3d_ids) {
      Append(&images, 0.0);
      Append(&images, 0.0);
      Append(&images, point_id);
    }
  }
  Append(&points, static_cast<uint64_t>(model.points.size()));
  for (const auto& [id, point] : model.points) {
    Append(&points, id);
    for (int k = 0; k < 3; ++k) Append(&points, point.xyz[k]);
    points.append(3, '\x80');
    Append(&points, point.error);
    Append(&points, static_cast<uint64_t>(point.image_ids.size()));
    for (uint32_t image_id : point.image_ids) {
      Append(&points, image_id);
      Append(&points, static_cast<uint32_t>(0));
    }
  }
  fs::create_directories(dir);
  WriteStringAtomically((fs::path(dir) / "cameras.bin").string(), cameras);
  WriteStringAtomically((fs::path(dir) / "images.bin").string(), images);
  WriteStringAtomically((fs::path(dir) / "points3D.bin").string(), points);
}

}  // namespace nerf
