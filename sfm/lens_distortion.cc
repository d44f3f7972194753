#include "sfm/lens_distortion.h"

#include "util/error.h"

namespace nerf {

bool LensCamera::IsPinhole() const {
  if (model == LensModel::kPinhole) return true;
  for (double c : k) {
    if (c != 0) return false;
  }
  return model != LensModel::kOpenCvFisheye;
}

LensCamera LensCameraFromColmap(const std::string& model_name, int width, int height,
                                const std::vector<double>& params) {
  LensCamera camera;
  camera.model_name = model_name;
  camera.width = width;
  camera.height = height;
  auto expect = [&](size_t n) {
    CheckInput(params.size() == n, "COLMAP camera", model_name, " needs ", n, " parameters, got ", params.size());
  };
  // Single-focal models: f, cx, cy, extra...; two-focal models: fx, fy, cx, cy, extra...
  auto single_focal = [&](size_t n) {
    expect(n);
    camera.fx = camera.fy = params[0];
    camera.cx = params[1];
    camera.cy = params[2];
  };
  auto two_focals = [&](size_t n) {
    expect(n);
    camera.fx = params[0];
    camera.fy = params[1];
    camera.cx = params[2];
    camera.cy = params[3];
  };
  if (model_name == "SIMPLE_PINHOLE") {
    single_focal(3);
  } else if (model_name == "PINHOLE") {
    two_focals(4);
  } else if (model_name == "SIMPLE_RADIAL") {
    single_focal(4);
    camera.model = LensModel::kRadial;
    camera.k[0] = params[3];
  } else if (model_name == "RADIAL") {
    single_focal(5);
    camera.model = LensModel::kRadial;
    camera.k[0] = params[3];
    camera.k[1] = params[4];
  } else if (model_name == "OPENCV" || model_name == "FULL_OPENCV") {
    const bool full = model_name == "FULL_OPENCV";
    two_focals(full ? 12 : 8);
    camera.model = full ? LensModel::kFullOpenCv : LensModel::kOpenCv;
    for (size_t i = 4; i < params.size(); ++i) camera.k[i - 4] = params[i];
  } else if (model_name == "OPENCV_FISHEYE") {
    two_focals(8);
    camera.model = LensModel::kOpenCvFisheye;
    camera.k[0] = params[4];
    camera.k[1] = params[5];
    camera.k[4] = params[6];
    camera.k[5] = params[7];
  } else if (model_name == "SIMPLE_RADIAL_FISHEYE" || model_name == "RADIAL_FISHEYE") {
    const bool two = model_name == "RADIAL_FISHEYE";
    single_focal(two ? 5 : 4);
    camera.model = LensModel::kOpenCvFisheye;
    camera.k[0] = params[3];
    if (two) camera.k[1] = params[4];
  } else {
    throw InputError(StrCat("COLMAP camera model ", model_name,
                            " cannot be undistorted here; use SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV or a "
                            "fisheye model of OpenCV's form"));
  }
  return camera;
}

}  // namespace nerf
