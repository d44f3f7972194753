// COLMAP's camera models (src/base/camera_models.h of COLMAP 3.8) as functions of normalised image
// coordinates: a ray's ideal pinhole coordinates (u, v) = (x / z, y / z) in COLMAP's camera axes (x
// right, y down, z forward) map to the distorted coordinates the photo records, and then to pixels
// by px = fx u_d + cx, py = fy v_d + cy, with (0, 0) the top-left corner of the top-left pixel (its
// centre is (0.5, 0.5)).
//
// Templated on the scalar so that Jets can differentiate the models.
#ifndef SFM_LENS_DISTORTION_H_
#define SFM_LENS_DISTORTION_H_

#include <cmath>
#include <string>
#include <vector>

namespace nerf {

enum class LensModel {
  kPinhole,        // SIMPLE_PINHOLE, PINHOLE
  kRadial,         // SIMPLE_RADIAL (k1), RADIAL (k1, k2)
  kOpenCv,         // OPENCV (k1, k2, p1, p2)
  kFullOpenCv,     // FULL_OPENCV (k1, k2, p1, p2, k3, k4, k5, k6: rational radial)
  kOpenCvFisheye,  // OPENCV_FISHEYE (k1..k4), SIMPLE_RADIAL_FISHEYE (k1), RADIAL_FISHEYE (k1, k2)
};

// Intrinsics of one COLMAP camera in a model-independent form.
struct LensCamera {
  LensModel model = LensModel::kPinhole;
  std::string model_name;  // COLMAP's name, for messages
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  // k1, k2, p1, p2, k3, k4, k5, k6 (zeros where a model has fewer; fisheye: k1..k4 in slots 0, 1, 4, 5).
  double k[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  bool IsPinhole() const;
};

// From COLMAP's model name and parameter vector. Throws InputError naming the model for the models
// this pipeline cannot undistort (FOV, THIN_PRISM_FISHEYE) or a wrong parameter count.
LensCamera LensCameraFromColmap(const std::string& model_name, int width, int height,
                                const std::vector<double>& params);

// (u, v) -> (u_d, v_d) as COLMAP's ImageToWorld inverse (WorldToImage without the focal and centre).
template <typename T>
void DistortNormalized(const LensCamera& camera, const T& u, const T& v, T* ud, T* vd) {
  using std::atan;
  using std::sqrt;
  const double* k = camera.k;
  const T u2 = u * u, v2 = v * v, uv = u * v, r2 = u2 + v2;
  switch (camera.model) {
    case LensModel::kPinhole:
      *ud = u;
      *vd = v;
      return;
    case LensModel::kRadial: {
      const T radial = T(k[0]) * r2 + T(k[1]) * r2 * r2;
      *ud = u + u * radial;
      *vd = v + v * radial;
      return;
    }
    case LensModel::kOpenCv:
    case LensModel::kFullOpenCv: {
      T radial;
      if (camera.model == LensModel::kOpenCv) {
        radial = T(1) + T(k[0]) * r2 + T(k[1]) * r2 * r2;
      } else {
        const T r4 = r2 * r2, r6 = r4 * r2;
        radial = (T(1) + T(k[0]) * r2 + T(k[1]) * r4 + T(k[4]) * r6) /
                 (T(1) + T(k[5]) * r2 + T(k[6]) * r4 + T(k[7]) * r6);
      }
      *ud = u * radial + T(2 * k[2]) * uv + T(k[3]) * (r2 + T(2) * u2);
      *vd = v * radial + T(2 * k[3]) * uv + T(k[2]) * (r2 + T(2) * v2);
      return;
    }
    case LensModel::kOpenCvFisheye: {
      if (!(r2 > T(1e-16))) {
        *ud = u;
        *vd = v;
        return;
      }
      const T r = sqrt(r2);
      const T theta = atan(r), theta2 = theta * theta, theta4 = theta2 * theta2;
      const T thetad = theta * (T(1) + T(k[0]) * theta2 + T(k[1]) * theta4 + T(k[4]) * theta4 * theta2 +
                                T(k[5]) * theta4 * theta4);
      *ud = u * thetad / r;
      *vd = v * thetad / r;
      return;
    }
  }
}

// The pixel (COLMAP's convention) where the pinhole direction (u, v) lands in the photo.
template <typename T>
void ProjectNormalized(const LensCamera& camera, const T& u, const T& v, T* px, T* py) {
  T ud, vd;
  DistortNormalized(camera, u, v, &ud, &vd);
  *px = T(camera.fx) * ud + T(camera.cx);
  *py = T(camera.fy) * vd + T(camera.cy);
}

}  // namespace nerf

#endif  // SFM_LENS_DISTORTION_H_
