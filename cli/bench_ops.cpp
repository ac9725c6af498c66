// tddm bench ops: achieved GFLOP/s of the engine's GEMM-bound ops at the model's shapes, next to a
// plain Eigen GEMM of the same size measured in the same run, with 1 and 2 threads.
#include <algorithm>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "autograd/kernels.h"
#include "autograd/ops.h"
#include "cli/bench_util.h"
#include "util/rng.h"
#include "util/threads.h"

namespace tddm::cli {

namespace {

using ag::Buffer;
using ag::Shape;
using ag::Tape;
using ag::Var;

Buffer<float> random(Shape s, Rng& rng) {
  Buffer<float> b(s);
  for (auto& v : b.values()) v = float(rng.uniform(-1, 1));
  return b;
}

struct Row {
  std::string op, shape, pass;
  int threads;
  double ms, gflops, gemm_gflops;
};

// Plain Eigen C = A B^T with A [M, K], B [N, K]: the yardstick.
double gemm_seconds(int64_t M, int64_t K, int64_t N) {
  Rng rng(1);
  Buffer<float> A = random({M, K}, rng), B = random({N, K}, rng), C({M, N});
  return median_seconds([&] {
    ag::MatMap<float>(C.data(), M, N).noalias() =
        ag::ConstMatMap<float>(A.data(), M, K) * ag::ConstMatMap<float>(B.data(), N, K).transpose();
  });
}

void bench_linear(int64_t M, int64_t K, int64_t N, int threads, std::vector<Row>& rows) {
  Rng rng(2);
  Buffer<float> x = random({M, K}, rng), W = random({N, K}, rng), b = random({N}, rng);
  Buffer<float> gW({N, K}), gb({N});
  const std::string shape = cat(M, "x", K, "x", N);
  const double flops = 2.0 * M * K * N;
  const double gemm = flops / gemm_seconds(M, K, N) * 1e-9;
  Tape<float> tape;
  const double fwd = median_seconds([&] {
    tape.reset();
    ag::linear(tape.constant(x.view()), tape.param(W.view(), gW.view()), tape.param(b.view(), gb.view()));
  });
  // Backward alone: one graph, its backward timed repeatedly (gradients accumulate; no allocation).
  tape.reset();
  Var<float> xv = tape.leaf(x.view());
  Var<float> y = ag::linear(xv, tape.param(W.view(), gW.view()), tape.param(b.view(), gb.view()));
  Buffer<float> seed = random({M, N}, rng);
  const double bwd = median_seconds([&] { tape.backward(y, seed.view()); });
  rows.push_back({"linear", shape, "fwd", threads, fwd * 1e3, flops / fwd * 1e-9, gemm});
  rows.push_back({"linear", shape, "bwd", threads, bwd * 1e3, 2 * flops / bwd * 1e-9, gemm});
}

void bench_attention(int64_t B, int64_t T, int64_t H, int64_t D, int threads, std::vector<Row>& rows) {
  Rng rng(3);
  const int64_t dh = D / H;
  Buffer<float> q = random({B, T, D}, rng), k = random({B, T, D}, rng), v = random({B, T, D}, rng);
  Buffer<float> mask({B, T}, 1.0f);
  const std::string shape = cat(T, "tok x ", H, "h x ", B, "b");
  const double flops = 4.0 * B * H * T * T * dh;  // QK^T and PV
  // Yardstick: the same per-(batch, head) GEMMs, plain Eigen, parallel over (batch, head).
  Buffer<float> S({B * H, T, T}), O({B, T, D});
  const double gemm_s = median_seconds([&] {
    ag::parallel_for(B * H, T * T * dh, [&](int64_t bh) {
      const int64_t b = bh / H, h = bh % H;
      using HM = Eigen::Map<const Eigen::Matrix<float, -1, -1, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
      using HMo = Eigen::Map<Eigen::Matrix<float, -1, -1, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
      const Eigen::OuterStride<> st(D);
      ag::MatMap<float> Sm(S.data() + bh * T * T, T, T);
      Sm.noalias() = HM(q.data() + b * T * D + h * dh, T, dh, st) * HM(k.data() + b * T * D + h * dh, T, dh, st).transpose();
      HMo(O.data() + b * T * D + h * dh, T, dh, st).noalias() = Sm * HM(v.data() + b * T * D + h * dh, T, dh, st);
    });
  });
  const double gemm = flops / gemm_s * 1e-9;
  ag::AttentionOptions opt;
  opt.heads = int(H);
  Tape<float> tape;
  const double fwd = median_seconds([&] {
    tape.reset();
    ag::attention(tape.constant(q.view()), tape.constant(k.view()), tape.constant(v.view()), mask.view(), opt);
  });
  tape.reset();
  Var<float> out = ag::attention(tape.leaf(q.view()), tape.leaf(k.view()), tape.leaf(v.view()), mask.view(), opt);
  Buffer<float> seed = random({B, T, D}, rng);
  const double bwd = median_seconds([&] { tape.backward(out, seed.view()); });
  rows.push_back({"attention", shape, "fwd", threads, fwd * 1e3, flops / fwd * 1e-9, gemm});
  rows.push_back({"attention", shape, "bwd", threads, bwd * 1e3, 2 * flops / bwd * 1e-9, gemm});
}

}  // namespace

void run_ops_bench(bool json) {
  std::vector<Row> rows;
  const int restore = num_threads();
  for (int threads : {1, 2}) {
    set_num_threads(threads);
    bench_linear(2240, 192, 192, threads, rows);
    bench_linear(40, 192, 768, threads, rows);
    bench_linear(2240, 192, 768, threads, rows);
    bench_attention(8, 107, 6, 192, threads, rows);
  }
  set_num_threads(restore);
  if (json) {
    for (const Row& r : rows)
      std::printf("{\"op\": \"%s\", \"shape\": \"%s\", \"pass\": \"%s\", \"threads\": %d, \"ms\": %.4f, \"gflops\": %.2f, "
                  "\"gemm_gflops\": %.2f, \"ratio\": %.3f}\n",
                  r.op.c_str(), r.shape.c_str(), r.pass.c_str(), r.threads, r.ms, r.gflops, r.gemm_gflops,
                  r.gflops / r.gemm_gflops);
    return;
  }
  std::printf("%-10s %-20s %-4s %7s %10s %8s %11s %7s\n", "op", "shape", "pass", "threads", "ms", "GFLOP/s",
              "GEMM GF/s", "ratio");
  for (const Row& r : rows)
    std::printf("%-10s %-20s %-4s %7d %10.4f %8.1f %11.1f %7.2f\n", r.op.c_str(), r.shape.c_str(), r.pass.c_str(),
                r.threads, r.ms, r.gflops, r.gemm_gflops, r.gflops / r.gemm_gflops);
  std::printf("(linear MxKxN: x [M, K], W [N, K]; bwd counts both GEMMs, 2x the forward FLOPs; GEMM = plain Eigen\n"
              " A B^T of the forward's size; attention's yardstick is its own QK^T and PV GEMMs, plain Eigen.)\n");
}

}  // namespace tddm::cli
