// Every op against central finite differences in double precision, on random odd shapes, with
// masked rows where the op takes a mask. Tolerance: |a - n| <= 1e-7 + 1e-5 |n| (step 1e-6).
#include <gtest/gtest.h>

#include "tests/autograd/gradcheck.h"

using namespace tddm;
using namespace tddm::test;
namespace ag = tddm::ag;

namespace {

constexpr int kTrials = 3;

void expect_ok(const GradCheckResult& r, const std::string& what) {
  EXPECT_TRUE(r.ok) << what << ": " << r.report;
  EXPECT_GT(r.checked, 0) << what;
}

// Runs `make` for a few random shapes; make(rng) returns the graph and its inputs.
template <class Make>
void check_trials(const char* name, Make make, GradCheckOptions opt = {}) {
  for (int trial = 0; trial < kTrials; ++trial) {
    Rng rng(1000 + trial);
    auto [fn, inputs] = make(rng);
    expect_ok(gradcheck(fn, inputs, opt, 77 + trial), std::string(name) + " trial " + std::to_string(trial));
  }
}

using Case = std::pair<GraphFn, std::vector<Buffer<Dbl>>>;

// A 0/1 mask buffer (constant inputs live in the test case, outliving each tape).
std::shared_ptr<Buffer<Dbl>> random_mask(Shape s, Rng& rng, double p_keep) {
  auto m = std::make_shared<Buffer<Dbl>>(s);
  for (auto& v : m->values()) v = rng.bernoulli(p_keep) ? 1.0 : 0.0;
  return m;
}

}  // namespace

TEST(gradcheck, Linear) {
  check_trials("linear", [](Rng& rng) {
    const int64_t B = odd_size(rng, 1, 3), M = odd_size(rng, 3, 7), K = odd_size(rng, 3, 9), N = odd_size(rng, 3, 9);
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::linear(v[0], v[1], v[2]); };
    return Case{fn, {random_buffer({B, M, K}, rng), random_buffer({N, K}, rng), random_buffer({N}, rng)}};
  });
  check_trials("linear without bias", [](Rng& rng) {
    const int64_t M = odd_size(rng, 3, 7), K = odd_size(rng, 3, 9), N = odd_size(rng, 3, 9);
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::linear(v[0], v[1]); };
    return Case{fn, {random_buffer({M, K}, rng), random_buffer({N, K}, rng)}};
  });
}

TEST(gradcheck, Matmul) {
  for (bool tb : {false, true}) {
    check_trials("matmul batched", [tb](Rng& rng) {
      const int64_t B = odd_size(rng, 1, 3), M = odd_size(rng, 3, 5), K = odd_size(rng, 3, 7), N = odd_size(rng, 3, 5);
      GraphFn fn = [tb](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::matmul(v[0], v[1], tb); };
      return Case{fn, {random_buffer({2, B, M, K}, rng), random_buffer(tb ? Shape{2, B, N, K} : Shape{2, B, K, N}, rng)}};
    });
    check_trials("matmul shared", [tb](Rng& rng) {
      const int64_t B = odd_size(rng, 1, 3), M = odd_size(rng, 3, 5), K = odd_size(rng, 3, 7), N = odd_size(rng, 3, 5);
      GraphFn fn = [tb](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::matmul(v[0], v[1], tb); };
      return Case{fn, {random_buffer({B, M, K}, rng), random_buffer(tb ? Shape{N, K} : Shape{K, N}, rng)}};
    });
  }
}

TEST(gradcheck, BinaryBroadcast) {
  using Bin = Var<Dbl> (*)(Var<Dbl>, Var<Dbl>);
  const std::pair<const char*, Bin> ops[] = {
      {"add", ag::add<Dbl>}, {"sub", ag::sub<Dbl>}, {"mul", ag::mul<Dbl>}, {"div", ag::div<Dbl>}};
  for (auto [name, op] : ops) {
    check_trials(name, [op = op](Rng& rng) {
      const int64_t A = odd_size(rng, 1, 3), B = odd_size(rng, 3, 5), C = odd_size(rng, 3, 5);
      // Four broadcast patterns in one graph: same shape, trailing vector, middle singleton, leading.
      GraphFn fn = [op](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
        Var<Dbl> y = op(v[0], v[1]);
        y = op(y, v[2]);
        y = op(y, v[3]);
        return op(v[4], y);
      };
      // Divisors kept away from zero.
      return Case{fn,
                  {random_buffer({A, B, C}, rng), random_buffer({A, B, C}, rng, 0.5, 1.5), random_buffer({C}, rng, 0.5, 1.5),
                   random_buffer({A, 1, C}, rng, 0.5, 1.5), random_buffer({B, 1}, rng, 0.5, 1.5)}};
    });
  }
}

TEST(gradcheck, Unary) {
  using Un = std::function<Var<Dbl>(Var<Dbl>)>;
  const std::vector<std::tuple<const char*, Un, double, double>> ops = {
      {"scale", [](Var<Dbl> x) { return ag::scale(x, -1.7); }, -2.0, 2.0},
      {"add_scalar", [](Var<Dbl> x) { return ag::add_scalar(x, 0.3); }, -2.0, 2.0},
      {"gelu_tanh", [](Var<Dbl> x) { return ag::gelu(x, ag::GeluApprox::Tanh); }, -3.0, 3.0},
      {"gelu_erf", [](Var<Dbl> x) { return ag::gelu(x, ag::GeluApprox::Erf); }, -3.0, 3.0},
      {"silu", [](Var<Dbl> x) { return ag::silu(x); }, -3.0, 3.0},
      {"relu", [](Var<Dbl> x) { return ag::relu(x); }, 0.01, 1.0},  // away from the kink, both sides below
      {"relu_neg", [](Var<Dbl> x) { return ag::relu(x); }, -1.0, -0.01},
      {"exp", [](Var<Dbl> x) { return ag::exp(x); }, -2.0, 2.0},
      {"log", [](Var<Dbl> x) { return ag::log(x); }, 0.2, 3.0},
      {"sigmoid", [](Var<Dbl> x) { return ag::sigmoid(x); }, -4.0, 4.0},
      {"tanh", [](Var<Dbl> x) { return ag::tanh(x); }, -2.0, 2.0},
  };
  for (auto& [name, op, lo, hi] : ops) {
    check_trials(name, [op = op, lo = lo, hi = hi](Rng& rng) {
      GraphFn fn = [op](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return op(v[0]); };
      return Case{fn, {random_buffer({odd_size(rng, 1, 3), odd_size(rng, 3, 9)}, rng, lo, hi)}};
    });
  }
}

TEST(gradcheck, Reductions) {
  for (int axis : {0, 1, -1}) {
    for (bool keep : {false, true}) {
      check_trials("sum/mean", [axis, keep](Rng& rng) {
        GraphFn fn = [axis, keep](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
          return ag::add(ag::sum(v[0], axis, keep), ag::scale(ag::mean(v[0], axis, keep), 2.0));
        };
        return Case{fn, {random_buffer({odd_size(rng, 3, 5), odd_size(rng, 3, 5), odd_size(rng, 3, 5)}, rng)}};
      });
    }
  }
  check_trials("sum_all/mean_all", [](Rng& rng) {
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      return ag::add(ag::sum_all(v[0]), ag::scale(ag::mean_all(v[0]), 3.0));
    };
    return Case{fn, {random_buffer({odd_size(rng, 3, 7), odd_size(rng, 3, 7)}, rng)}};
  });
}

TEST(gradcheck, Softmax) {
  for (int axis : {-1, 0, 1}) {
    check_trials("softmax", [axis](Rng& rng) {
      GraphFn fn = [axis](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::softmax(v[0], axis); };
      return Case{fn, {random_buffer({odd_size(rng, 3, 5), odd_size(rng, 3, 5), odd_size(rng, 3, 7)}, rng, -3, 3)}};
    });
  }
}

TEST(gradcheck, ShapeOps) {
  check_trials("reshape+permute", [](Rng& rng) {
    const int64_t A = odd_size(rng, 1, 3), B = odd_size(rng, 3, 5), C = odd_size(rng, 3, 5);
    GraphFn fn = [A, B, C](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      Var<Dbl> y = ag::permute(v[0], {2, 0, 1});
      y = ag::reshape(y, Shape{C, A * B});
      return ag::mul(ag::transpose(y, 0, 1), ag::transpose(y, 0, 1));  // uses y twice: fan-out
    };
    return Case{fn, {random_buffer({A, B, C}, rng)}};
  });
  check_trials("concat", [](Rng& rng) {
    const int64_t A = odd_size(rng, 1, 3), C = odd_size(rng, 3, 5);
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::concat<Dbl>({v[0], v[1], v[0]}, 1); };
    return Case{fn, {random_buffer({A, 3, C}, rng), random_buffer({A, 5, C}, rng)}};
  });
  check_trials("slice/split", [](Rng& rng) {
    const int64_t A = odd_size(rng, 1, 3), C = odd_size(rng, 3, 5);
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      auto parts = ag::split(v[0], {2, 3, 4}, 1);
      return ag::add(ag::mul(parts[0], ag::slice(parts[2], 1, 1, 2)), ag::slice(v[0], 1, 6, 2));
    };
    return Case{fn, {random_buffer({A, 9, C}, rng)}};
  });
  check_trials("gather", [](Rng& rng) {
    const int64_t P = odd_size(rng, 3, 5), n = 7, R = odd_size(rng, 3, 5);
    std::vector<int64_t> idx;
    for (int64_t p = 0; p < P; ++p) {
      idx.push_back(int64_t(rng.below(n)));
      idx.push_back(idx.back());  // the same index twice: gradients must add
      idx.push_back(int64_t(rng.below(n)));
    }
    GraphFn fn = [idx](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::gather(v[0], 1, idx, 3); };
    return Case{fn, {random_buffer({P, n, R}, rng)}};
  });
  check_trials("scatter_rows", [](Rng& rng) {
    const int64_t n = 7, R = odd_size(rng, 3, 5);
    const std::vector<int64_t> rows = {5, 0, 3};  // slots 1, 2, 4, 6 stay zero (skipped padding)
    GraphFn fn = [rows, n](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      return ag::mul(ag::scatter_rows(v[0], rows, n), v[1]);
    };
    return Case{fn, {random_buffer({3, 2, R}, rng), random_buffer({n, 2, R}, rng)}};
  });
  check_trials("masked_fill", [](Rng& rng) {
    const int64_t A = odd_size(rng, 3, 5), C = odd_size(rng, 3, 5);
    auto mask = random_mask({A, 1}, rng, 0.5);
    GraphFn fn = [mask](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      return ag::mul(ag::masked_fill(v[0], mask->view(), -2.0), v[0]);
    };
    return Case{fn, {random_buffer({A, C}, rng)}};
  });
}

TEST(gradcheck, LayerNorm) {
  check_trials("layernorm affine", [](Rng& rng) {
    const int64_t R = odd_size(rng, 3, 7), D = odd_size(rng, 3, 9);
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::layernorm(v[0], v[1], v[2], 1e-5); };
    return Case{fn, {random_buffer({2, R, D}, rng), random_buffer({D}, rng), random_buffer({D}, rng)}};
  });
  check_trials("layernorm plain", [](Rng& rng) {
    const int64_t R = odd_size(rng, 3, 7), D = odd_size(rng, 3, 9);
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::layernorm(v[0], {}, {}, 1e-6); };
    return Case{fn, {random_buffer({R, D}, rng)}};
  });
}

TEST(gradcheck, Modulation) {
  for (int64_t P : {1, 3}) {
    check_trials("modulate", [P](Rng& rng) {
      const int64_t R = odd_size(rng, 1, 3), S = 3 * odd_size(rng, 1, 3), D = odd_size(rng, 3, 7);
      GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::modulate(v[0], v[1], v[2]); };
      return Case{fn, {random_buffer({R, S, D}, rng), random_buffer({R, P, D}, rng), random_buffer({R, P, D}, rng)}};
    });
    check_trials("layernorm_modulate", [P](Rng& rng) {
      const int64_t R = odd_size(rng, 1, 3), S = 3 * odd_size(rng, 1, 3), D = odd_size(rng, 3, 7);
      GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
        return ag::layernorm_modulate(v[0], v[1], v[2], 1e-6);
      };
      return Case{fn, {random_buffer({R, S, D}, rng), random_buffer({R, P, D}, rng), random_buffer({R, P, D}, rng)}};
    });
    check_trials("gated_residual", [P](Rng& rng) {
      const int64_t R = odd_size(rng, 1, 3), S = 3 * odd_size(rng, 1, 3), D = odd_size(rng, 3, 7);
      GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::gated_residual(v[0], v[1], v[2]); };
      return Case{fn, {random_buffer({R, S, D}, rng), random_buffer({R, P, D}, rng), random_buffer({R, S, D}, rng)}};
    });
  }
}

TEST(gradcheck, Attention) {
  // Cross-attention with a key mask (one batch entirely masked) and self-attention with a block mask.
  check_trials("attention masked", [](Rng& rng) {
    const int64_t B = 3, Tq = odd_size(rng, 3, 5), Tk = odd_size(rng, 5, 7), H = 3, D = H * 3;
    auto mask = random_mask({B, Tk}, rng, 0.6);
    for (int64_t j = 0; j < Tk; ++j) mask->values()[2 * Tk + j] = 0.0;  // batch 2 sees no key
    mask->values()[0] = 1.0;
    GraphFn fn = [mask, H](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      ag::AttentionOptions opt;
      opt.heads = int(H);
      return ag::attention(v[0], v[1], v[2], mask->view(), opt);
    };
    return Case{fn, {random_buffer({B, Tq, D}, rng), random_buffer({B, Tk, D}, rng), random_buffer({B, Tk, D}, rng)}};
  });
  check_trials("attention block-diagonal", [](Rng& rng) {
    const int64_t B = 2, G = 3, T = 3 * G, H = 2, D = H * odd_size(rng, 3, 5);
    auto mask = random_mask({B, T}, rng, 0.7);
    GraphFn fn = [mask, H, G](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      ag::AttentionOptions opt;
      opt.heads = int(H);
      opt.q_group = opt.k_group = G;
      return ag::attention(v[0], v[0], v[1], mask->view(), opt);  // q = k: gradients from both roles add
    };
    return Case{fn, {random_buffer({B, T, D}, rng), random_buffer({B, T, D}, rng)}};
  });
}

TEST(gradcheck, Losses) {
  check_trials("l1 weighted", [](Rng& rng) {
    const int64_t A = odd_size(rng, 3, 5), C = odd_size(rng, 3, 5);
    auto target = std::make_shared<Buffer<Dbl>>(random_buffer({A, C}, rng));
    auto weight = random_mask({A, 1}, rng, 0.6);
    weight->values()[0] = 1.0;
    GraphFn fn = [target, weight](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      return ag::l1_loss(v[0], target->view(), weight->view());
    };
    return Case{fn, {random_buffer({A, C}, rng)}};
  });
  check_trials("mse", [](Rng& rng) {
    auto target = std::make_shared<Buffer<Dbl>>(random_buffer({5, 7}, rng));
    GraphFn fn = [target](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::mse_loss(v[0], target->view()); };
    return Case{fn, {random_buffer({5, 7}, rng)}};
  });
  check_trials("bce_with_logits", [](Rng& rng) {
    auto target = random_mask({3, 7}, rng, 0.3);
    GraphFn fn = [target](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) {
      return ag::bce_with_logits(v[0], target->view());
    };
    return Case{fn, {random_buffer({3, 7}, rng, -4, 4)}};
  });
  check_trials("dropout", [](Rng& rng) {
    GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::dropout(v[0], 0.3, 99); };
    return Case{fn, {random_buffer({odd_size(rng, 3, 5), 9}, rng)}};
  });
  for (const auto approx : {ag::GeluApprox::Erf, ag::GeluApprox::Tanh})
    check_trials(approx == ag::GeluApprox::Erf ? "gelu_dropout erf" : "gelu_dropout tanh", [approx](Rng& rng) {
      GraphFn fn = [approx](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return ag::gelu_dropout(v[0], approx, 0.3, 99); };
      return Case{fn, {random_buffer({odd_size(rng, 3, 5), 9}, rng, -3, 3)}};
    });
}

// The harness must catch a wrong backward: an op computing x^2 whose backward claims 2x + 0.01.
namespace {
void bad_square_backward(Tape<Dbl>& tape, ag::Node<Dbl>& n) {
  const Tensor<Dbl>& x = tape.input_value(n, 0);
  Tensor<Dbl> gx = tape.input_grad(n, 0);
  for (int64_t i = 0; i < x.numel(); ++i) gx[i] += n.grad[i] * (2 * x[i] + 0.01);
}
Var<Dbl> bad_square(Var<Dbl> x) {
  Tensor<Dbl> out = x.tape()->alloc(x.shape());
  for (int64_t i = 0; i < out.numel(); ++i) out[i] = x.value()[i] * x.value()[i];
  return x.tape()->record("bad_square", out, {x}, bad_square_backward);
}
}  // namespace

TEST(gradcheck, HarnessCatchesWrongBackward) {
  Rng rng(5);
  GraphFn fn = [](Tape<Dbl>&, const std::vector<Var<Dbl>>& v) { return bad_square(v[0]); };
  GradCheckResult r = gradcheck(fn, {random_buffer({3, 5}, rng)});
  EXPECT_FALSE(r.ok);
  EXPECT_GT(r.max_error, 0.0);
}
