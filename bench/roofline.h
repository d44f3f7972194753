// The machine's limits for each kind of work a training step or a render does, measured by short
// probes in the same process as the figures they bound (the VM's speed drifts by 10-25 %), and a
// table that puts each stage's achieved rate beside its limit:
//   dense layers        GFLOP/s        Eigen fp32 GEMM on the layers' own shapes (and a 1024^3 GEMM),
//                                      or the AMX tiles' bf16 peak where the MLPs run there
//   hash-table gathers  lookups/s      random 2-float reads from a table of the grid's size
//   hash-table scatters updates/s      random 2-float read-modify-writes, each thread its own half
//   streaming passes    GB/s           a copy between two buffers of the given size
// All probes run on every OpenMP thread, as the stages do.
#ifndef BENCH_ROOFLINE_H_
#define BENCH_ROOFLINE_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace nerf {

// GFLOP/s of Eigen fp32 products W (out x in) * X (in x batch) over the given layers, in turn.
double GemmProbeGflops(const std::vector<std::pair<int, int>>& layers_in_out, int batch);
// GFLOP/s of bf16 products on the AMX tiles over all threads: TDPBF16PS into four accumulator
// tiles from operands already in tiles (the tiles' own peak, without loads or stores); 0 where the
// dense kernels do not run on AMX (nerf/networks/dense_kernels.h).
double AmxTilePeakGflops();
// The limit of an MLP's products with the given precision: for bf16 on AMX the tile peak, else
// Eigen's fp32 GEMM on the layers' shapes; `name` says which.
struct DenseLimit {
  double gflops = 0;
  std::string name;
};
DenseLimit DenseProductLimit(const std::vector<std::pair<int, int>>& layers_in_out, bool bf16);
// Random reads of 2 floats from a table of `bytes`, per second.
double GatherProbeRate(size_t bytes);
// Random read-modify-writes of 2 floats into a table of `bytes`, per second.
double ScatterProbeRate(size_t bytes);
// Bytes read plus written per second copying a buffer of `bytes`.
double StreamProbeBytesPerSecond(size_t bytes);

// (in, out) of each layer of an MLP with these widths (input, hidden..., output).
std::vector<std::pair<int, int>> LayerShapes(const std::vector<int>& widths);
// Floating-point operations of one forward pass through dense layers (2 per multiply-add).
double DenseForwardFlops(const std::vector<std::pair<int, int>>& layers_in_out);

struct RooflineRow {
  std::string stage;
  double seconds = 0;       // the stage's time
  std::string work;         // what was counted, e.g. "12.3 G FLOP"
  double achieved = 0;      // work / seconds, in `unit`
  double limit = 0;         // the probe's rate for that kind of work (0: no probe)
  std::string unit;         // e.g. "GFLOP/s"
  std::string limit_name;   // e.g. "GEMM, same shapes"
  // A stage doing several kinds of work: the seconds it would take with each kind at its probe's
  // rate, summed (then achieved / limit are not shown; "of limit" is bound / seconds).
  double bound_seconds = 0;
};

// A Markdown table: stage, time, work, achieved, limit, fraction of the limit.
std::string RooflineTable(const std::vector<RooflineRow>& rows);

}  // namespace nerf

#endif  // BENCH_ROOFLINE_H_
