// Real spherical harmonics of a unit direction up to degree 4 (16 values), the view-direction encoding
// of the fast field (as in Mueller et al. 2022). Constants are the standard real SH normalisations.
#ifndef NERF_ENCODINGS_SPHERICAL_HARMONICS_H_
#define NERF_ENCODINGS_SPHERICAL_HARMONICS_H_

namespace nerf {

struct SphericalHarmonics4 {
  static constexpr int kOutputs = 16;
  template <typename T>
  void operator()(const T* d, T* out) const {
    const T &x = d[0], &y = d[1], &z = d[2];
    const T x2 = x * x, y2 = y * y, z2 = z * z;
    out[0] = T(0.28209479177387814);
    out[1] = T(-0.48860251190291987) * y;
    out[2] = T(0.48860251190291987) * z;
    out[3] = T(-0.48860251190291987) * x;
    out[4] = T(1.0925484305920792) * x * y;
    out[5] = T(-1.0925484305920792) * y * z;
    out[6] = T(0.94617469575755997) * z2 - T(0.31539156525251999);
    out[7] = T(-1.0925484305920792) * x * z;
    out[8] = T(0.54627421529603959) * (x2 - y2);
    out[9] = T(0.59004358992664352) * y * (T(-3) * x2 + y2);
    out[10] = T(2.8906114426405538) * x * y * z;
    out[11] = T(0.45704579946446572) * y * (T(1) - T(5) * z2);
    out[12] = T(0.3731763325901154) * z * (T(5) * z2 - T(3));
    out[13] = T(0.45704579946446572) * x * (T(1) - T(5) * z2);
    out[14] = T(1.4453057213202769) * z * (x2 - y2);
    out[15] = T(0.59004358992664352) * x * (-x2 + T(3) * y2);
  }
};

}  // namespace nerf

#endif  // NERF_ENCODINGS_SPHERICAL_HARMONICS_H_
