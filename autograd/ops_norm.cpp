// LayerNorm and the adaLN family: modulate, fused LayerNorm + modulate, gated residual.
#include <cmath>

#include "autograd/kernels.h"
#include "autograd/ops.h"

namespace tddm::ag {

// ----------------------------------------------------------------------------------------------
// layernorm: x [R, D] (leading dims folded into R), gamma, beta [D] optional -> y [R, D]
//   mean_r, rstd_r = 1 / sqrt(var_r + eps); xhat = (x - mean) rstd; y = xhat * gamma + beta
//   dxhat = dy * gamma
//   dx += rstd * (dxhat - mean_D(dxhat) - xhat * mean_D(dxhat * xhat))
//   dgamma += sum_R dy * xhat;  dbeta += sum_R dy     (fixed-chunk reduction: thread-count exact)
// saved: [0] mean [R], [1] rstd [R]; iarg[0] = has gamma, iarg[1] = has beta

namespace {
template <class T>
using RowArr = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;
template <class T>
using RowArrMut = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;

// Mean and 1 / sqrt(var + eps) of one row (vectorized; the order is fixed per row).
template <class T>
void row_stats(const T* x, int64_t D, double eps, T& mean, T& rstd) {
  const RowArr<T> r(x, D);
  mean = r.mean();
  rstd = T(1) / std::sqrt((r - mean).square().mean() + T(eps));
}

// dx for a normalized row given dxhat (already multiplied by gamma or (1 + scale)).
template <class T>
void layernorm_row_dx(const T* x, const T* dxhat, T mean, T rstd, int64_t D, T* dx) {
  const RowArr<T> xr(x, D), dh(dxhat, D);
  const auto xhat = (xr - mean) * rstd;
  const T s1 = dh.mean(), s2 = (dh * xhat).mean();
  RowArrMut<T>(dx, D) += rstd * (dh - s1 - xhat * s2);
}
}  // namespace

template <class T>
static void layernorm_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& x = tape.input_value(n, 0);
  const bool has_g = n.iarg[0], has_b = n.iarg[1];
  const int64_t R = x.shape().rows(), D = x.shape().last();
  const T* xv = x.data();
  const T* g = n.grad.data();
  const T* mean = n.saved[0].data();
  const T* rstd = n.saved[1].data();
  const T* gamma = has_g ? tape.input_value(n, 1).data() : nullptr;
  if (tape.input_needs_grad(n, 0)) {
    T* gx = tape.input_grad(n, 0).data();
    Tensor<T> scratch = tape.alloc(Shape{R, D});  // dxhat per row
    parallel_for(R, 8 * D, [&](int64_t r) {
      T* dxhat = scratch.data() + r * D;
      for (int64_t j = 0; j < D; ++j) dxhat[j] = g[r * D + j] * (gamma ? gamma[j] : T(1));
      layernorm_row_dx(xv + r * D, dxhat, mean[r], rstd[r], D, gx + r * D);
    });
  }
  const int gi = 1, bi = has_g ? 2 : 1;
  const bool want_g = has_g && tape.input_needs_grad(n, gi), want_b = has_b && tape.input_needs_grad(n, bi);
  if (want_g || want_b) {
    // One deterministic pass over rows accumulating [dgamma | dbeta].
    Tensor<T> acc = tape.alloc_zeroed(Shape{2 * D});
    chunked_column_reduce<T>(R, 2 * D, acc.data(), [&](int64_t r, T* a) {
      const T* xr = xv + r * D;
      const T* gr = g + r * D;
      for (int64_t j = 0; j < D; ++j) {
        a[j] += gr[j] * (xr[j] - mean[r]) * rstd[r];
        a[D + j] += gr[j];
      }
    });
    if (want_g) {
      T* dg = tape.input_grad(n, gi).data();
      for (int64_t j = 0; j < D; ++j) dg[j] += acc[j];
    }
    if (want_b) {
      T* db = tape.input_grad(n, bi).data();
      for (int64_t j = 0; j < D; ++j) db[j] += acc[D + j];
    }
  }
}

template <class T>
Var<T> layernorm(Var<T> x, Var<T> gamma, Var<T> beta, double eps) {
  Tape<T>& tape = *x.tape();
  const int64_t R = x.shape().rows(), D = x.shape().last();
  if (gamma.valid()) TDDM_CHECK(gamma.ndim() == 1 && gamma.dim(0) == D, "layernorm: gamma ", gamma.shape().str(), " for x ", x.shape().str());
  if (beta.valid()) TDDM_CHECK(beta.ndim() == 1 && beta.dim(0) == D, "layernorm: beta ", beta.shape().str(), " for x ", x.shape().str());
  Tensor<T> out = tape.alloc(x.shape());
  Tensor<T> mean = tape.alloc(Shape{R}), rstd = tape.alloc(Shape{R});
  const T* xv = x.value().data();
  const T* gm = gamma.valid() ? gamma.value().data() : nullptr;
  const T* bt = beta.valid() ? beta.value().data() : nullptr;
  parallel_for(R, 4 * D, [&](int64_t r) {
    const T* xr = xv + r * D;
    T* yr = out.data() + r * D;
    row_stats(xr, D, eps, mean[r], rstd[r]);
    for (int64_t j = 0; j < D; ++j) {
      const T xh = (xr[j] - mean[r]) * rstd[r];
      yr[j] = xh * (gm ? gm[j] : T(1)) + (bt ? bt[j] : T(0));
    }
  });
  Var<T> ins[3] = {x};
  int n = 1;
  if (gamma.valid()) ins[n++] = gamma;
  if (beta.valid()) ins[n++] = beta;
  Var<T> y = tape.record_span("layernorm", out, ins, n, layernorm_backward<T>);
  Node<T>& nd = tape.node(y);
  nd.saved[0] = mean;
  nd.saved[1] = rstd;
  nd.iarg[0] = gamma.valid();
  nd.iarg[1] = beta.valid();
  nd.farg[0] = eps;  // read by the ONNX export
  return y;
}

// ----------------------------------------------------------------------------------------------
// Token-group parameters: x [R.., S, D] and p [R.., P, D] with S % P == 0; token s of row r uses
// parameter row (r, s / (S / P)).

namespace {
struct GroupDims {
  int64_t R, S, P, D;
};
GroupDims group_dims(const char* op, const Shape& x, const Shape& p) {
  TDDM_CHECK(x.ndim() >= 2 && p.ndim() == x.ndim() && p.last() == x.last(), op, ": x ", x.str(), " and parameters ",
             p.str(), " must be [R.., S, D] and [R.., P, D]");
  for (int i = 0; i < x.ndim() - 2; ++i)
    TDDM_CHECK(x[i] == p[i], op, ": leading dims of x ", x.str(), " and parameters ", p.str(), " differ");
  const int64_t S = x[-2], P = p[-2];
  TDDM_CHECK(P > 0 && S % P == 0, op, ": ", S, " tokens cannot be split into ", P, " groups (x ", x.str(), ", parameters ",
             p.str(), ")");
  return {x.prod(0, x.ndim() - 2), S, P, x.last()};
}
}  // namespace

// ----------------------------------------------------------------------------------------------
// modulate: y = x * (1 + scale) + shift       x [R, S, D]; shift, scale [R, P, D]
//   dx += dy * (1 + scale);  dshift[r, p] += sum_{s in p} dy;  dscale[r, p] += sum_{s in p} dy * x
// Parallel over r: each parameter row is reduced by one thread, in token order.

template <class T>
static void modulate_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& x = tape.input_value(n, 0);
  const GroupDims d = group_dims("modulate", x.shape(), tape.input_value(n, 1).shape());
  const int64_t L = d.S / d.P;
  const T* xv = x.data();
  const T* sc = tape.input_value(n, 2).data();
  const T* g = n.grad.data();
  T* gx = tape.input_needs_grad(n, 0) ? tape.input_grad(n, 0).data() : nullptr;
  T* gsh = tape.input_needs_grad(n, 1) ? tape.input_grad(n, 1).data() : nullptr;
  T* gsc = tape.input_needs_grad(n, 2) ? tape.input_grad(n, 2).data() : nullptr;
  // One pass per gradient: no branch in the inner loops, so they vectorize.
  parallel_for(d.R, d.S * d.D * 3, [&](int64_t r) {
    for (int64_t s = 0; s < d.S; ++s) {
      const int64_t pr = (r * d.P + s / L) * d.D, xr = (r * d.S + s) * d.D;
      if (gx)
        for (int64_t j = 0; j < d.D; ++j) gx[xr + j] += g[xr + j] * (T(1) + sc[pr + j]);
      if (gsh)
        for (int64_t j = 0; j < d.D; ++j) gsh[pr + j] += g[xr + j];
      if (gsc)
        for (int64_t j = 0; j < d.D; ++j) gsc[pr + j] += g[xr + j] * xv[xr + j];
    }
  });
}

template <class T>
Var<T> modulate(Var<T> x, Var<T> shift, Var<T> scale) {
  TDDM_CHECK(shift.shape() == scale.shape(), "modulate: shift ", shift.shape().str(), " and scale ", scale.shape().str(), " differ");
  const GroupDims d = group_dims("modulate", x.shape(), shift.shape());
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape());
  const int64_t L = d.S / d.P;
  const T *xv = x.value().data(), *sh = shift.value().data(), *sc = scale.value().data();
  parallel_for(d.R * d.S, d.D, [&](int64_t rs) {
    const int64_t r = rs / d.S, s = rs % d.S, pr = (r * d.P + s / L) * d.D;
    for (int64_t j = 0; j < d.D; ++j) out[rs * d.D + j] = xv[rs * d.D + j] * (T(1) + sc[pr + j]) + sh[pr + j];
  });
  return tape.record("modulate", out, {x, shift, scale}, modulate_backward<T>);
}

// ----------------------------------------------------------------------------------------------
// layernorm_modulate: y = xhat * (1 + scale) + shift, xhat = LayerNorm(x) without affine
//   dxhat = dy * (1 + scale); dx += rstd * (dxhat - mean(dxhat) - xhat * mean(dxhat * xhat))
//   dshift[r, p] += sum dy;  dscale[r, p] += sum dy * xhat
// saved: [0] mean [R * S], [1] rstd [R * S]

template <class T>
static void layernorm_modulate_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& x = tape.input_value(n, 0);
  const GroupDims d = group_dims("layernorm_modulate", x.shape(), tape.input_value(n, 1).shape());
  const int64_t L = d.S / d.P;
  const T* xv = x.data();
  const T* sc = tape.input_value(n, 2).data();
  const T* g = n.grad.data();
  const T* mean = n.saved[0].data();
  const T* rstd = n.saved[1].data();
  T* gx = tape.input_needs_grad(n, 0) ? tape.input_grad(n, 0).data() : nullptr;
  T* gsh = tape.input_needs_grad(n, 1) ? tape.input_grad(n, 1).data() : nullptr;
  T* gsc = tape.input_needs_grad(n, 2) ? tape.input_grad(n, 2).data() : nullptr;
  Tensor<T> scratch = tape.alloc(Shape{d.R, d.D});  // dxhat of the token being processed, per row r
  parallel_for(d.R, d.S * d.D * 8, [&](int64_t r) {
    T* dxhat = scratch.data() + r * d.D;
    for (int64_t s = 0; s < d.S; ++s) {
      const int64_t rs = r * d.S + s, pr = (r * d.P + s / L) * d.D, xr = rs * d.D;
      const T m = mean[rs], rd = rstd[rs];
      if (gsh)
        for (int64_t j = 0; j < d.D; ++j) gsh[pr + j] += g[xr + j];
      if (gsc)
        for (int64_t j = 0; j < d.D; ++j) gsc[pr + j] += g[xr + j] * (xv[xr + j] - m) * rd;
      if (gx) {
        for (int64_t j = 0; j < d.D; ++j) dxhat[j] = g[xr + j] * (T(1) + sc[pr + j]);
        layernorm_row_dx(xv + xr, dxhat, m, rd, d.D, gx + xr);
      }
    }
  });
}

template <class T>
Var<T> layernorm_modulate(Var<T> x, Var<T> shift, Var<T> scale, double eps) {
  TDDM_CHECK(shift.shape() == scale.shape(), "layernorm_modulate: shift ", shift.shape().str(), " and scale ",
             scale.shape().str(), " differ");
  const GroupDims d = group_dims("layernorm_modulate", x.shape(), shift.shape());
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape());
  Tensor<T> mean = tape.alloc(Shape{d.R * d.S}), rstd = tape.alloc(Shape{d.R * d.S});
  const int64_t L = d.S / d.P;
  const T *xv = x.value().data(), *sh = shift.value().data(), *sc = scale.value().data();
  parallel_for(d.R * d.S, 4 * d.D, [&](int64_t rs) {
    const int64_t r = rs / d.S, s = rs % d.S, pr = (r * d.P + s / L) * d.D;
    const T* xr = xv + rs * d.D;
    row_stats(xr, d.D, eps, mean[rs], rstd[rs]);
    for (int64_t j = 0; j < d.D; ++j) out[rs * d.D + j] = (xr[j] - mean[rs]) * rstd[rs] * (T(1) + sc[pr + j]) + sh[pr + j];
  });
  Var<T> y = tape.record("layernorm_modulate", out, {x, shift, scale}, layernorm_modulate_backward<T>);
  tape.node(y).saved[0] = mean;
  tape.node(y).saved[1] = rstd;
  tape.node(y).farg[0] = eps;  // read by the ONNX export
  return y;
}

// ----------------------------------------------------------------------------------------------
// gated_residual: out = x + gate * y       x, y [R, S, D]; gate [R, P, D]
//   dx += dout;  dy += dout * gate;  dgate[r, p] += sum_{s in p} dout * y

template <class T>
static void gated_residual_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& yv = tape.input_value(n, 2);
  const GroupDims d = group_dims("gated_residual", yv.shape(), tape.input_value(n, 1).shape());
  const int64_t L = d.S / d.P;
  const T* gate = tape.input_value(n, 1).data();
  const T* g = n.grad.data();
  T* gx = tape.input_needs_grad(n, 0) ? tape.input_grad(n, 0).data() : nullptr;
  T* ggate = tape.input_needs_grad(n, 1) ? tape.input_grad(n, 1).data() : nullptr;
  T* gy = tape.input_needs_grad(n, 2) ? tape.input_grad(n, 2).data() : nullptr;
  parallel_for(d.R, d.S * d.D * 3, [&](int64_t r) {
    for (int64_t s = 0; s < d.S; ++s) {
      const int64_t pr = (r * d.P + s / L) * d.D, xr = (r * d.S + s) * d.D;
      if (gx)
        for (int64_t j = 0; j < d.D; ++j) gx[xr + j] += g[xr + j];
      if (gy)
        for (int64_t j = 0; j < d.D; ++j) gy[xr + j] += g[xr + j] * gate[pr + j];
      if (ggate)
        for (int64_t j = 0; j < d.D; ++j) ggate[pr + j] += g[xr + j] * yv[xr + j];
    }
  });
}

template <class T>
Var<T> gated_residual(Var<T> x, Var<T> gate, Var<T> y) {
  TDDM_CHECK(x.shape() == y.shape(), "gated_residual: x ", x.shape().str(), " and y ", y.shape().str(), " differ");
  const GroupDims d = group_dims("gated_residual", x.shape(), gate.shape());
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape());
  const int64_t L = d.S / d.P;
  const T *xv = x.value().data(), *gv = gate.value().data(), *yv = y.value().data();
  parallel_for(d.R * d.S, d.D, [&](int64_t rs) {
    const int64_t r = rs / d.S, s = rs % d.S, pr = (r * d.P + s / L) * d.D;
    for (int64_t j = 0; j < d.D; ++j) out[rs * d.D + j] = xv[rs * d.D + j] + gv[pr + j] * yv[rs * d.D + j];
  });
  return tape.record("gated_residual", out, {x, gate, y}, gated_residual_backward<T>);
}

#define TDDM_INSTANTIATE(T)                                              \
  template Var<T> layernorm(Var<T>, Var<T>, Var<T>, double);             \
  template Var<T> modulate(Var<T>, Var<T>, Var<T>);                      \
  template Var<T> layernorm_modulate(Var<T>, Var<T>, Var<T>, double);    \
  template Var<T> gated_residual(Var<T>, Var<T>, Var<T>);
TDDM_INSTANTIATE(float)
TDDM_INSTANTIATE(double)
#undef TDDM_INSTANTIATE

}  // namespace tddm::ag
