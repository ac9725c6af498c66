// The register kernels (tile GEMM, blocked transposes) and the fused attention built on them, against a plain double-precision
// reference at shapes that reach every edge of its tiling: query counts across the 6-row bands and
// 48-row blocks, key counts off the vector width, head widths that are and are not whole vectors.
// The gradient checks (test_gradcheck.cpp) cover small shapes in double; this covers the float path.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "autograd/ops.h"
#include "autograd/tile_gemm.h"
#include "autograd/transpose.h"
#include "util/rng.h"

using namespace tddm;
using namespace tddm::ag;

namespace {

struct Shape5 {
  int64_t B, Tq, Tk, H, dh, group;  // group > 0: block mask with Tq / group = Tk / group blocks
};

struct Result {
  std::vector<double> out, gq, gk, gv;
};

// Softmax attention, written out in double; the same masks and the same "no visible key -> 0" rule.
Result reference(const Shape5& s, const std::vector<float>& q, const std::vector<float>& k, const std::vector<float>& v,
                 const std::vector<float>& mask, const std::vector<float>& dout) {
  const int64_t D = s.H * s.dh, qg = s.group, kg = s.group ? s.group * s.Tk / s.Tq : 0;
  Result r{std::vector<double>(q.size()), std::vector<double>(q.size()), std::vector<double>(k.size()),
           std::vector<double>(v.size())};
  const double sc = 1.0 / std::sqrt(double(s.dh));
  for (int64_t b = 0; b < s.B; ++b)
    for (int64_t h = 0; h < s.H; ++h) {
      auto Q = [&](int64_t i, int64_t c) { return double(q[(b * s.Tq + i) * D + h * s.dh + c]); };
      auto K = [&](int64_t j, int64_t c) { return double(k[(b * s.Tk + j) * D + h * s.dh + c]); };
      auto V = [&](int64_t j, int64_t c) { return double(v[(b * s.Tk + j) * D + h * s.dh + c]); };
      auto G = [&](int64_t i, int64_t c) { return double(dout[(b * s.Tq + i) * D + h * s.dh + c]); };
      for (int64_t i = 0; i < s.Tq; ++i) {
        std::vector<double> p(s.Tk, 0.0);
        double mx = -INFINITY;
        for (int64_t j = 0; j < s.Tk; ++j) {
          const bool seen = mask[b * s.Tk + j] != 0 && (qg == 0 || i / qg == j / kg);
          p[j] = seen ? 0.0 : -INFINITY;
          if (!seen) continue;
          for (int64_t c = 0; c < s.dh; ++c) p[j] += Q(i, c) * K(j, c) * sc;
          mx = std::max(mx, p[j]);
        }
        if (mx == -INFINITY) continue;
        double sum = 0;
        for (double& x : p) sum += x = std::exp(x - mx);
        for (double& x : p) x /= sum;
        std::vector<double> dp(s.Tk, 0.0);
        double dot = 0;
        for (int64_t j = 0; j < s.Tk; ++j) {
          for (int64_t c = 0; c < s.dh; ++c) {
            r.out[(b * s.Tq + i) * D + h * s.dh + c] += p[j] * V(j, c);
            r.gv[(b * s.Tk + j) * D + h * s.dh + c] += p[j] * G(i, c);
            dp[j] += G(i, c) * V(j, c);
          }
          dot += dp[j] * p[j];
        }
        for (int64_t j = 0; j < s.Tk; ++j) {
          const double ds = p[j] * (dp[j] - dot) * sc;
          for (int64_t c = 0; c < s.dh; ++c) {
            r.gq[(b * s.Tq + i) * D + h * s.dh + c] += ds * K(j, c);
            r.gk[(b * s.Tk + j) * D + h * s.dh + c] += ds * Q(i, c);
          }
        }
      }
    }
  return r;
}

struct Inputs {
  std::vector<float> q, k, v, mask, dout;
};

Inputs random_inputs(const Shape5& s, uint64_t seed) {
  Rng rng(seed);
  const int64_t D = s.H * s.dh;
  Inputs in{std::vector<float>(s.B * s.Tq * D), std::vector<float>(s.B * s.Tk * D), std::vector<float>(s.B * s.Tk * D),
            std::vector<float>(s.B * s.Tk), std::vector<float>(s.B * s.Tq * D)};
  for (auto* x : {&in.q, &in.k, &in.v, &in.dout})
    for (float& e : *x) e = float(rng.uniform(-2, 2));
  for (float& m : in.mask) m = rng.uniform(0, 1) < 0.8 ? 1.0f : 0.0f;
  for (int64_t j = 0; j < s.Tk; ++j) in.mask[(s.B - 1) * s.Tk + j] = 0.0f;  // the last batch sees no key
  return in;
}

Result run_fused(const Shape5& s, const Inputs& in) {
  const int64_t D = s.H * s.dh;
  Buffer<float> q({s.B, s.Tq, D}, in.q), k({s.B, s.Tk, D}, in.k), v({s.B, s.Tk, D}, in.v), mask({s.B, s.Tk}, in.mask),
      dout({s.B, s.Tq, D}, in.dout);
  Tape<float> tape;
  AttentionOptions opt;
  opt.heads = int(s.H);
  opt.q_group = s.group;
  opt.k_group = s.group ? s.group * s.Tk / s.Tq : 0;
  Var<float> qv = tape.leaf(q.view()), kv = tape.leaf(k.view()), vv = tape.leaf(v.view());
  Var<float> o = attention(qv, kv, vv, mask.view(), opt);
  tape.backward(o, dout.view());
  auto to_double = [](const Tensor<float>& t) { return std::vector<double>(t.begin(), t.end()); };
  return {to_double(o.value()), to_double(qv.grad()), to_double(kv.grad()), to_double(vv.grad())};
}

void expect_close(const std::vector<double>& got, const std::vector<double>& want, const char* what, const Shape5& s) {
  ASSERT_EQ(got.size(), want.size());
  double worst = 0, scale = 1e-30;
  for (size_t i = 0; i < got.size(); ++i) {
    worst = std::max(worst, std::abs(got[i] - want[i]));
    scale = std::max(scale, std::abs(want[i]));
  }
  EXPECT_LT(worst / scale, 2e-5) << what << " at B " << s.B << " Tq " << s.Tq << " Tk " << s.Tk << " H " << s.H
                                 << " dh " << s.dh << " group " << s.group << ": max error " << worst << " of " << scale;
}

}  // namespace

TEST(FusedAttention, MatchesTheDoubleReferenceAtEveryTilingEdge) {
  const std::vector<Shape5> shapes = {
      {2, 1, 1, 1, 1, 0},     {2, 5, 3, 2, 3, 0},    {2, 7, 9, 3, 8, 0},   {3, 13, 17, 2, 16, 0},
      {2, 31, 37, 2, 20, 0},  {2, 53, 41, 1, 24, 0}, {2, 107, 107, 2, 32, 0}, {2, 50, 50, 2, 9, 0},
      {2, 60, 45, 2, 8, 20},  {2, 12, 12, 3, 16, 4},
  };
  uint64_t seed = 1;
  for (const Shape5& s : shapes) {
    const Inputs in = random_inputs(s, seed++);
    const Result want = reference(s, in.q, in.k, in.v, in.mask, in.dout), got = run_fused(s, in);
    expect_close(got.out, want.out, "output", s);
    expect_close(got.gq, want.gq, "dq", s);
    expect_close(got.gk, want.gk, "dk", s);
    expect_close(got.gv, want.gv, "dv", s);
  }
}

TEST(FusedAttention, MaskedKeysGetExactlyZeroGradient) {
  const Shape5 s{2, 30, 19, 2, 8, 0};
  const Inputs in = random_inputs(s, 7);
  const Result got = run_fused(s, in);
  const int64_t D = s.H * s.dh;
  for (int64_t b = 0; b < s.B; ++b)
    for (int64_t j = 0; j < s.Tk; ++j) {
      if (in.mask[b * s.Tk + j] != 0) continue;
      for (int64_t c = 0; c < D; ++c) {
        EXPECT_EQ(got.gk[(b * s.Tk + j) * D + c], 0.0) << "b " << b << " key " << j;
        EXPECT_EQ(got.gv[(b * s.Tk + j) * D + c], 0.0) << "b " << b << " key " << j;
      }
    }
  // The last batch sees no key: zero output and zero query gradient.
  for (int64_t i = 0; i < s.Tq * D; ++i) {
    EXPECT_EQ(got.out[(s.B - 1) * s.Tq * D + i], 0.0);
    EXPECT_EQ(got.gq[(s.B - 1) * s.Tq * D + i], 0.0);
  }
}

TEST(FusedAttention, SameBitsWithOneAndTwoThreads) {
  const Shape5 s{4, 61, 58, 3, 24, 0};
  const Inputs in = random_inputs(s, 11);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const Result one = run_fused(s, in);
  omp_set_num_threads(2);
  const Result two = run_fused(s, in);
  omp_set_num_threads(saved);
  EXPECT_EQ(one.out, two.out);
  EXPECT_EQ(one.gq, two.gq);
  EXPECT_EQ(one.gk, two.gk);
  EXPECT_EQ(one.gv, two.gv);
}

TEST(TileGemm, EveryBandAndBlockShapeMatchesAPlainProduct) {
  // C = A B and C += A B for M across the 6-row bands, N across the two- and one-vector blocks, and
  // A read through a transposed view.
  constexpr int64_t L = tile_lanes<double>();
  Rng rng(5);
  for (int64_t M : {1, 5, 6, 7, 13}) {
    for (int64_t N : {L, 2 * L, 3 * L, 5 * L}) {
      const int64_t K = 9;
      std::vector<double> A(M * K), B(K * N), C(M * N), C2(M * N, 1.0);
      for (double& x : A) x = rng.uniform(-1, 1);
      for (double& x : B) x = rng.uniform(-1, 1);
      tile_gemm(M, N, K, A.data(), K, int64_t(1), B.data(), N, C.data(), N);          // A [M, K]
      tile_gemm_acc(M, N, K, A.data(), int64_t(1), M, B.data(), N, C2.data(), N);     // A^T view of [K, M]
      for (int64_t m = 0; m < M; ++m)
        for (int64_t n = 0; n < N; ++n) {
          double want = 0, want_t = 1.0;
          for (int64_t k = 0; k < K; ++k) {
            want += A[m * K + k] * B[k * N + n];
            want_t += A[k * M + m] * B[k * N + n];
          }
          EXPECT_NEAR(C[m * N + n], want, 1e-12) << "M " << M << " N " << N;
          EXPECT_NEAR(C2[m * N + n], want_t, 1e-12) << "M " << M << " N " << N;
        }
    }
  }
}

TEST(TransposeInto, BlocksAndEdgesMatchAPlainTranspose) {
  // Sizes below, at and across the 8 x 8 (float) register blocks, copied and accumulated, scaled,
  // from and into strided rows.
  Rng rng(9);
  for (int64_t rows : {1, 7, 8, 9, 17, 24})
    for (int64_t cols : {1, 5, 8, 16, 21}) {
      const int64_t ld_src = cols + 3, ld_dst = rows + 2;
      std::vector<float> src(rows * ld_src), dst(cols * ld_dst), acc(cols * ld_dst);
      for (float& x : src) x = float(rng.uniform(-1, 1));
      for (float& x : acc) x = float(rng.uniform(-1, 1));
      const std::vector<float> acc0 = acc;
      transpose_into<float, false>(src.data(), ld_src, rows, cols, dst.data(), ld_dst, 2.0f);
      transpose_into<float, true>(src.data(), ld_src, rows, cols, acc.data(), ld_dst);
      for (int64_t r = 0; r < rows; ++r)
        for (int64_t c = 0; c < cols; ++c) {
          EXPECT_EQ(dst[c * ld_dst + r], 2.0f * src[r * ld_src + c]) << rows << "x" << cols;
          EXPECT_EQ(acc[c * ld_dst + r], acc0[c * ld_dst + r] + src[r * ld_src + c]) << rows << "x" << cols;
        }
    }
}
