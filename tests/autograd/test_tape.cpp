// The tape's contract: fan-out accumulation, no-grad mode, parameter gradients, arena reuse, and
// thread-count-exact row reductions.
#include <gtest/gtest.h>
#include <omp.h>

#include "autograd/ops.h"
#include "autograd/parameters.h"
#include "util/rng.h"

using namespace tddm;
using namespace tddm::ag;

TEST(Tape, FanOutGradientsAdd) {
  Tape<double> tape;
  Buffer<double> xb({3}, {1.0, 2.0, 3.0});
  Var<double> x = tape.leaf(xb.view());
  Var<double> y = mul(x, x);                  // x^2
  Var<double> z = sum_all(add(y, scale(x, 3)));  // sum x^2 + 3x
  tape.backward(z);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(x.grad()[i], 2 * xb.values()[i] + 3);
}

TEST(Tape, NoGradRecordsNoBackward) {
  Tape<float> tape;
  Buffer<float> xb({2, 2}, {1, 2, 3, 4});
  Var<float> x = tape.leaf(xb.view());
  {
    NoGradGuard<float> guard(tape);
    Var<float> leaf = tape.leaf(xb.view());
    Var<float> y = relu(leaf);
    EXPECT_FALSE(y.requires_grad());
    EXPECT_FALSE(leaf.requires_grad());
  }
  EXPECT_TRUE(relu(x).requires_grad());
}

TEST(Tape, ParameterGradientsPersistAndAccumulate) {
  ParameterStore<float> store;
  Param w = store.declare("w", {2});
  store.finalize();
  store.value(w).fill(1.5f);
  for (int step = 0; step < 2; ++step) {
    Tape<float> tape;
    Var<float> wv = store.use(tape, w);
    tape.backward(sum_all(mul(wv, wv)));  // d/dw = 2w = 3
  }
  EXPECT_FLOAT_EQ(store.grad(w)[0], 6.0f);  // two steps without zero_grad accumulate
  store.zero_grad();
  EXPECT_FLOAT_EQ(store.grad(w)[1], 0.0f);
}

TEST(Tape, ArenaStopsAllocatingInSteadyState) {
  Tape<float> tape;
  ParameterStore<float> store;
  Param W = store.declare("W", {64, 32}), b = store.declare("b", {64});
  store.finalize();
  Buffer<float> xb({300, 32}, 0.5f);
  size_t allocations_after_warmup = 0;
  for (int step = 0; step < 5; ++step) {
    tape.reset();
    Var<float> y = gelu(linear(tape.constant(xb.view()), store.use(tape, W), store.use(tape, b)));
    tape.backward(mean_all(layernorm(y, {}, {}, 1e-5)));
    if (step == 1) allocations_after_warmup = tape.arena().block_allocations();
  }
  EXPECT_EQ(tape.arena().block_allocations(), allocations_after_warmup);
}

TEST(Tape, RowReductionsExactAcrossThreadCounts) {
  // Bias, LayerNorm and modulation gradients reduce over rows: 1 and 2 threads must agree bit for bit.
  auto run = [](int threads) {
    omp_set_num_threads(threads);
    Rng rng(3);
    ParameterStore<float> store;
    Param g = store.declare("g", {48}), bb = store.declare("b", {48}), bias = store.declare("bias", {48}),
          W = store.declare("W", {48, 48});
    store.finalize();
    for (auto& v : store.values()) v = float(rng.uniform(-1, 1));
    Buffer<float> xb({2000, 48});
    for (auto& v : xb.values()) v = float(rng.uniform(-1, 1));
    Tape<float> tape;
    Var<float> x = tape.constant(xb.view());
    // Linear first: the gradients reaching the reductions then come through elementwise and row ops
    // only (a GEMM's bits may change with the thread count; its own dW is excluded below).
    Var<float> y = linear(x, store.use(tape, W), store.use(tape, bias));
    y = layernorm(y, store.use(tape, g), store.use(tape, bb), 1e-5);
    tape.backward(mean_all(mul(y, y)));
    std::vector<float> grads = store.grads();
    omp_set_num_threads(2);
    return grads;
  };
  const auto one = run(1), two = run(2);
  // dW (a GEMM) may differ in the last bits; the row reductions (gamma, beta, bias: the first 3 * 48) may not.
  for (int i = 0; i < 3 * 48; ++i) ASSERT_EQ(one[i], two[i]) << "element " << i;
}

TEST(Ops, ShapeErrorsNameTheOpAndShapes) {
  Tape<float> tape;
  Buffer<float> a({2, 3}), b({4, 5});
  try {
    linear(tape.constant(a.view()), tape.constant(b.view()));
    FAIL();
  } catch (const Error& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("linear"), std::string::npos) << m;
    EXPECT_NE(m.find("[2, 3]"), std::string::npos) << m;
    EXPECT_NE(m.find("[4, 5]"), std::string::npos) << m;
  }
  EXPECT_THROW(add(tape.constant(a.view()), tape.constant(b.view())), Error);
}

TEST(Ops, TimestepEmbeddingValues) {
  Tape<double> tape;
  Var<double> e = timestep_embedding<double>(tape, {0.5}, 8, 1e4);
  // half = 4, f_i = 10^(-i): cos first, then sin.
  for (int i = 0; i < 4; ++i) {
    const double f = std::pow(1e4, -double(i) / 4);
    EXPECT_NEAR(e.value()[i], std::cos(0.5 * f), 1e-12);
    EXPECT_NEAR(e.value()[4 + i], std::sin(0.5 * f), 1e-12);
  }
}

TEST(Ops, AttentionIgnoresMaskedKeys) {
  // Changing a masked key's value must not change the output.
  Rng rng(1);
  Buffer<float> q({1, 2, 4}), k({1, 3, 4}), v({1, 3, 4}), mask({1, 3}, {1, 1, 0});
  for (auto* b : {&q, &k, &v})
    for (auto& x : b->values()) x = float(rng.uniform(-1, 1));
  auto run = [&]() {
    Tape<float> tape;
    AttentionOptions opt;
    opt.heads = 2;
    Var<float> o = attention(tape.constant(q.view()), tape.constant(k.view()), tape.constant(v.view()), mask.view(), opt);
    return std::vector<float>(o.value().begin(), o.value().end());
  };
  auto before = run();
  for (int j = 0; j < 4; ++j) v.values()[2 * 4 + j] = 100.0f, k.values()[2 * 4 + j] = -50.0f;
  EXPECT_EQ(before, run());
}

// The fused MLP activation drops the elements dropout() drops and computes what dropout(gelu(x))
// computes, forward and backward, up to float rounding.
TEST(GeluDropout, MatchesDropoutOfGeluWithTheSameMask) {
  Rng rng(21);
  Buffer<float> x({37, 129}), seed_grad({37, 129});
  for (auto& v : x.values()) v = float(rng.uniform(-4, 4));
  for (auto& v : seed_grad.values()) v = float(rng.uniform(-1, 1));
  for (const auto approx : {GeluApprox::Erf, GeluApprox::Tanh}) {
    Tape<float> fused_tape, plain_tape;
    Buffer<float> gf({37, 129}), gp({37, 129});
    Var<float> xf = fused_tape.param(x.view(), gf.view()), xp = plain_tape.param(x.view(), gp.view());
    Var<float> yf = gelu_dropout(xf, approx, 0.25, 1234), yp = dropout(gelu(xp, approx), 0.25, 1234);
    fused_tape.backward(yf, seed_grad.view());
    plain_tape.backward(yp, seed_grad.view());
    int dropped = 0;
    for (int64_t i = 0; i < x.numel(); ++i) {
      ASSERT_EQ(yf.value()[i] == 0.0f, yp.value()[i] == 0.0f) << i;
      dropped += yp.value()[i] == 0.0f;
      ASSERT_NEAR(yf.value()[i], yp.value()[i], 2e-6f * (1 + std::abs(yp.value()[i]))) << i;
      ASSERT_NEAR(gf.values()[i], gp.values()[i], 2e-6f * (1 + std::abs(gp.values()[i]))) << i;
    }
    EXPECT_NEAR(double(dropped) / double(x.numel()), 0.25, 0.03);
  }
}
