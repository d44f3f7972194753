// Distortion loss of mip-NeRF 360 (Barron et al. 2022, eq. 15), a regulariser on one ray's
// compositing weights: it is small when the weights sit in one short interval (a surface) and
// large when they are spread along the ray (fog, floaters).
//
//   L(w) = sum_{i,j} w_i w_j |s_i - s_j| + 1/3 sum_i w_i^2 delta_i
//
// s_i: the midpoint of sample i's interval in a normalised ray distance, ascending; delta_i: the
// interval's width in the same units. Because the samples are sorted, the double sum is
//   2 sum_i w_i (s_i W_i - S_i),  W_i = sum_{j<i} w_j,  S_i = sum_{j<i} w_j s_j,
// and its derivative is
//   d L / d w_k = 2 (s_k W_k - S_k) + 2 (S'_k - s_k W'_k) + 2/3 w_k delta_k,
// with W'_k, S'_k the same sums over j > k: both O(n). DistortionLoss is the templated definition
// (Jets differentiate it in the tests); DistortionLossWithGradient is the reverse pass training uses.
#ifndef NERF_RENDERING_DISTORTION_LOSS_H_
#define NERF_RENDERING_DISTORTION_LOSS_H_

namespace nerf {

template <typename T, typename S>
T DistortionLoss(const T* w, const S* s, const S* delta, int n) {
  T pairs = T(0), widths = T(0), weight_before = T(0), moment_before = T(0);
  for (int i = 0; i < n; ++i) {
    pairs += w[i] * (T(s[i]) * weight_before - moment_before);
    widths += w[i] * w[i] * T(delta[i]);
    weight_before += w[i];
    moment_before += w[i] * T(s[i]);
  }
  return T(2) * pairs + widths / T(3);
}

// Returns L(w) and writes d L / d w into d_w (n values).
template <typename T, typename S>
T DistortionLossWithGradient(const T* w, const S* s, const S* delta, int n, T* d_w) {
  T weight_after = T(0), moment_after = T(0);
  for (int i = n - 1; i >= 0; --i) {  // d_w = 2 (S'_k - s_k W'_k) first
    d_w[i] = T(2) * (moment_after - T(s[i]) * weight_after);
    weight_after += w[i];
    moment_after += w[i] * T(s[i]);
  }
  T pairs = T(0), widths = T(0), weight_before = T(0), moment_before = T(0);
  for (int i = 0; i < n; ++i) {
    const T before = T(s[i]) * weight_before - moment_before;
    pairs += w[i] * before;
    widths += w[i] * w[i] * T(delta[i]);
    d_w[i] += T(2) * before + T(2.0 / 3.0) * w[i] * T(delta[i]);
    weight_before += w[i];
    moment_before += w[i] * T(s[i]);
  }
  return T(2) * pairs + widths / T(3);
}

}  // namespace nerf

#endif  // NERF_RENDERING_DISTORTION_LOSS_H_
