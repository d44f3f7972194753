#include "nerf/dense_kernels.h"

#include <Eigen/Core>
#include <algorithm>
#include <vector>

#ifdef __AVX512F__
#include <immintrin.h>
#endif

namespace nerf {
namespace {

using MatrixMap = Eigen::Map<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>>;
using ConstMatrixMap = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>>;

#ifdef __AVX512F__

// Samples (or weight-gradient columns) per register tile for Q 16-row tiles: as many as keep
// S * Q accumulators and Q weight vectors within the 32 zmm registers (S = 5 for Q = 4 measured
// fastest).
constexpr int TileWidth(int q) { return q == 1 ? 16 : q == 2 ? 10 : q == 3 ? 7 : 5; }

// One panel of at most 64 rows: A_panel is k x (16 Q) column-major, zero-padded; rows = the
// panel's real row count (the last tile is stored under a mask).
template <int Q, int S>
inline void ApplyTile(const float* A_panel, const float* bias_panel, int rows, int k, const float* x,
                      size_t s0, DenseEpilogue epilogue, const float* post, int m, int row0, float* y) {
  __m512 acc[S][Q];
  for (int j = 0; j < S; ++j) {
    for (int q = 0; q < Q; ++q)
      acc[j][q] = bias_panel ? _mm512_loadu_ps(bias_panel + 16 * q) : _mm512_setzero_ps();
  }
  for (int i = 0; i < k; ++i) {
    __m512 w[Q];
    for (int q = 0; q < Q; ++q) w[q] = _mm512_loadu_ps(A_panel + static_cast<size_t>(i) * 16 * Q + 16 * q);
    for (int j = 0; j < S; ++j) {
      const __m512 v = _mm512_set1_ps(x[(s0 + j) * k + i]);
      for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_fmadd_ps(w[q], v, acc[j][q]);
    }
  }
  const __mmask16 last =
      static_cast<__mmask16>(rows - 16 * (Q - 1) >= 16 ? 0xFFFF : (1u << (rows - 16 * (Q - 1))) - 1);
  for (int j = 0; j < S; ++j) {
    float* out = y + (s0 + j) * m + row0;
    for (int q = 0; q < Q; ++q) {
      const __mmask16 mask = q + 1 < Q ? static_cast<__mmask16>(0xFFFF) : last;
      __m512 v = acc[j][q];
      if (epilogue == DenseEpilogue::kRelu) {
        v = _mm512_max_ps(v, _mm512_setzero_ps());
      } else if (epilogue == DenseEpilogue::kReluMask) {
        const __m512 p = _mm512_maskz_loadu_ps(mask, post + (s0 + j) * m + row0 + 16 * q);
        v = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(p, _mm512_setzero_ps(), _CMP_GT_OQ), v);
      }
      _mm512_mask_storeu_ps(out + 16 * q, mask, v);
    }
  }
}

template <int Q>
void ApplyPanel(const float* A_panel, const float* bias_panel, int rows, int k, const float* x, size_t n,
                DenseEpilogue epilogue, const float* post, int m, int row0, float* y) {
  constexpr int S = TileWidth(Q);
  size_t s = 0;
  for (; s + S <= n; s += S) ApplyTile<Q, S>(A_panel, bias_panel, rows, k, x, s, epilogue, post, m, row0, y);
  for (; s < n; ++s) ApplyTile<Q, 1>(A_panel, bias_panel, rows, k, x, s, epilogue, post, m, row0, y);
}

template <int Q, int C>
inline void ParamGradTile(const float* d_y, int out, int rows, int row0, const float* x, int in, int c0,
                          size_t n, float* grad_W) {
  __m512 acc[C][Q];
  for (int j = 0; j < C; ++j) {
    for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_setzero_ps();
  }
  const __mmask16 last =
      static_cast<__mmask16>(rows - 16 * (Q - 1) >= 16 ? 0xFFFF : (1u << (rows - 16 * (Q - 1))) - 1);
  for (size_t s = 0; s < n; ++s) {
    __m512 g[Q];
    for (int q = 0; q < Q; ++q) {
      const __mmask16 mask = q + 1 < Q ? static_cast<__mmask16>(0xFFFF) : last;
      g[q] = _mm512_maskz_loadu_ps(mask, d_y + s * out + row0 + 16 * q);
    }
    for (int j = 0; j < C; ++j) {
      const __m512 v = _mm512_set1_ps(x[s * in + c0 + j]);
      for (int q = 0; q < Q; ++q) acc[j][q] = _mm512_fmadd_ps(g[q], v, acc[j][q]);
    }
  }
  for (int j = 0; j < C; ++j) {
    float* column = grad_W + static_cast<size_t>(c0 + j) * out + row0;
    for (int q = 0; q < Q; ++q) {
      const __mmask16 mask = q + 1 < Q ? static_cast<__mmask16>(0xFFFF) : last;
      const __m512 old = _mm512_maskz_loadu_ps(mask, column + 16 * q);
      _mm512_mask_storeu_ps(column + 16 * q, mask, _mm512_add_ps(old, acc[j][q]));
    }
  }
}

template <int Q>
void ParamGradPanel(const float* d_y, int out, int rows, int row0, const float* x, int in, size_t n,
                    float* grad_W) {
  constexpr int C = TileWidth(Q);
  int c = 0;
  for (; c + C <= in; c += C) ParamGradTile<Q, C>(d_y, out, rows, row0, x, in, c, n, grad_W);
  for (; c < in; ++c) ParamGradTile<Q, 1>(d_y, out, rows, row0, x, in, c, n, grad_W);
}

// Runs f.template operator()<Q>() for Q = ceil(rows / 16) in 1..4.
template <typename F>
void DispatchTiles(int rows, F&& f) {
  switch ((rows + 15) / 16) {
    case 1:
      f(std::integral_constant<int, 1>());
      break;
    case 2:
      f(std::integral_constant<int, 2>());
      break;
    case 3:
      f(std::integral_constant<int, 3>());
      break;
    default:
      f(std::integral_constant<int, 4>());
      break;
  }
}

#endif  // __AVX512F__

}  // namespace

void DenseApply(const float* A, const float* bias, int m, int k, const float* x, size_t n,
                DenseEpilogue epilogue, const float* post, float* y) {
#ifdef __AVX512F__
  // Panels of 64 rows, each packed k x (16 Q) with zero padding (a few KiB, reused per thread).
  thread_local std::vector<float> packed, packed_bias;
  for (int row0 = 0; row0 < m; row0 += 64) {
    const int rows = std::min(64, m - row0);
    const int width = 16 * ((rows + 15) / 16);
    packed.assign(static_cast<size_t>(k) * width, 0.0f);
    for (int i = 0; i < k; ++i) {
      std::copy_n(A + static_cast<size_t>(i) * m + row0, rows,
                  packed.data() + static_cast<size_t>(i) * width);
    }
    if (bias) {
      packed_bias.assign(width, 0.0f);
      std::copy_n(bias + row0, rows, packed_bias.data());
    }
    DispatchTiles(rows, [&](auto q) {
      ApplyPanel<decltype(q)::value>(packed.data(), bias ? packed_bias.data() : nullptr, rows, k, x, n,
                                     epilogue, post, m, row0, y);
    });
  }
#else
  MatrixMap out(y, m, n);
  out.noalias() = ConstMatrixMap(A, m, k) * ConstMatrixMap(x, k, n);
  if (bias) out.colwise() += Eigen::Map<const Eigen::VectorXf>(bias, m);
  if (epilogue == DenseEpilogue::kRelu) out = out.cwiseMax(0.0f);
  if (epilogue == DenseEpilogue::kReluMask) {
    out = (ConstMatrixMap(post, m, n).array() > 0.0f).select(out, 0.0f);
  }
#endif
}

void DenseInputGrad(const float* W, int out, int in, const float* d_y, size_t n, const float* post,
                    float* d_x) {
  thread_local std::vector<float> transposed;
  transposed.resize(static_cast<size_t>(in) * out);
  MatrixMap(transposed.data(), in, out) = ConstMatrixMap(W, out, in).transpose();
  DenseApply(transposed.data(), nullptr, in, out, d_y, n,
             post ? DenseEpilogue::kReluMask : DenseEpilogue::kNone, post, d_x);
}

void DenseAccumulateParamGrad(const float* d_y, int out, const float* x, int in, size_t n, float* grad_W,
                              float* grad_b) {
#ifdef __AVX512F__
  for (int row0 = 0; row0 < out; row0 += 64) {
    const int rows = std::min(64, out - row0);
    DispatchTiles(
        rows, [&](auto q) { ParamGradPanel<decltype(q)::value>(d_y, out, rows, row0, x, in, n, grad_W); });
  }
#else
  MatrixMap(grad_W, out, in).noalias() += ConstMatrixMap(d_y, out, n) * ConstMatrixMap(x, in, n).transpose();
#endif
  Eigen::Map<Eigen::VectorXf>(grad_b, out) += ConstMatrixMap(d_y, out, n).rowwise().sum();
}

}  // namespace nerf
