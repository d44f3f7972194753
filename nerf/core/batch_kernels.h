// Float batches of the scalar kernels (kernels.h) for rendering, where they run on every sample of
// a frame and glibc's scalar exp took much of compositing's time. They use Eigen's vectorised expm1
// and logistic: the same functions as the templated functors to within a few float epsilons
// (batch_kernels_test.cc holds them to it), not a second derivation of them. They have no Jet form;
// every derivative still comes from the functors.
//
// Every value goes through the same packet code, the tail of a batch padded into a whole packet
// (Eigen's own array loops would take the unaligned head and the tail scalar, whose results differ
// in the last bits), so a sample's value does not depend on where it sits in its batch: a window
// of an image renders the full image's pixels bit for bit.
#ifndef NERF_CORE_BATCH_KERNELS_H_
#define NERF_CORE_BATCH_KERNELS_H_

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>

namespace nerf {

namespace batch_kernels_internal {

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kPacketSize = Eigen::internal::packet_traits<float>::size;

// y[i] = op(x[i]) for i < n, packet by packet; in place is allowed.
template <typename Op>
void ApplyByPackets(const float* x, size_t n, float* y, Op op) {
  size_t i = 0;
  for (; i + kPacketSize <= n; i += kPacketSize) {
    Eigen::internal::pstoreu(y + i, op(Eigen::internal::ploadu<Packet>(x + i)));
  }
  if (i == n) return;
  float tail[kPacketSize] = {};
  std::copy(x + i, x + n, tail);
  Eigen::internal::pstoreu(tail, op(Eigen::internal::ploadu<Packet>(tail)));
  std::copy(tail, tail + (n - i), y + i);
}

}  // namespace batch_kernels_internal

// alpha_i = AlphaFromDensity{delta_i}(density_i) = 1 - exp(-max(density_i, 0) delta_i), i < n.
// density_i is density[i * density_stride] (the 4th value of a raw sample: stride 4); alpha may not
// alias density or delta.
inline void AlphasFromDensities(const float* density, size_t density_stride, const float* delta, size_t n,
                                float* alpha) {
  using batch_kernels_internal::Packet;
  for (size_t i = 0; i < n; ++i) alpha[i] = -std::max(density[i * density_stride], 0.0f) * delta[i];
  batch_kernels_internal::ApplyByPackets(
      alpha, n, alpha, [](const Packet& x) { return Eigen::internal::pnegate(Eigen::internal::pexpm1(x)); });
}

// y_i = Sigmoid()(x_i), i < n; in place is allowed.
inline void Sigmoids(const float* x, size_t n, float* y) {
  using batch_kernels_internal::Packet;
  batch_kernels_internal::ApplyByPackets(
      x, n, y, [](const Packet& v) { return Eigen::internal::scalar_logistic_op<float>().packetOp(v); });
}

}  // namespace nerf

#endif  // NERF_CORE_BATCH_KERNELS_H_
