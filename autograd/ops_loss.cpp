// Losses (L1, MSE, BCE with logits), the sinusoidal timestep embedding, dropout and GELU + dropout.
#include <cmath>

#include "autograd/broadcast.h"
#include "autograd/gelu.h"
#include "autograd/kernels.h"
#include "autograd/ops.h"

namespace tddm::ag {

// ----------------------------------------------------------------------------------------------
// Elementwise losses reduced to a scalar: loss = sum_i w_i l(p_i, t_i) / sum_i w_i  (w = 1 when no
// weight), so masked elements (w = 0) neither count nor receive gradient.
//   dp_i += dloss * w_i * l'(p_i, t_i) / sum w
// saved[0] = target, saved[1] = weight (optional); farg[0] = 1 / sum w

namespace {
struct L1 {
  template <class T> static T f(T p, T t) { return std::abs(p - t); }
  template <class T> static T df(T p, T t) { return p > t ? T(1) : (p < t ? T(-1) : T(0)); }
};
struct Mse {
  template <class T> static T f(T p, T t) { return (p - t) * (p - t); }
  template <class T> static T df(T p, T t) { return T(2) * (p - t); }
};
struct BceLogits {  // stable: max(x, 0) - x t + log(1 + exp(-|x|))
  template <class T> static T f(T x, T t) { return std::max(x, T(0)) - x * t + std::log1p(std::exp(-std::abs(x))); }
  template <class T> static T df(T x, T t) {
    const T s = x >= T(0) ? T(1) / (T(1) + std::exp(-x)) : std::exp(x) / (T(1) + std::exp(x));
    return s - t;
  }
};

// Weight of element i (1 without weights).
template <class T>
struct Weights {
  const T* w = nullptr;
  Broadcast bc;
  Weights(const Shape& pred, const Tensor<T>& weight, const char* op)
      : w(weight.empty() ? nullptr : weight.data()), bc(pred, weight.empty() ? pred : weight.shape(), op) {
    TDDM_CHECK(bc.out == pred, op, ": weight ", weight.shape().str(), " does not broadcast to ", pred.str());
  }
};
}  // namespace

template <class T, class L>
static void loss_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& p = tape.input_value(n, 0);
  const Tensor<T>& t = n.saved[0];
  const Weights<T> w(p.shape(), n.saved[1], n.op);
  const T c = n.grad[0] * T(n.farg[0]);
  T* gp = tape.input_grad(n, 0).data();
  for_each_broadcast(w.bc, true, [&](int64_t i, int64_t, int64_t iw) {
    const T wi = w.w ? w.w[iw] : T(1);
    if (wi != T(0)) gp[i] += c * wi * L::template df<T>(p[i], t[i]);
  });
}

template <class T, class L>
static Var<T> reduced_loss(const char* name, Var<T> pred, const Tensor<T>& target, const Tensor<T>& weight) {
  TDDM_CHECK(target.shape() == pred.shape(), name, ": target ", target.shape().str(), " vs prediction ",
             pred.shape().str());
  const Weights<T> w(pred.shape(), weight, name);
  Tape<T>& tape = *pred.tape();
  const int64_t N = pred.value().numel();
  // [sum w l, sum w] per element, reduced in fixed chunks (thread-count exact).
  Tensor<T> terms = tape.alloc(Shape{N, 2});
  const T* p = pred.value().data();
  for_each_broadcast(w.bc, true, [&](int64_t i, int64_t, int64_t iw) {
    const T wi = w.w ? w.w[iw] : T(1);
    terms[2 * i] = wi != T(0) ? wi * L::template f<T>(p[i], target[i]) : T(0);
    terms[2 * i + 1] = wi;
  });
  T sums[2] = {0, 0};
  column_sum_accumulate(terms.data(), N, 2, sums);
  Tensor<T> out = tape.alloc(Shape{1});
  const T inv = sums[1] > T(0) ? T(1) / sums[1] : T(0);
  out[0] = sums[0] * inv;
  Var<T> y = tape.record(name, out, {pred}, loss_backward<T, L>);
  Node<T>& nd = tape.node(y);
  nd.saved[0] = target;
  nd.saved[1] = weight;
  nd.farg[0] = double(inv);
  return y;
}

template <class T> Var<T> l1_loss(Var<T> p, const Tensor<T>& t, const Tensor<T>& w) { return reduced_loss<T, L1>("l1_loss", p, t, w); }
template <class T> Var<T> mse_loss(Var<T> p, const Tensor<T>& t, const Tensor<T>& w) { return reduced_loss<T, Mse>("mse_loss", p, t, w); }
template <class T> Var<T> bce_with_logits(Var<T> x, const Tensor<T>& t, const Tensor<T>& w) {
  return reduced_loss<T, BceLogits>("bce_with_logits", x, t, w);
}

// ----------------------------------------------------------------------------------------------
// timestep_embedding: t [N] -> [N, dim]; out[n, i] = cos(t_n f_i) (i < half), sin(t_n f_{i-half})
// (i >= half), f_i = exp(-ln(max_period) i / half); an odd dim leaves a zero last column.
// A constant: the timestep is data, not a parameter.

template <class T>
Var<T> timestep_embedding(Tape<T>& tape, const std::vector<T>& t, int dim, double max_period) {
  TDDM_CHECK(dim >= 2, "timestep_embedding: dim ", dim, " < 2");
  const int64_t N = int64_t(t.size()), half = dim / 2;
  Tensor<T> out = tape.alloc_zeroed(Shape{N, dim});
  for (int64_t n = 0; n < N; ++n)
    for (int64_t i = 0; i < half; ++i) {
      const double f = std::exp(-std::log(max_period) * double(i) / double(half));
      const double arg = double(t[n]) * f;
      out[n * dim + i] = T(std::cos(arg));
      out[n * dim + half + i] = T(std::sin(arg));
    }
  return tape.constant(out);
}

// ----------------------------------------------------------------------------------------------
// dropout: y = x * m / (1 - p), m_i = [hash(seed, i) >= p 2^32];  dx += dy * m / (1 - p)
// The keep-mask is a counter-based hash of (seed, element index): no mask is stored (backward
// recomputes it), it vectorizes, and it is the same whatever the thread count.
// iarg[0] = seed, iarg[1] = threshold; farg[0] = 1 / (1 - p)

namespace {
// A 32-bit integer hash with good avalanche (two multiply-xorshift rounds).
inline uint32_t mix32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}
// scale where element i is kept, else 0. Branch-free (the unsigned compare as a signed one on
// offset values) so that the loops vectorize.
template <class T>
inline T keep_scale(uint64_t seed, int64_t i, uint32_t threshold, T scale) {
  const uint32_t h = mix32(mix32(uint32_t(i) ^ uint32_t(seed)) ^ uint32_t(seed >> 32));
  const int32_t kept = int32_t(h ^ 0x80000000u) >= int32_t(threshold ^ 0x80000000u);
  return scale * T(kept);
}
// out[i] (+)= x[i] * keep_scale(i) over [begin, end). Arguments by value: a float store through `out`
// could otherwise alias a captured scale and stop the loop from vectorizing.
template <class T, bool Accumulate>
void dropout_kernel(const T* x, T* out, int64_t begin, int64_t end, uint64_t seed, uint32_t thr, T scale) {
  for (int64_t i = begin; i < end; ++i) {
    if constexpr (Accumulate) out[i] += x[i] * keep_scale(seed, i, thr, scale);
    else out[i] = x[i] * keep_scale(seed, i, thr, scale);
  }
}

// body(begin, end) over [0, n) in chunks of 16384, in parallel.
template <class F>
void for_chunks(int64_t n, F&& body) {
  constexpr int64_t kChunk = 16384;
  parallel_for((n + kChunk - 1) / kChunk, kChunk, [&](int64_t c) { body(c * kChunk, std::min(n, (c + 1) * kChunk)); });
}
}  // namespace

// ----------------------------------------------------------------------------------------------
// gelu_dropout: y = gelu(x) * m / (1 - p), the MLP's activation and the dropout after it in one pass
//   d = gelu'(x) * m / (1 - p) is saved in the forward, so the backward is dx += dy * d: no erf, exp
//   or mask hash again, and no gelu output and gradient between two ops. GELU's formulas are gelu()'s
//   (autograd/gelu.h) and the mask is dropout()'s, so the forward gives dropout(gelu(x))'s bits.
// saved[0] = d; iarg[0] = seed, iarg[1] = threshold, iarg[2] = 1 for tanh; farg[0] = 1 / (1 - p)

namespace {
template <class T>
void gelu_dropout_chunk(const T* x, T* y, T* d, int64_t begin, int64_t end, bool tanh_form, uint64_t seed, uint32_t thr,
                        T scale) {
  constexpr int64_t kPiece = 1024;
  alignas(64) T mask[kPiece];
  using A = Eigen::Array<T, Eigen::Dynamic, 1>;
  for (int64_t b = begin; b < end; b += kPiece) {
    const int64_t len = std::min(kPiece, end - b);
    for (int64_t i = 0; i < len; ++i) mask[i] = keep_scale(seed, b + i, thr, scale);
    const Eigen::Map<const A> xa(x + b, len), m(mask, len);
    Eigen::Map<A> ya(y + b, len), da(d + b, len);
    if (tanh_form) {
      const A th = gelu_form::tanh_arg(xa).tanh();
      ya = gelu_form::tanh_value(xa, th) * m;
      da = gelu_form::tanh_slope(xa, th) * m;
    } else {
      const A e = gelu_form::erf_arg(xa).erf();
      ya = gelu_form::erf_value(xa, e) * m;
      da = gelu_form::erf_slope(xa, e) * m;
    }
  }
}
}  // namespace

template <class T>
static void gelu_dropout_backward(Tape<T>& tape, Node<T>& n) {
  const T* g = n.grad.data();
  const T* d = n.saved[0].data();
  T* gx = tape.input_grad(n, 0).data();
  for_chunks(n.value.numel(), [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) gx[i] += g[i] * d[i];
  });
}

template <class T>
Var<T> gelu_dropout(Var<T> x, GeluApprox approx, double p, uint64_t seed) {
  TDDM_CHECK(p >= 0 && p < 1, "gelu_dropout: probability ", p, " not in [0, 1)");
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape()), deriv = tape.alloc(x.shape());
  const uint32_t thr = uint32_t(std::min(4294967295.0, p * 4294967296.0));
  const T scale = T(1.0 / (1.0 - p));
  const bool tanh_form = approx == GeluApprox::Tanh;
  const T* xv = x.value().data();
  for_chunks(out.numel(), [&](int64_t begin, int64_t end) {
    gelu_dropout_chunk<T>(xv, out.data(), deriv.data(), begin, end, tanh_form, seed, thr, scale);
  });
  Var<T> y = tape.record("gelu_dropout", out, {x}, gelu_dropout_backward<T>);
  Node<T>& nd = tape.node(y);
  nd.saved[0] = deriv;
  nd.iarg[0] = int64_t(seed);
  nd.iarg[1] = int64_t(thr);
  nd.iarg[2] = tanh_form ? 1 : 0;
  nd.farg[0] = double(scale);
  return y;
}

template <class T>
static void dropout_backward(Tape<T>& tape, Node<T>& n) {
  const uint64_t seed = uint64_t(n.iarg[0]);
  const uint32_t thr = uint32_t(n.iarg[1]);
  const T scale = T(n.farg[0]);
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  for_chunks(n.value.numel(), [&](int64_t begin, int64_t end) { dropout_kernel<T, true>(g, gx, begin, end, seed, thr, scale); });
}

template <class T>
Var<T> dropout(Var<T> x, double p, uint64_t seed) {
  TDDM_CHECK(p >= 0 && p < 1, "dropout: probability ", p, " not in [0, 1)");
  if (p == 0) return x;
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape());
  const uint32_t thr = uint32_t(std::min(4294967295.0, p * 4294967296.0));
  const T scale = T(1.0 / (1.0 - p));
  const T* xv = x.value().data();
  T* o = out.data();
  for_chunks(out.numel(), [&](int64_t begin, int64_t end) { dropout_kernel<T, false>(xv, o, begin, end, seed, thr, scale); });
  Var<T> y = tape.record("dropout", out, {x}, dropout_backward<T>);
  Node<T>& nd = tape.node(y);
  nd.iarg[0] = int64_t(seed);
  nd.iarg[1] = int64_t(thr);
  nd.farg[0] = double(scale);
  return y;
}

#define TDDM_INSTANTIATE(T)                                                                   \
  template Var<T> l1_loss(Var<T>, const Tensor<T>&, const Tensor<T>&);                        \
  template Var<T> mse_loss(Var<T>, const Tensor<T>&, const Tensor<T>&);                       \
  template Var<T> bce_with_logits(Var<T>, const Tensor<T>&, const Tensor<T>&);                \
  template Var<T> timestep_embedding(Tape<T>&, const std::vector<T>&, int, double);           \
  template Var<T> dropout(Var<T>, double, uint64_t);                                          \
  template Var<T> gelu_dropout(Var<T>, GeluApprox, double, uint64_t);
TDDM_INSTANTIATE(float)
TDDM_INSTANTIATE(double)
#undef TDDM_INSTANTIATE

}  // namespace tddm::ag
