// The seed NeRF's cost on the paper configuration (issue: NeRF core benchmark):
//   1. Eigen fp32 GEMM GFLOP/s on the MLP's own shapes, both cores (one GEMM per core, as training
//      runs), measured in this run;
//   2. the NeRF MLP forward + backward on the same batches: achieved GFLOP/s and its ratio to (1);
//   3. full training steps on lego at 400x400 (1024 rays, 64 coarse + 128 fine samples): seconds per
//      step and samples per second.
// Usage: nerf_mlp_bench [LEGO_DIR] [STEPS]
#include <omp.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "datasets/blender_loader.h"
#include "nerf/models/seed/trainer.h"
#include "nerf/networks/nerf_mlp.h"

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

constexpr int kColumns = 32 * 192;  // one work item: 32 rays x 192 fine samples

// 1. GEMM on the trunk's shape (256 x 256) x (256 x columns), forward and the two backward GEMMs,
// one per thread. Returns GFLOP/s.
double GemmGflops(int threads) {
  std::vector<Eigen::MatrixXf> w(threads, Eigen::MatrixXf::Random(256, 256)),
      x(threads, Eigen::MatrixXf::Random(256, kColumns)), y(threads, Eigen::MatrixXf(256, kColumns)),
      gw(threads, Eigen::MatrixXf::Zero(256, 256));
  const int reps = 10;
  const double start = Now();
#pragma omp parallel
  {
    const int t = omp_get_thread_num();
    for (int r = 0; r < reps; ++r) {
      y[t].noalias() = w[t] * x[t];                // forward
      x[t].noalias() = w[t].transpose() * y[t];    // d input
      gw[t].noalias() += y[t] * x[t].transpose();  // d weight
    }
  }
  const double seconds = Now() - start;
  return 3.0 * 2.0 * 256 * 256 * kColumns * reps * threads / seconds / 1e9;
}

// 2. NeRF MLP forward + backward on the paper network, one batch of kColumns samples per thread.
// Returns GFLOP/s.
double MlpGflops(const nerf::NerfMlpLayout& layout, int threads) {
  std::vector<float> params(layout.n_params());
  nerf::InitializeNerfMlp(layout, 1, params.data());
  const int reps = 5;
  std::vector<std::vector<float>> grads(threads, std::vector<float>(layout.n_params(), 0.0f));
  double start = 0;
#pragma omp parallel
  {
    const int t = omp_get_thread_num();
    nerf::NerfMlp<float> mlp(layout);
    nerf::NerfMlp<float>::Context ctx;
    const Eigen::MatrixXf pts = Eigen::MatrixXf::Random(63, kColumns), views = Eigen::MatrixXf::Random(27, kColumns);
    Eigen::MatrixXf raw, d_raw = Eigen::MatrixXf::Random(4, kColumns);
    // Warm-up: the context's matrices are allocated by the first pass.
    mlp.Forward(params.data(), pts, views, &ctx, &raw);
    mlp.Backward(params.data(), &ctx, d_raw, grads[t].data());
#pragma omp barrier
#pragma omp single
    start = Now();
    for (int r = 0; r < reps; ++r) {
      mlp.Forward(params.data(), pts, views, &ctx, &raw);
      mlp.Backward(params.data(), &ctx, d_raw, grads[t].data());
    }
  }
  const double seconds = Now() - start;
  return 3.0 * layout.flops_per_sample() * kColumns * reps * threads / seconds / 1e9;
}

// 3. Seconds per training step on lego 400x400, paper configuration.
double TrainingStepSeconds(const std::string& lego, int steps) {
  nerf::BlenderOptions blender;
  blender.half_res = true;
  const nerf::PreparedScene scene = nerf::PrepareScene(nerf::LoadBlenderScene(lego, blender), {});
  nerf::NerfModelConfig model;
  model.n_samples = 64;
  model.n_importance = 128;
  model.white_background = true;
  nerf::TrainOptions options;
  options.batch_rays = 1024;
  nerf::NerfTrainer trainer(model, options, &scene);
  trainer.Step();  // warm-up (allocations)
  const double start = Now();
  for (int s = 0; s < steps; ++s) trainer.Step();
  return (Now() - start) / steps;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string lego = argc > 1 ? argv[1] : "../shared/data/lego";
  const int steps = argc > 2 ? std::stoi(argv[2]) : 3;
  const int threads = omp_get_max_threads();
  const double gemm_gflops = GemmGflops(threads);
  std::printf("Eigen GEMM (256x256 x 256x%d, fwd + 2 bwd, %d threads): %.1f GFLOP/s\n", kColumns, threads, gemm_gflops);
  const nerf::NerfMlpLayout layout{nerf::NerfMlpConfig()};
  const double mlp_gflops = MlpGflops(layout, threads);
  std::printf("NeRF MLP (paper network, fwd + bwd, %d x %d samples): %.1f GFLOP/s = %.0f%% of GEMM\n", threads, kColumns,
              mlp_gflops, 100.0 * mlp_gflops / gemm_gflops);
  const double per_step = TrainingStepSeconds(lego, steps);
  const double samples = 1024.0 * (64 + 192);
  const double step_flops = 3.0 * layout.flops_per_sample() * samples;
  std::printf("training step (1024 rays, 64 + 128 samples, lego 400x400): %.2f s/step, %.0f samples/s; "
              "MLP FLOPs / step time = %.1f GFLOP/s = %.0f%% of GEMM (all other work included)\n",
              per_step, samples / per_step, step_flops / per_step / 1e9, 100.0 * step_flops / per_step / 1e9 / gemm_gflops);
  return 0;
}
