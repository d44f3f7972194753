// Adam (Kingma & Ba 2015) on flat parameter / gradient buffers, with PyTorch's bias correction, so
// that one optimiser serves every module. Defaults are nerf-pytorch's.
#ifndef NERF_OPTIM_ADAM_H_
#define NERF_OPTIM_ADAM_H_

#include <cstddef>
#include <cstdint>
#include <vector>

#include "nerf/core/checkpoint.h"
#include "util/huge_page_allocator.h"

namespace nerf {

struct AdamOptions {
  double beta1 = 0.9;
  double beta2 = 0.999;
  double epsilon = 1e-8;
  void Check() const;  // throws std::invalid_argument
};

// lr * 0.1^(step / (decay_ksteps * 1000)): nerf-pytorch's exponential decay (lrate_decay = 250).
double DecayedLearningRate(double base_lr, double decay_ksteps, int64_t step);

class Adam {
 public:
  Adam(size_t n_params, const AdamOptions& options = AdamOptions());

  // One update: params -= lr * m_hat / (sqrt(v_hat) + eps).
  void Step(double learning_rate, const float* grads, float* params);

  int64_t step() const { return step_; }
  FloatBuffer& first_moment() { return m_; }
  FloatBuffer& second_moment() { return v_; }
  const FloatBuffer& first_moment() const { return m_; }
  const FloatBuffer& second_moment() const { return v_; }
  void set_step(int64_t step) { step_ = step; }
  // Back to the state of a new optimiser: zero moments, step 0.
  void Reset();
  // Entries in [begin, end) whose gradient is exactly 0 are left alone (value and moments), as
  // tiny-cuda-nn does for hash tables: most entries see no sample in a step, and decaying their
  // moments would move them anyway.
  void set_sparse_range(size_t begin, size_t end) {
    sparse_begin_ = begin;
    sparse_end_ = end;
  }
  // L2 regularisation, tiny-cuda-nn's way: an entry of [begin, end) that Step updates takes
  // coefficient * value onto its gradient (the gradient of coefficient / 2 * value^2), after the
  // sparse range's test, so entries that no sample reached stay as they are. Ranges must not overlap.
  struct L2Range {
    size_t begin, end;
    float coefficient;
  };
  void set_l2_ranges(std::vector<L2Range> ranges);

 private:
  AdamOptions options_;
  FloatBuffer m_, v_;
  int64_t step_ = 0;
  size_t sparse_begin_ = 0, sparse_end_ = 0;
  static constexpr size_t kBlock = 64;  // Step's unit of SIMD work
  std::vector<L2Range> l2_ranges_;      // sorted by begin
  // Per block of kBlock entries: the coefficient of the range that holds the whole block, 0 outside
  // every range, NaN for a block that crosses a range's edge (updated entry by entry).
  std::vector<float> block_l2_;
  float EntryL2(size_t i) const;
};

// Checkpoints hold each optimised block (a model's field, its camera corrections) as its n
// parameters and Adam's two moments, appended in order. AppendOptimisedBlock writes one;
// ReadOptimisedBlock reads the n values at `offset` of each and returns the offset after them.
void AppendOptimisedBlock(const float* params, size_t n, const Adam& adam, Checkpoint* checkpoint);
size_t ReadOptimisedBlock(const Checkpoint& checkpoint, size_t offset, size_t n, float* params, Adam* adam);

}  // namespace nerf

#endif  // NERF_OPTIM_ADAM_H_
