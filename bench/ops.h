// tddm bench ops: achieved GFLOP/s of the engine's GEMM-bound ops (linear, attention; forward and
// backward) at the model's shapes, next to the build's plain GEMM of the same size measured in the same run.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bench/timing.h"

namespace tddm::bench {

struct LinearShape {
  int64_t M, K, N;  // x [M, K], W [N, K]
};
struct AttentionShape {
  int64_t B, T, H, D;  // q, k, v [B, T, D], H heads of D / H
};

struct OpsBenchPlan {
  std::vector<LinearShape> linear;
  std::vector<AttentionShape> attention;
  std::vector<int> threads{1, 2};
  TimingOptions timing;
  bool torch = false;  // also PyTorch at the same shapes (tests/reference/bench_ops_ref.py)
};

// The small model's shapes: token-wise linears of the decoder (2240 = 8 x 20 anchors x 14 tokens),
// the encoder's per-sample linear, the MLP's 4x expansion, and one attention block.
OpsBenchPlan model_shapes();

// Forward FLOPs (a multiply-add counts 2); a backward pass is twice its forward.
double linear_flops(const LinearShape& s);
double attention_flops(const AttentionShape& s);  // QK^T and PV

struct OpRow {
  std::string op, shape, pass;  // "linear" | "attention", "2240x192x192", "fwd" | "bwd"
  int threads;
  double flops;        // of this pass
  double ms;           // median per call
  double gflops;       // flops / time
  double gemm_gflops;  // the yardstick: plain GEMMs of the same size (the build's backend; attention: Eigen)
  std::string impl = "tddm";  // or "torch VERSION"
};

// Rows in the order threads x (linear shapes, attention shapes) x (fwd, bwd), then PyTorch's in the
// same order when asked for; restores the thread count.
std::vector<OpRow> run_ops_bench(const OpsBenchPlan& plan);

}  // namespace tddm::bench
