// The fast field's dense layers: nerf/networks/dense_kernels.h against Eigen's GEMM on the same shapes, one
// thread, in one run. Usage: dense_kernels_bench [n_samples]
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>

#include "nerf/networks/dense_kernels.h"

namespace {

using Matrix = Eigen::MatrixXf;

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

template <typename F>
double Best(F&& f) {
  double best = 1e30;
  for (int rep = 0; rep < 30; ++rep) {
    const double start = Now();
    f();
    best = std::min(best, Now() - start);
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::stoi(argv[1]) : 4096;
  std::printf("%d samples, one thread, GFLOP/s (best of 30)\n", n);
  std::printf("bf16: AVX512-BF16 kernels; amx: the same products on AMX tiles (%s here)\n",
              nerf::DenseBf16BackendName(nerf::ActiveDenseBf16Backend()));
  std::printf("%-8s %9s %9s %9s %9s %9s %9s %9s %9s %9s %9s %9s %9s\n", "layer", "fwd eigen", "fwd fp32",
              "fwd bf16", "fwd amx", "dx eigen", "dx fp32", "dx bf16", "dx amx", "dW eigen", "dW fp32", "dW bf16",
              "dW amx");
  if (!nerf::DenseHasBf16Instructions()) std::printf("(no AVX512-BF16 in this build: bf16 is emulated)\n");
  const nerf::DensePrecision bf16 = nerf::DensePrecision::kBf16;
  // in -> out: the density MLP's 32 -> 64 -> 16 and the colour MLP's 32 -> 64 -> 64 -> 3.
  const int shapes[][2] = {{32, 64}, {64, 16}, {64, 64}, {64, 3}};
  for (const auto& shape : shapes) {
    const int in = shape[0], out = shape[1];
    const Matrix W = Matrix::Random(out, in), x = Matrix::Random(in, n), d_y = Matrix::Random(out, n);
    const Eigen::VectorXf b = Eigen::VectorXf::Random(out);
    Matrix y(out, n), d_x(in, n), grad_W = Matrix::Zero(out, in);
    Eigen::VectorXf grad_b = Eigen::VectorXf::Zero(out);
    const double flops = 2.0 * in * out * n * 1e-9;
    const double fwd_eigen = Best([&] {
      y.noalias() = W * x;
      y.colwise() += b;
      y = y.cwiseMax(0.0f);
    });
    const double fwd_kernel = Best([&] {
      nerf::DenseApply(W.data(), b.data(), out, in, x.data(), n, nerf::DenseEpilogue::kRelu, nullptr,
                       y.data());
    });
    // The bf16 kernels with AMX off (first) and allowed: [0] and [1].
    double fwd_bf16[2], dx_bf16[2], dw_bf16[2];
    for (int amx = 0; amx < 2; ++amx) {
      nerf::AllowDenseAmx(amx == 1);
      fwd_bf16[amx] = Best([&] {
        nerf::DenseApply(W.data(), b.data(), out, in, x.data(), n, nerf::DenseEpilogue::kRelu, nullptr,
                         y.data(), bf16);
      });
      dx_bf16[amx] =
          Best([&] { nerf::DenseInputGrad(W.data(), out, in, d_y.data(), n, nullptr, d_x.data(), bf16); });
      dw_bf16[amx] = Best([&] {
        nerf::DenseAccumulateParamGrad(d_y.data(), out, x.data(), in, n, grad_W.data(), grad_b.data(), bf16);
      });
    }
    const double dx_eigen = Best([&] { d_x.noalias() = W.transpose() * d_y; });
    const double dx_kernel =
        Best([&] { nerf::DenseInputGrad(W.data(), out, in, d_y.data(), n, nullptr, d_x.data()); });
    const double dw_eigen = Best([&] {
      grad_W.noalias() += d_y * x.transpose();
      grad_b += d_y.rowwise().sum();
    });
    const double dw_kernel = Best([&] {
      nerf::DenseAccumulateParamGrad(d_y.data(), out, x.data(), in, n, grad_W.data(), grad_b.data());
    });
    std::printf("%3d->%-3d %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f\n", in, out,
                flops / fwd_eigen, flops / fwd_kernel, flops / fwd_bf16[0], flops / fwd_bf16[1], flops / dx_eigen,
                flops / dx_kernel, flops / dx_bf16[0], flops / dx_bf16[1], flops / dw_eigen, flops / dw_kernel,
                flops / dw_bf16[0], flops / dw_bf16[1]);
  }
  return 0;
}
