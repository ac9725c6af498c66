#include "bench/ops.h"

#include <sstream>

#include "autograd/gemm.h"
#include "autograd/kernels.h"
#include "autograd/ops.h"
#include "bench/peak.h"
#include "bench/reference.h"
#include "util/error.h"
#include "util/rng.h"

namespace tddm::bench {

namespace {

using ag::Buffer;
using ag::Shape;
using ag::Tape;
using ag::Var;

std::string linear_shape_name(const LinearShape& s) { return cat(s.M, "x", s.K, "x", s.N); }
std::string attention_shape_name(const AttentionShape& s) { return cat(s.T, "tok x ", s.H, "h x ", s.B, "b"); }

// "2240,192,192" -> {2240, 192, 192}: the reference script's shape field.
std::vector<int64_t> dims_of(const std::string& text) {
  std::vector<int64_t> d;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');) d.push_back(std::stoll(part));
  return d;
}

Buffer<float> random(Shape s, Rng& rng) {
  Buffer<float> b(s);
  for (auto& v : b.values()) v = float(rng.uniform(-1, 1));
  return b;
}

// The build's plain GEMM (autograd/gemm.h) C = A B^T with A [M, K], B [N, K].
double gemm_seconds(const LinearShape& s, const TimingOptions& timing) {
  Rng rng(1);
  Buffer<float> A = random({s.M, s.K}, rng), B = random({s.N, s.K}, rng), C({s.M, s.N});
  return median_seconds([&] { ag::gemm<float>(false, true, s.M, s.N, s.K, A.data(), B.data(), 0.0f, C.data()); }, timing);
}

void bench_linear(const LinearShape& s, int threads, const TimingOptions& timing, std::vector<OpRow>& rows) {
  Rng rng(2);
  Buffer<float> x = random({s.M, s.K}, rng), W = random({s.N, s.K}, rng), b = random({s.N}, rng);
  Buffer<float> gW({s.N, s.K}), gb({s.N});
  const std::string shape = linear_shape_name(s);
  const double flops = linear_flops(s);
  const double gemm = flops / gemm_seconds(s, timing) * 1e-9;
  Tape<float> tape;
  const double fwd = median_seconds(
      [&] {
        tape.reset();
        ag::linear(tape.constant(x.view()), tape.param(W.view(), gW.view()), tape.param(b.view(), gb.view()));
      },
      timing);
  // Backward alone: one graph, its backward timed repeatedly (gradients accumulate; no allocation).
  tape.reset();
  Var<float> xv = tape.leaf(x.view());
  Var<float> y = ag::linear(xv, tape.param(W.view(), gW.view()), tape.param(b.view(), gb.view()));
  Buffer<float> seed = random({s.M, s.N}, rng);
  const double bwd = median_seconds([&] { tape.backward(y, seed.view()); }, timing);
  rows.push_back({"linear", shape, "fwd", threads, flops, fwd * 1e3, flops / fwd * 1e-9, gemm});
  rows.push_back({"linear", shape, "bwd", threads, 2 * flops, bwd * 1e3, 2 * flops / bwd * 1e-9, gemm});
}

void bench_attention(const AttentionShape& s, int threads, const TimingOptions& timing, std::vector<OpRow>& rows) {
  const int64_t B = s.B, T = s.T, H = s.H, D = s.D;  // not a structured binding: clang 14 cannot capture one
  TDDM_CHECK(H > 0 && D % H == 0, "bench ops: attention width ", D, " is not a multiple of ", H, " heads");
  Rng rng(3);
  const int64_t dh = D / H;
  Buffer<float> q = random({B, T, D}, rng), k = random({B, T, D}, rng), v = random({B, T, D}, rng);
  Buffer<float> mask({B, T}, 1.0f);
  const std::string shape = attention_shape_name(s);
  const double flops = attention_flops(s);
  // Yardstick: the same per-(batch, head) GEMMs, plain Eigen, parallel over (batch, head).
  Buffer<float> S({B * H, T, T}), O({B, T, D});
  const double gemm_s = median_seconds(
      [&] {
        ag::parallel_for(B * H, T * T * dh, [&](int64_t bh) {
          const int64_t b = bh / H, h = bh % H;
          using HM = Eigen::Map<const Eigen::Matrix<float, -1, -1, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
          using HMo = Eigen::Map<Eigen::Matrix<float, -1, -1, Eigen::RowMajor>, 0, Eigen::OuterStride<>>;
          const Eigen::OuterStride<> st(D);
          const int64_t at = b * T * D + h * dh;
          ag::MatMap<float> Sm(S.data() + bh * T * T, T, T);
          Sm.noalias() = HM(q.data() + at, T, dh, st) * HM(k.data() + at, T, dh, st).transpose();
          HMo(O.data() + at, T, dh, st).noalias() = Sm * HM(v.data() + at, T, dh, st);
        });
      },
      timing);
  const double gemm = flops / gemm_s * 1e-9;
  ag::AttentionOptions opt;
  opt.heads = int(H);
  Tape<float> tape;
  const double fwd = median_seconds(
      [&] {
        tape.reset();
        ag::attention(tape.constant(q.view()), tape.constant(k.view()), tape.constant(v.view()), mask.view(), opt);
      },
      timing);
  tape.reset();
  Var<float> out = ag::attention(tape.leaf(q.view()), tape.leaf(k.view()), tape.leaf(v.view()), mask.view(), opt);
  Buffer<float> seed = random({B, T, D}, rng);
  const double bwd = median_seconds([&] { tape.backward(out, seed.view()); }, timing);
  rows.push_back({"attention", shape, "fwd", threads, flops, fwd * 1e3, flops / fwd * 1e-9, gemm});
  rows.push_back({"attention", shape, "bwd", threads, 2 * flops, bwd * 1e3, 2 * flops / bwd * 1e-9, gemm});
}


// PyTorch's rows at the same shapes and thread counts; FLOPs and the GEMM yardstick are our row's.
void add_torch_rows(const OpsBenchPlan& plan, std::vector<OpRow>& rows) {
  std::vector<std::string> args;
  for (const LinearShape& s : plan.linear) args.insert(args.end(), {"--linear", cat(s.M, ",", s.K, ",", s.N)});
  for (const AttentionShape& s : plan.attention) args.insert(args.end(), {"--attention", cat(s.B, ",", s.T, ",", s.H, ",", s.D)});
  std::string threads;
  for (int t : plan.threads) threads += (threads.empty() ? "" : ",") + std::to_string(t);
  args.insert(args.end(), {"--threads", threads});
  const json j = run_reference("bench_ops_ref.py", args, "bench ops");
  const size_t ours = rows.size();
  for (const auto& r : j["rows"]) {
    const std::vector<int64_t> d = dims_of(r["shape"].get<std::string>());
    const std::string op = r["op"].get<std::string>();
    TDDM_CHECK(d.size() == (op == "linear" ? 3u : 4u), "bench ops: the reference's ", op, " shape '",
               r["shape"].get<std::string>(), "' is not ", op == "linear" ? "M,K,N" : "B,T,H,D");
    const std::string shape = op == "linear" ? linear_shape_name({d[0], d[1], d[2]}) : attention_shape_name({d[0], d[1], d[2], d[3]});
    for (size_t i = 0; i < ours; ++i) {
      const OpRow& mine = rows[i];
      if (mine.op != op || mine.shape != shape || mine.pass != r["pass"].get<std::string>() || mine.threads != r["threads"].get<int>())
        continue;
      const double ms = r["ms"].get<double>();
      OpRow t = mine;
      t.impl = cat("torch ", j["torch"].get<std::string>());
      t.ms = ms;
      t.gflops = mine.flops / (ms * 1e-3) * 1e-9;
      rows.push_back(t);
      break;
    }
  }
}

}  // namespace

OpsBenchPlan model_shapes() {
  OpsBenchPlan p;
  p.linear = {{2240, 192, 192}, {40, 192, 768}, {2240, 192, 768}};
  p.attention = {{8, 107, 6, 192}};
  return p;
}

double linear_flops(const LinearShape& s) { return 2.0 * double(s.M) * double(s.K) * double(s.N); }

double attention_flops(const AttentionShape& s) { return 4.0 * double(s.B) * double(s.T) * double(s.T) * double(s.D); }

std::vector<OpRow> run_ops_bench(const OpsBenchPlan& plan) {
  for (int threads : plan.threads) peak_for_threads(threads);  // the yardstick first, on a quiet machine
  std::vector<OpRow> rows;
  const int restore = num_threads();
  for (int threads : plan.threads) {
    set_num_threads(threads);
    for (const LinearShape& s : plan.linear) bench_linear(s, threads, plan.timing, rows);
    for (const AttentionShape& s : plan.attention) bench_attention(s, threads, plan.timing, rows);
  }
  set_num_threads(restore);
  if (plan.torch) add_torch_rows(plan, rows);
  return rows;
}

}  // namespace tddm::bench
