// Adam (Kingma & Ba 2015) on flat parameter / gradient buffers, with PyTorch's bias correction, so
// that one optimiser serves every module. Defaults are nerf-pytorch's.
#ifndef NERF_OPTIM_ADAM_H_
#define NERF_OPTIM_ADAM_H_

#include <cstddef>
#include <cstdint>
#include <string>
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
  // Adam updates in blocks of kBlock entries; a block in the sparse range is skipped only when all
  // of its gradients are 0, and otherwise read and written whole.
  static constexpr size_t kBlock = 64;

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
  // moments would move them anyway. The others take l2 * value onto their gradient (the gradient
  // of l2 / 2 * value^2): tiny-cuda-nn's L2, which leaves the entries no sample reached as they are.
  // Throws std::invalid_argument for a range outside the parameters or l2 < 0.
  void set_sparse_range(size_t begin, size_t end, float l2 = 0.0f);

 private:
  AdamOptions options_;
  FloatBuffer m_, v_;
  int64_t step_ = 0;
  size_t sparse_begin_ = 0, sparse_end_ = 0;
  float sparse_l2_ = 0;
};

// Checkpoints hold each optimised block (a model's field, its camera corrections) under a prefix:
// PREFIX.params, PREFIX.adam_m and PREFIX.adam_v (tensors of the n values) and PREFIX.adam_step
// (Adam's step count). LoadOptimisedBlock throws InputError naming the key that is missing or of
// another size than n.
void SaveOptimisedBlock(const std::string& prefix, const float* params, size_t n, const Adam& adam,
                        Checkpoint* checkpoint);
void LoadOptimisedBlock(const Checkpoint& checkpoint, const std::string& prefix, size_t n, float* params, Adam* adam);
// Version 1 and 2 files (nerf/core/checkpoint.h) hold every block's values in one list, and each
// moment in one list the same way: the n values at `offset` of each go to the block; returns the
// offset after them. The step count is the caller's to set.
size_t ReadLegacyOptimisedBlock(const Checkpoint& checkpoint, size_t offset, size_t n, float* params, Adam* adam);

}  // namespace nerf

#endif  // NERF_OPTIM_ADAM_H_
