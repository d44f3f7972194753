// Positional encoding (Mildenhall et al. 2020, eq. 4) as nerf-pytorch's Embedder builds it:
//   gamma(x) = [x, sin(f_0 x), cos(f_0 x), ..., sin(f_{L-1} x), cos(f_{L-1} x)]
// with x a 3-vector, each term a 3-vector, and frequencies f_k = 2^k (log sampling) or
// linspace(2^0, 2^(L-1), L) (linear). L = 10 gives 63 outputs for positions, L = 4 gives 27 for
// view directions.
#ifndef NERF_ENCODINGS_POSITIONAL_ENCODING_H_
#define NERF_ENCODINGS_POSITIONAL_ENCODING_H_

#include <cmath>
#include <vector>

namespace nerf {

struct PositionalEncodingConfig {
  int num_frequencies = 10;  // L
  bool log_sampling = true;  // 2^k bands (true) or linearly spaced bands (false)
  bool include_input = true;
  int input_dims = 3;
};

class PositionalEncoding {
 public:
  explicit PositionalEncoding(const PositionalEncodingConfig& config);

  int output_dims() const { return output_dims_; }
  const std::vector<double>& frequencies() const { return frequencies_; }

  // out[output_dims()] = gamma(x[input_dims]).
  template <typename T>
  void operator()(const T* x, T* out) const {
    using std::cos;
    using std::sin;
    const int d = config_.input_dims;
    int k = 0;
    if (config_.include_input) {
      for (int i = 0; i < d; ++i) out[k++] = x[i];
    }
    for (double f : frequencies_) {
      for (int i = 0; i < d; ++i) out[k++] = sin(T(f) * x[i]);
      for (int i = 0; i < d; ++i) out[k++] = cos(T(f) * x[i]);
    }
  }

 private:
  PositionalEncodingConfig config_;
  std::vector<double> frequencies_;
  int output_dims_;
};

inline PositionalEncoding::PositionalEncoding(const PositionalEncodingConfig& config)
    : config_(config) {
  const int L = config.num_frequencies;
  for (int k = 0; k < L; ++k) {
    const double t = L > 1 ? static_cast<double>(k) / (L - 1) : 0.0;
    const double max_log2 = L - 1;
    frequencies_.push_back(config.log_sampling ? std::exp2(t * max_log2)
                                               : 1.0 + t * (std::exp2(max_log2) - 1.0));
  }
  output_dims_ = (config.include_input ? config.input_dims : 0) + 2 * L * config.input_dims;
}

}  // namespace nerf

#endif  // NERF_ENCODINGS_POSITIONAL_ENCODING_H_
