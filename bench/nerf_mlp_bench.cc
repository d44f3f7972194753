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
#include "nerf/nerf_mlp.h"
#include "nerf/trainer.h"

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

}  // namespace

int main(int argc, char** argv) {
  const std::string lego = argc > 1 ? argv[1] : "../shared/data/lego";
  const int steps = argc > 2 ? std::stoi(argv[2]) : 3;
  const int threads = omp_get_max_threads();
  const int columns = 32 * 192;  // one work item: 32 rays x 192 fine samples

  // 1. GEMM on the trunk's shape (256 x 256) x (256 x columns), forward and the two backward GEMMs.
  double gemm_flops = 0, gemm_seconds = 0;
  {
    std::vector<Eigen::MatrixXf> w(threads, Eigen::MatrixXf::Random(256, 256)), x(threads, Eigen::MatrixXf::Random(256, columns)),
        y(threads, Eigen::MatrixXf(256, columns)), gw(threads, Eigen::MatrixXf::Zero(256, 256));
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
    gemm_seconds = Now() - start;
    gemm_flops = 3.0 * 2.0 * 256 * 256 * columns * reps * threads;
  }
  const double gemm_gflops = gemm_flops / gemm_seconds / 1e9;
  std::printf("Eigen GEMM (256x256 x 256x%d, fwd + 2 bwd, %d threads): %.1f GFLOP/s\n", columns, threads, gemm_gflops);

  // 2. NeRF MLP forward + backward on the paper network, one batch of `columns` samples per thread.
  const nerf::NerfMlpLayout layout{nerf::NerfMlpConfig()};
  std::vector<float> params(layout.n_params());
  nerf::InitializeNerfMlp(layout, 1, params.data());
  double mlp_seconds = 0;
  const int reps = 5;
  {
    std::vector<std::vector<float>> grads(threads, std::vector<float>(layout.n_params(), 0.0f));
    double start = 0;
#pragma omp parallel
    {
      const int t = omp_get_thread_num();
      nerf::NerfMlp<float> mlp(layout);
      nerf::NerfMlp<float>::Context ctx;
      const Eigen::MatrixXf pts = Eigen::MatrixXf::Random(63, columns), views = Eigen::MatrixXf::Random(27, columns);
      Eigen::MatrixXf raw, d_raw = Eigen::MatrixXf::Random(4, columns);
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
    mlp_seconds = Now() - start;
  }
  const double mlp_flops = 3.0 * layout.flops_per_sample() * columns * reps * threads;
  const double mlp_gflops = mlp_flops / mlp_seconds / 1e9;
  std::printf("NeRF MLP (paper network, fwd + bwd, %d x %d samples): %.1f GFLOP/s = %.0f%% of GEMM\n", threads, columns,
              mlp_gflops, 100.0 * mlp_gflops / gemm_gflops);

  // 3. Training steps on lego 400x400, paper configuration.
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
  const double per_step = (Now() - start) / steps;
  const double samples = 1024.0 * (64 + 192);
  const double step_flops = 3.0 * layout.flops_per_sample() * samples;
  std::printf("training step (1024 rays, 64 + 128 samples, lego 400x400): %.2f s/step, %.0f samples/s; "
              "MLP FLOPs / step time = %.1f GFLOP/s = %.0f%% of GEMM (all other work included)\n",
              per_step, samples / per_step, step_flops / per_step / 1e9, 100.0 * step_flops / per_step / 1e9 / gemm_gflops);
  return 0;
}
