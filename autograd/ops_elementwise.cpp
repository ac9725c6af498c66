// Elementwise ops: NumPy-broadcasting binary arithmetic, scalar ops and activations.
#include <unsupported/Eigen/SpecialFunctions>

#include <cmath>

#include "autograd/broadcast.h"
#include "autograd/gelu.h"
#include "autograd/kernels.h"
#include "autograd/ops.h"

namespace tddm::ag {

namespace {

// Binary ops as (forward, d/da, d/db) triples.
struct AddOp {
  template <class T> static T f(T a, T b) { return a + b; }
  template <class T> static T da(T, T) { return T(1); }
  template <class T> static T db(T, T) { return T(1); }
};
struct SubOp {
  template <class T> static T f(T a, T b) { return a - b; }
  template <class T> static T da(T, T) { return T(1); }
  template <class T> static T db(T, T) { return T(-1); }
};
struct MulOp {
  template <class T> static T f(T a, T b) { return a * b; }
  template <class T> static T da(T, T b) { return b; }
  template <class T> static T db(T a, T) { return a; }
};
struct DivOp {
  template <class T> static T f(T a, T b) { return a / b; }
  template <class T> static T da(T, T b) { return T(1) / b; }
  template <class T> static T db(T a, T b) { return -a / (b * b); }
};

}  // namespace

// True if s equals the trailing dims of out (ignoring leading size-1 dims of s).
static bool trailing(const Shape& s, const Shape& out) {
  int k = s.ndim();
  while (k > 0 && s[s.ndim() - k] == 1) --k;  // drop leading ones
  if (k > out.ndim()) return false;
  for (int i = 1; i <= k; ++i)
    if (s[s.ndim() - i] != out[out.ndim() - i]) return false;
  return true;
}

// binary: a [..], b [..] broadcast -> out [broadcast shape]
//   out = f(a, b);  da += sum over broadcast dims of dout * df/da;  likewise db.
// A broadcast input's gradient is reduced serially (rows would race); same-shape inputs in parallel.
template <class T, class Op>
static void binary_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& a = tape.input_value(n, 0);
  const Tensor<T>& b = tape.input_value(n, 1);
  const Broadcast bc(a.shape(), b.shape(), n.op);
  const T* g = n.grad.data();
  const T *av = a.data(), *bv = b.data();
  const int64_t N = n.value.numel();
  T* ga = tape.input_needs_grad(n, 0) ? tape.input_grad(n, 0).data() : nullptr;
  T* gb = tape.input_needs_grad(n, 1) ? tape.input_grad(n, 1).data() : nullptr;
  if (bc.same) {  // the common case: flat loops (one per gradient, no branch inside: they vectorize)
    if (ga) parallel_for(N, 2, [&](int64_t i) { ga[i] += g[i] * Op::template da<T>(av[i], bv[i]); });
    if (gb) parallel_for(N, 2, [&](int64_t i) { gb[i] += g[i] * Op::template db<T>(av[i], bv[i]); });
    return;
  }
  if (ga) {
    for_each_broadcast(bc, a.numel() == N, [&](int64_t o, int64_t ia, int64_t ib) {
      ga[ia] += g[o] * Op::template da<T>(av[ia], bv[ib]);
    });
  }
  if (gb) {
    const int64_t nb = b.numel();
    if (a.numel() == N && nb > 0 && N % nb == 0 && trailing(b.shape(), bc.out)) {
      // b repeats over leading rows (a bias): a deterministic column reduction.
      chunked_column_reduce<T>(N / nb, nb, gb, [&](int64_t r, T* acc) {
        for (int64_t j = 0; j < nb; ++j) acc[j] += g[r * nb + j] * Op::template db<T>(av[r * nb + j], bv[j]);
      });
    } else {
      for_each_broadcast(bc, b.numel() == N, [&](int64_t o, int64_t ia, int64_t ib) {
        gb[ib] += g[o] * Op::template db<T>(av[ia], bv[ib]);
      });
    }
  }
}

template <class T, class Op>
static Var<T> binary(const char* name, Var<T> a, Var<T> b) {
  TDDM_CHECK(a.tape() == b.tape(), name, ": inputs on different tapes");
  Tape<T>& tape = *a.tape();
  const Broadcast bc(a.shape(), b.shape(), name);
  Tensor<T> out = tape.alloc(bc.out);
  const T *av = a.value().data(), *bv = b.value().data();
  T* o = out.data();
  if (bc.same) {
    parallel_for(out.numel(), 1, [&](int64_t i) { o[i] = Op::template f<T>(av[i], bv[i]); });
  } else {
    for_each_broadcast(bc, true, [&](int64_t i, int64_t ia, int64_t ib) { o[i] = Op::template f<T>(av[ia], bv[ib]); });
  }
  return tape.record(name, out, {a, b}, binary_backward<T, Op>);
}

template <class T> Var<T> add(Var<T> a, Var<T> b) { return binary<T, AddOp>("add", a, b); }
template <class T> Var<T> sub(Var<T> a, Var<T> b) { return binary<T, SubOp>("sub", a, b); }
template <class T> Var<T> mul(Var<T> a, Var<T> b) { return binary<T, MulOp>("mul", a, b); }
template <class T> Var<T> div(Var<T> a, Var<T> b) { return binary<T, DivOp>("div", a, b); }

// ----------------------------------------------------------------------------------------------
// Unary ops: out = f(x); dx += dout * f'(x, out). Each op is a struct with f (an Eigen array
// expression: erf, exp and tanh run as SIMD kernels) and acc (adds dout * f' into dx; any evaluated
// temporaries live inside it), applied chunk by chunk in parallel.

namespace {

template <class T>
using Arr = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;

struct ScaleOp {  // s = farg[0]
  template <class A> static auto f(const A& x, double s) { return x * typename A::Scalar(s); }
  template <class A, class O> static void acc(O& gx, const A& g, const A&, const A&, double s) { gx += g * typename A::Scalar(s); }
};
struct AddScalarOp {
  template <class A> static auto f(const A& x, double s) { return x + typename A::Scalar(s); }
  template <class A, class O> static void acc(O& gx, const A& g, const A&, const A&, double) { gx += g; }
};
// GELU, tanh form and exact form (autograd/gelu.h).
struct GeluTanhOp {
  template <class A> static auto f(const A& x, double) { return gelu_form::tanh_value(x, gelu_form::tanh_arg(x).tanh()); }
  template <class A, class O> static void acc(O& gx, const A& g, const A& x, const A&, double) {
    const Eigen::Array<typename A::Scalar, Eigen::Dynamic, 1> th = gelu_form::tanh_arg(x).tanh();
    gx += g * gelu_form::tanh_slope(x, th);
  }
};
struct GeluErfOp {
  template <class A> static auto f(const A& x, double) { return gelu_form::erf_value(x, gelu_form::erf_arg(x).erf()); }
  template <class A, class O> static void acc(O& gx, const A& g, const A& x, const A&, double) {
    gx += g * gelu_form::erf_slope(x, gelu_form::erf_arg(x).erf());
  }
};
struct SiluOp {
  template <class A> static auto f(const A& x, double) { return x * x.logistic(); }
  template <class A, class O> static void acc(O& gx, const A& g, const A& x, const A&, double) {
    using T = typename A::Scalar;
    const Eigen::Array<T, Eigen::Dynamic, 1> s = x.logistic();
    gx += g * (s * (T(1) + x * (T(1) - s)));
  }
};
struct ReluOp {
  template <class A> static auto f(const A& x, double) { return x.max(typename A::Scalar(0)); }
  template <class A, class O> static void acc(O& gx, const A& g, const A& x, const A&, double) {
    using T = typename A::Scalar;
    gx += g * (x > T(0)).template cast<T>();
  }
};
struct ExpOp {
  template <class A> static auto f(const A& x, double) { return x.exp(); }
  template <class A, class O> static void acc(O& gx, const A& g, const A&, const A& y, double) { gx += g * y; }
};
struct LogOp {
  template <class A> static auto f(const A& x, double) { return x.log(); }
  template <class A, class O> static void acc(O& gx, const A& g, const A& x, const A&, double) { gx += g / x; }
};
struct SigmoidOp {
  template <class A> static auto f(const A& x, double) { return x.logistic(); }
  template <class A, class O> static void acc(O& gx, const A& g, const A&, const A& y, double) { gx += g * y * (typename A::Scalar(1) - y); }
};
struct TanhOp {
  template <class A> static auto f(const A& x, double) { return x.tanh(); }
  template <class A, class O> static void acc(O& gx, const A& g, const A&, const A& y, double) { gx += g * (typename A::Scalar(1) - y * y); }
};

constexpr int64_t kChunk = 8192;

// Runs body(offset, length) over [0, n) in fixed chunks, in parallel.
template <class F>
void for_chunks(int64_t n, F&& body) {
  parallel_for((n + kChunk - 1) / kChunk, kChunk, [&](int64_t c) { body(c * kChunk, std::min(kChunk, n - c * kChunk)); });
}

}  // namespace

template <class T, class Op>
static void unary_backward(Tape<T>& tape, Node<T>& n) {
  const T* x = tape.input_value(n, 0).data();
  const T* y = n.value.data();
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  const double s = n.farg[0];
  for_chunks(n.value.numel(), [&](int64_t off, int64_t len) {
    const Arr<T> xa(x + off, len), ya(y + off, len), ga(g + off, len);
    Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>> gxa(gx + off, len);
    Op::acc(gxa, ga, xa, ya, s);
  });
}

template <class T, class Op>
static Var<T> unary(const char* name, Var<T> x, double s = 0.0) {
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape());
  const T* xv = x.value().data();
  for_chunks(out.numel(), [&](int64_t off, int64_t len) {
    Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>(out.data() + off, len) = Op::f(Arr<T>(xv + off, len), s);
  });
  Var<T> v = tape.record(name, out, {x}, unary_backward<T, Op>);
  tape.node(v).farg[0] = s;
  return v;
}

template <class T> Var<T> scale(Var<T> a, double s) { return unary<T, ScaleOp>("scale", a, s); }
template <class T> Var<T> add_scalar(Var<T> a, double s) { return unary<T, AddScalarOp>("add_scalar", a, s); }
template <class T> Var<T> gelu(Var<T> x, GeluApprox approx) {
  return approx == GeluApprox::Tanh ? unary<T, GeluTanhOp>("gelu_tanh", x) : unary<T, GeluErfOp>("gelu_erf", x);
}
template <class T> Var<T> silu(Var<T> x) { return unary<T, SiluOp>("silu", x); }
template <class T> Var<T> relu(Var<T> x) { return unary<T, ReluOp>("relu", x); }
template <class T> Var<T> exp(Var<T> x) { return unary<T, ExpOp>("exp", x); }
template <class T> Var<T> log(Var<T> x) { return unary<T, LogOp>("log", x); }
template <class T> Var<T> sigmoid(Var<T> x) { return unary<T, SigmoidOp>("sigmoid", x); }
template <class T> Var<T> tanh(Var<T> x) { return unary<T, TanhOp>("tanh", x); }

#define TDDM_INSTANTIATE(T)                              \
  template Var<T> add(Var<T>, Var<T>);                   \
  template Var<T> sub(Var<T>, Var<T>);                   \
  template Var<T> mul(Var<T>, Var<T>);                   \
  template Var<T> div(Var<T>, Var<T>);                   \
  template Var<T> scale(Var<T>, double);                 \
  template Var<T> add_scalar(Var<T>, double);            \
  template Var<T> gelu(Var<T>, GeluApprox);              \
  template Var<T> silu(Var<T>);                          \
  template Var<T> relu(Var<T>);                          \
  template Var<T> exp(Var<T>);                           \
  template Var<T> log(Var<T>);                           \
  template Var<T> sigmoid(Var<T>);                       \
  template Var<T> tanh(Var<T>);
TDDM_INSTANTIATE(float)
TDDM_INSTANTIATE(double)
#undef TDDM_INSTANTIATE

}  // namespace tddm::ag
