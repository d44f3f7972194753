#include "nerf/optim/adam.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "util/error.h"

namespace nerf {

void AdamOptions::Check() const {
  if (!(beta1 >= 0 && beta1 < 1 && beta2 >= 0 && beta2 < 1 && epsilon > 0)) {
    throw std::invalid_argument("Adam needs 0 <= beta1, beta2 < 1 and epsilon > 0");
  }
}

double DecayedLearningRate(double base_lr, double decay_ksteps, int64_t step) {
  return base_lr * std::pow(0.1, static_cast<double>(step) / (decay_ksteps * 1000.0));
}

Adam::Adam(size_t n_params, const AdamOptions& options) : options_(options), m_(n_params, 0.0f), v_(n_params, 0.0f) {
  options.Check();
}

void Adam::Reset() {
  std::fill(m_.begin(), m_.end(), 0.0f);
  std::fill(v_.begin(), v_.end(), 0.0f);
  step_ = 0;
}

void Adam::set_sparse_range(size_t begin, size_t end, float l2) {
  if (begin > end || end > m_.size() || !(l2 >= 0)) {
    throw std::invalid_argument("Adam's sparse range must lie within its parameters, with l2 >= 0");
  }
  sparse_begin_ = begin;
  sparse_end_ = end;
  sparse_l2_ = l2;
}

namespace {

// Whether the n values are all +0 or -0, as integer arithmetic that the compiler vectorises: Eigen's
// (g == 0).all() compiles to one compare and branch per value, a fifth of Adam's time on lego.
bool AllZero(const float* values, size_t n) {
  uint32_t bits_set = 0;
  for (size_t i = 0; i < n; ++i) {
    uint32_t bits;
    std::memcpy(&bits, values + i, sizeof(bits));
    bits_set |= bits & 0x7FFFFFFFu;  // the sign bit left out: -0 == 0
  }
  return bits_set == 0;
}

}  // namespace

void Adam::Step(double learning_rate, const float* grads, float* params) {
  ++step_;
  // 1 - beta in double, then rounded once: 1.0f - 0.999f would be off by 1.3e-5 relative.
  const float b1 = options_.beta1, b2 = options_.beta2;
  const float one_minus_b1 = 1.0 - options_.beta1, one_minus_b2 = 1.0 - options_.beta2;
  const double correction1 = 1.0 - std::pow(options_.beta1, step_);
  const double correction2 = 1.0 - std::pow(options_.beta2, step_);
  const float step_size = learning_rate / correction1;
  const float inv_sqrt_correction2 = 1.0 / std::sqrt(correction2);
  const float eps = options_.epsilon;
  const size_t n = m_.size();
  // In blocks of kBlock entries, each updated with SIMD arithmetic and a blend that keeps the
  // entries to be left alone: a branch per entry would keep the loop scalar, and then Adam runs far
  // below the memory bandwidth it needs (bench/fast_profile's roofline). Sparse blocks whose
  // gradients are all 0 are skipped whole. Each thread takes runs of 2048 blocks (512 KiB of each
  // array): with runs of 64 blocks (16 KiB) the two threads' interleaved streams ran no faster
  // than one thread, at half the streaming rate (lego's 22 M entries; bench/fast_profile).
  using Block = Eigen::Array<float, kBlock, 1>;
  const size_t n_blocks = (n + kBlock - 1) / kBlock;
#pragma omp parallel for schedule(dynamic, 2048)
  for (size_t block = 0; block < n_blocks; ++block) {
    const size_t begin = block * kBlock, end = std::min(n, begin + kBlock);
    const bool sparse = begin < sparse_end_ && end > sparse_begin_;
    if (end - begin < kBlock || (sparse && (begin < sparse_begin_ || end > sparse_end_))) {
      for (size_t i = begin; i < end; ++i) {  // the last block, or one across a sparse range's edge
        float g = grads[i];
        if (i >= sparse_begin_ && i < sparse_end_) {
          if (g == 0.0f) continue;
          if (sparse_l2_ != 0.0f) g += sparse_l2_ * params[i];
        }
        m_[i] = b1 * m_[i] + one_minus_b1 * g;
        v_[i] = b2 * v_[i] + one_minus_b2 * g * g;
        params[i] -= step_size * m_[i] / (std::sqrt(v_[i]) * inv_sqrt_correction2 + eps);
      }
      continue;
    }
    if (sparse && AllZero(grads + begin, kBlock)) continue;
    const Eigen::Map<const Block> g_data(grads + begin);
    Eigen::Map<Block> m(m_.data() + begin), v(v_.data() + begin), p(params + begin);
    const float l2 = sparse ? sparse_l2_ : 0.0f;
    const Block g = l2 == 0.0f ? Block(g_data) : Block(g_data + l2 * p);
    const Block m_new = b1 * m + one_minus_b1 * g;
    const Block v_new = b2 * v + (one_minus_b2 * g) * g;
    const Block p_new = p - (step_size * m_new) / (v_new.sqrt() * inv_sqrt_correction2 + eps);
    if (sparse) {
      const auto keep = g_data == 0.0f;
      m = keep.select(m, m_new);
      v = keep.select(v, v_new);
      p = keep.select(p, p_new);
    } else {
      m = m_new;
      v = v_new;
      p = p_new;
    }
  }
}

void SaveOptimisedBlock(const std::string& prefix, const float* params, size_t n, const Adam& adam,
                        Checkpoint* checkpoint) {
  checkpoint->SetTensor(prefix + ".params", params, n);
  checkpoint->SetTensor(prefix + ".adam_m", adam.first_moment().data(), n);
  checkpoint->SetTensor(prefix + ".adam_v", adam.second_moment().data(), n);
  checkpoint->SetInteger(prefix + ".adam_step", adam.step());
}

void LoadOptimisedBlock(const Checkpoint& checkpoint, const std::string& prefix, size_t n, float* params, Adam* adam) {
  const std::vector<float>& p = checkpoint.Tensor(prefix + ".params", n);
  const std::vector<float>& m = checkpoint.Tensor(prefix + ".adam_m", n);
  const std::vector<float>& v = checkpoint.Tensor(prefix + ".adam_v", n);
  const int64_t step = checkpoint.Integer(prefix + ".adam_step");
  CheckInput(step >= 0, "checkpoint", prefix, ".adam_step is ", step);
  std::copy(p.begin(), p.end(), params);
  std::copy(m.begin(), m.end(), adam->first_moment().begin());
  std::copy(v.begin(), v.end(), adam->second_moment().begin());
  adam->set_step(step);
}

size_t ReadLegacyOptimisedBlock(const Checkpoint& checkpoint, size_t offset, size_t n, float* params, Adam* adam) {
  const std::vector<float>& p = checkpoint.Tensor(Checkpoint::LegacyKeys::kParams);
  const std::vector<float>& m = checkpoint.Tensor(Checkpoint::LegacyKeys::kAdamM, p.size());
  const std::vector<float>& v = checkpoint.Tensor(Checkpoint::LegacyKeys::kAdamV, p.size());
  CheckInput(offset + n <= p.size(), "checkpoint", "has ", p.size(), " parameters; the model configured here has more");
  std::copy(p.begin() + offset, p.begin() + offset + n, params);
  std::copy(m.begin() + offset, m.begin() + offset + n, adam->first_moment().begin());
  std::copy(v.begin() + offset, v.begin() + offset + n, adam->second_moment().begin());
  return offset + n;
}

}  // namespace nerf
