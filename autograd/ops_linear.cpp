// Linear layers and batched matmul over raw row-major buffers: whole-matrix GEMMs through
// autograd/gemm.h (OpenBLAS or Eigen), the per-item GEMMs of a batched matmul on Eigen.
#include "autograd/gemm.h"
#include "autograd/kernels.h"
#include "autograd/ops.h"

namespace tddm::ag {

// ----------------------------------------------------------------------------------------------
// linear: x [M, K] (leading dims folded into M), W [N, K], b [N] -> y [M, N]
//   y = x W^T + b
//   dx += dy W          [M, K] = [M, N] [N, K]
//   dW += dy^T x        [N, K] = [N, M] [M, K]
//   db += sum_rows(dy)  [N]

template <class T>
static void linear_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& x = tape.input_value(n, 0);
  const Tensor<T>& W = tape.input_value(n, 1);
  const int64_t M = x.shape().rows(), K = x.shape().last(), N = W.dim(0);
  const T* dY = n.grad.data();
  if (tape.input_needs_grad(n, 0)) gemm<T>(false, false, M, K, N, dY, W.data(), T(1), tape.input_grad(n, 0).data());
  if (tape.input_needs_grad(n, 1)) gemm<T>(true, false, N, K, M, dY, x.data(), T(1), tape.input_grad(n, 1).data());
  if (n.n_in > 2 && tape.input_needs_grad(n, 2)) column_sum_accumulate(n.grad.data(), M, N, tape.input_grad(n, 2).data());
}

template <class T>
Var<T> linear(Var<T> x, Var<T> W, Var<T> b) {
  Tape<T>& tape = *x.tape();
  const Shape& xs = x.shape();
  TDDM_CHECK(W.ndim() == 2 && xs.ndim() >= 1 && xs.last() == W.dim(1), "linear: x ", xs.str(), " does not match W ",
             W.shape().str(), " (expected x [.., K], W [N, K])");
  const int64_t M = xs.rows(), K = xs.last(), N = W.dim(0);
  if (b.valid())
    TDDM_CHECK(b.ndim() == 1 && b.dim(0) == N, "linear: bias ", b.shape().str(), " does not match W ", W.shape().str());
  Shape ys = xs;
  ys[-1] = N;
  Tensor<T> y = tape.alloc(ys);
  if (b.valid()) {
    // Start from the bias so the GEMM accumulates onto it (same cost as a plain assignment).
    const T* bias = b.value().data();
    parallel_for(M, N, [&](int64_t r) { std::copy(bias, bias + N, y.data() + r * N); });
  }
  gemm<T>(false, true, M, N, K, x.value().data(), W.value().data(), T(b.valid() ? 1 : 0), y.data());
  tape.add_flops(2.0 * double(M) * double(K) * double(N));
  if (b.valid()) return tape.record("linear", y, {x, W, b}, linear_backward<T>);
  return tape.record("linear", y, {x, W}, linear_backward<T>);
}

// ----------------------------------------------------------------------------------------------
// matmul: a [B, M, K], b [B, K, N] (or shared [K, N]; transpose_b: [B, N, K] / [N, K]) -> c [B, M, N]
//   c_i = a_i b_i
//   da_i += dc_i b_i^T      db_i += a_i^T dc_i   (shared b: db += sum_i a_i^T dc_i, one GEMM)
// iarg: 0 = batch B, 1 = M, 2 = K, 3 = N, 4 = b shared, 5 = transpose_b

namespace {
template <class T>
struct MatmulDims {
  int64_t B, M, K, N;
  bool shared, tb;
};
template <class T>
MatmulDims<T> dims_of(const Node<T>& n) {
  return {n.iarg[0], n.iarg[1], n.iarg[2], n.iarg[3], n.iarg[4] != 0, n.iarg[5] != 0};
}
// b_i as an Eigen expression of shape [K, N] whatever its storage.
template <class T, class F>
void with_b(const T* bptr, const MatmulDims<T>& d, int64_t i, F&& f) {
  const T* bi = d.shared ? bptr : bptr + i * d.K * d.N;
  if (d.tb) f(ConstMatMap<T>(bi, d.N, d.K).transpose());
  else f(ConstMatMap<T>(bi, d.K, d.N));
}
}  // namespace

template <class T>
static void matmul_backward(Tape<T>& tape, Node<T>& n) {
  const MatmulDims<T> d = dims_of(n);
  const T* a = tape.input_value(n, 0).data();
  const T* b = tape.input_value(n, 1).data();
  const T* dc = n.grad.data();
  if (tape.input_needs_grad(n, 0)) {
    T* da = tape.input_grad(n, 0).data();
    if (d.shared) {  // one GEMM over all batches: dA [BM, K] += dC [BM, N] op(b)^T
      gemm<T>(false, !d.tb, d.B * d.M, d.K, d.N, dc, b, T(1), da);
    } else {
      parallel_for(d.B, d.M * d.N * d.K, [&](int64_t i) {
        MatMap<T> dA(da + i * d.M * d.K, d.M, d.K);
        with_b(b, d, i, [&](auto Bm) { dA.noalias() += ConstMatMap<T>(dc + i * d.M * d.N, d.M, d.N) * Bm.transpose(); });
      });
    }
  }
  if (tape.input_needs_grad(n, 1)) {
    T* db = tape.input_grad(n, 1).data();
    auto accumulate = [&](int64_t i, const T* ai, const T* dci, int64_t rows) {
      ConstMatMap<T> A(ai, rows, d.K), dC(dci, rows, d.N);
      T* dbi = d.shared ? db : db + i * d.K * d.N;
      if (d.tb) MatMap<T>(dbi, d.N, d.K).noalias() += dC.transpose() * A;
      else MatMap<T>(dbi, d.K, d.N).noalias() += A.transpose() * dC;
    };
    if (d.shared && d.tb) gemm<T>(true, false, d.N, d.K, d.B * d.M, dc, a, T(1), db);  // db [N, K] += dC^T A
    else if (d.shared) gemm<T>(true, false, d.K, d.N, d.B * d.M, a, dc, T(1), db);      // db [K, N] += A^T dC
    else parallel_for(d.B, d.M * d.N * d.K, [&](int64_t i) { accumulate(i, a + i * d.M * d.K, dc + i * d.M * d.N, d.M); });
  }
}

template <class T>
Var<T> matmul(Var<T> a, Var<T> b, bool transpose_b) {
  Tape<T>& tape = *a.tape();
  const Shape &as = a.shape(), &bs = b.shape();
  TDDM_CHECK(as.ndim() >= 2 && bs.ndim() >= 2, "matmul: a ", as.str(), " and b ", bs.str(), " must be at least 2-D");
  const int64_t M = as[-2], K = as[-1];
  const int64_t bK = transpose_b ? bs[-1] : bs[-2], N = transpose_b ? bs[-2] : bs[-1];
  TDDM_CHECK(K == bK, "matmul: inner dimensions differ: a ", as.str(), ", b ", bs.str(), transpose_b ? " (b transposed)" : "");
  const bool shared = bs.ndim() == 2;
  const int64_t B = as.prod(0, as.ndim() - 2);
  if (!shared) {
    TDDM_CHECK(bs.ndim() == as.ndim() && bs.prod(0, bs.ndim() - 2) == B, "matmul: batch dimensions differ: a ", as.str(),
               ", b ", bs.str());
    for (int i = 0; i < as.ndim() - 2; ++i)
      TDDM_CHECK(as[i] == bs[i], "matmul: batch dimensions differ: a ", as.str(), ", b ", bs.str());
  }
  Shape cs = as;
  cs[-1] = N;
  Tensor<T> c = tape.alloc(cs);
  const MatmulDims<T> d{B, M, K, N, shared, transpose_b};
  const T* ap = a.value().data();
  const T* bp = b.value().data();
  if (shared) {
    gemm<T>(false, transpose_b, B * M, N, K, ap, bp, T(0), c.data());
  } else {
    parallel_for(B, M * N * K, [&](int64_t i) {
      MatMap<T> C(c.data() + i * M * N, M, N);
      with_b(bp, d, i, [&](auto Bm) { C.noalias() = ConstMatMap<T>(ap + i * M * K, M, K) * Bm; });
    });
  }
  tape.add_flops(2.0 * double(B) * double(M) * double(K) * double(N));
  Var<T> out = tape.record("matmul", c, {a, b}, matmul_backward<T>);
  tape.node(out).iarg = {B, M, K, N, shared, transpose_b};
  return out;
}

template Var<float> linear(Var<float>, Var<float>, Var<float>);
template Var<double> linear(Var<double>, Var<double>, Var<double>);
template Var<float> matmul(Var<float>, Var<float>, bool);
template Var<double> matmul(Var<double>, Var<double>, bool);

}  // namespace tddm::ag
