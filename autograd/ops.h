// Every differentiable op of the engine. Each is a forward function that computes its output, and
// records a node whose backward function (defined beside it in ops_*.cpp) accumulates the gradients
// of its inputs. Shapes are row-major; "[.., K]" means any leading dimensions.
// Bad shapes or arguments throw tddm::Error naming the op and the shapes involved.
#pragma once
#include <cstdint>
#include <vector>

#include "autograd/tape.h"

namespace tddm::ag {

// ---- linear algebra (ops_linear.cpp) ----
// y = x W^T + b: x [.., K], W [N, K], b [N] (optional) -> [.., N]
template <class T> Var<T> linear(Var<T> x, Var<T> W, Var<T> b = {});
// Batched matmul: a [B.., M, K] x b [B.., K, N] -> [B.., M, N]; b may be 2-D [K, N] (shared).
// transpose_b: b given as [B.., N, K] (or [N, K]).
template <class T> Var<T> matmul(Var<T> a, Var<T> b, bool transpose_b = false);

// ---- elementwise (ops_elementwise.cpp) ----
// Binary ops broadcast like NumPy (dimensions aligned from the right, size-1 dims stretch).
template <class T> Var<T> add(Var<T> a, Var<T> b);
template <class T> Var<T> sub(Var<T> a, Var<T> b);
template <class T> Var<T> mul(Var<T> a, Var<T> b);
template <class T> Var<T> div(Var<T> a, Var<T> b);
template <class T> Var<T> scale(Var<T> a, double s);       // a * s
template <class T> Var<T> add_scalar(Var<T> a, double s);  // a + s
enum class GeluApprox { Erf, Tanh };
template <class T> Var<T> gelu(Var<T> x, GeluApprox approx = GeluApprox::Tanh);
template <class T> Var<T> silu(Var<T> x);
template <class T> Var<T> relu(Var<T> x);
template <class T> Var<T> exp(Var<T> x);
template <class T> Var<T> log(Var<T> x);
template <class T> Var<T> sigmoid(Var<T> x);
template <class T> Var<T> tanh(Var<T> x);

// ---- reductions and softmax (ops_reduce.cpp) ----
template <class T> Var<T> sum(Var<T> x, int axis, bool keepdim = false);
template <class T> Var<T> mean(Var<T> x, int axis, bool keepdim = false);
template <class T> Var<T> sum_all(Var<T> x);   // -> [1]
template <class T> Var<T> mean_all(Var<T> x);  // -> [1]
template <class T> Var<T> softmax(Var<T> x, int axis = -1);

// ---- shapes (ops_shape.cpp) ----
template <class T> Var<T> reshape(Var<T> x, Shape shape);  // a view: no copy
template <class T> Var<T> permute(Var<T> x, const std::vector<int>& perm);
template <class T> Var<T> transpose(Var<T> x, int axis0, int axis1);
template <class T> Var<T> concat(const std::vector<Var<T>>& xs, int axis);
template <class T> Var<T> slice(Var<T> x, int axis, int64_t start, int64_t length);
template <class T> std::vector<Var<T>> split(Var<T> x, const std::vector<int64_t>& sizes, int axis);
// x [P.., n, R..] with P.. = x.shape[:axis]; index [P.., k] (row-major, values in [0, n))
// -> [P.., k, R..]: out[p, j, r] = x[p, index[p, j], r].
template <class T> Var<T> gather(Var<T> x, int axis, const std::vector<int64_t>& index, int64_t k);
// x [K, R..], rows [K] distinct in [0, n) -> [n, R..] zeros with out[rows[k]] = x[k] (padding
// slots that were skipped stay zero).
template <class T> Var<T> scatter_rows(Var<T> x, const std::vector<int64_t>& rows, int64_t n);
// Where mask != 0 (mask broadcasts to x, a constant), the output is `value`, else x.
template <class T> Var<T> masked_fill(Var<T> x, const Tensor<T>& mask, double value);

// ---- normalization and modulation (ops_norm.cpp) ----
// LayerNorm over the last dim; gamma, beta [D] optional (no affine when both are empty).
template <class T> Var<T> layernorm(Var<T> x, Var<T> gamma, Var<T> beta, double eps);
// Token-group modulation used by adaLN. x [R, S, D]; shift, scale [R, P, D] with S % P == 0:
// token s of row r uses parameter row p = s / (S / P).  out = x * (1 + scale) + shift.
template <class T> Var<T> modulate(Var<T> x, Var<T> shift, Var<T> scale);
// Fused LayerNorm without affine followed by modulate (one pass, x_hat recomputed in backward).
template <class T> Var<T> layernorm_modulate(Var<T> x, Var<T> shift, Var<T> scale, double eps);
// Gated residual: x + gate * y, gate [R, P, D] broadcast over token groups as in modulate.
template <class T> Var<T> gated_residual(Var<T> x, Var<T> gate, Var<T> y);

// ---- attention (ops_attention.cpp) ----
struct AttentionOptions {
  int heads = 1;
  // Block-diagonal mask: query token i may see key token j only if i / q_group == j / k_group
  // (0 = no block mask).
  int64_t q_group = 0, k_group = 0;
};
// Fused multi-head scaled dot-product attention. q [B, Tq, D], k and v [B, Tk, D], D = heads * dh;
// key_mask [B, Tk] (constant; nonzero = attend) or empty. -> [B, Tq, D]. A query that can see no key
// returns zeros. The backward uses the O(T) softmax backward dS = P * (dP - rowsum(dP * P)).
template <class T> Var<T> attention(Var<T> q, Var<T> k, Var<T> v, const Tensor<T>& key_mask, AttentionOptions opt);

// ---- losses and embeddings (ops_loss.cpp) ----
// Means over all elements, or over elements whose weight is nonzero times weight (weights broadcast
// to pred, a constant): sum(w * |p - t|) / sum(w).
template <class T> Var<T> l1_loss(Var<T> pred, const Tensor<T>& target, const Tensor<T>& weight = {});
template <class T> Var<T> mse_loss(Var<T> pred, const Tensor<T>& target, const Tensor<T>& weight = {});
template <class T> Var<T> bce_with_logits(Var<T> logits, const Tensor<T>& target, const Tensor<T>& weight = {});
// Sinusoidal embedding of t [N] -> [N, dim]: cos(t * f_i) for the first half, then sin; f_i =
// exp(-log(max_period) * i / half). Not differentiable in t (t is data).
template <class T> Var<T> timestep_embedding(Tape<T>& tape, const std::vector<T>& t, int dim, double max_period = 1e4);
// Inverted dropout with keep-mask drawn from the seed stream; identity when p == 0.
template <class T> Var<T> dropout(Var<T> x, double p, uint64_t seed);
// dropout(gelu(x, approx), p, seed) in one op, with the same mask (the MLP's activation and dropout).
template <class T> Var<T> gelu_dropout(Var<T> x, GeluApprox approx, double p, uint64_t seed);

// ---- feature ops: data, no gradient (ops_features.cpp) ----
// x [P.., R..], P.. = x.shape[:first_axis] -> [P..]: 1 where any trailing element is nonzero, else 0.
template <class T> Var<T> nonzero_any(Var<T> x, int first_axis);
// (dx, dy) [.., 2] -> (cos h, sin h) [.., 2], h = atan2(dy, dx).
template <class T> Var<T> heading_unit(Var<T> x);
// The sinusoidal embedding above of t [N] scaled by time_scale, with t a node (a graph input).
template <class T> Var<T> timestep_embedding(Var<T> t, int dim, double max_period, double time_scale);

}  // namespace tddm::ag
