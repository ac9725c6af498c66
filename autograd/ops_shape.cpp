// Shape ops: reshape (a view), permute, concat, slice/split, gather, masked fill.
#include "autograd/broadcast.h"
#include "autograd/kernels.h"
#include "autograd/ops.h"
#include "autograd/transpose.h"

namespace tddm::ag {

// ----------------------------------------------------------------------------------------------
// reshape: x [..] -> y [shape], same storage;  dx += dy (flat)

template <class T>
static void reshape_backward(Tape<T>& tape, Node<T>& n) {
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  parallel_for(n.value.numel(), 1, [&](int64_t i) { gx[i] += g[i]; });
}

template <class T>
Var<T> reshape(Var<T> x, Shape shape) {
  TDDM_CHECK(shape.numel() == x.value().numel(), "reshape: cannot view ", x.shape().str(), " as ", shape.str());
  return x.tape()->record("reshape", x.value().reshaped(shape), {x}, reshape_backward<T>);
}

// ----------------------------------------------------------------------------------------------
// permute: x [d0 .. dn] -> y [d_perm[0] .. d_perm[n]]; y[i0..in] = x[i_inv...]
//   dx[at the same positions] += dy  (a bijection: rows never collide)
// iarg[0..n) = perm

namespace {
struct PermuteMap {
  Shape out;
  int64_t in_stride_of_out[Shape::kMaxDims];  // stride in x of each output axis
  PermuteMap(const Shape& in, const int64_t* perm) {
    int64_t strides[Shape::kMaxDims];
    int64_t st = 1;
    for (int i = in.ndim() - 1; i >= 0; --i) strides[i] = st, st *= in[i];
    for (int i = 0; i < in.ndim(); ++i) {
      out.push_back(in[int(perm[i])]);
      in_stride_of_out[i] = strides[perm[i]];
    }
  }
  // Swapping the last two axes only: a batch of matrix transposes.
  bool is_batched_transpose(const int64_t* perm) const {
    const int nd = out.ndim();
    if (nd < 2 || perm[nd - 1] != nd - 2 || perm[nd - 2] != nd - 1) return false;
    for (int i = 0; i < nd - 2; ++i)
      if (perm[i] != i) return false;
    return true;
  }
  // Calls f(out_index, in_index) for all elements, parallel over output rows.
  template <class F>
  void for_each(F&& f) const {
    const int nd = out.ndim();
    const int64_t rows = out.rows(), inner = out.last(), s_last = in_stride_of_out[nd - 1];
    parallel_for(rows, inner, [&](int64_t r) {
      int64_t off = 0, rr = r;
      for (int i = nd - 2; i >= 0; --i) off += (rr % out[i]) * in_stride_of_out[i], rr /= out[i];
      if (s_last == 1) {  // the last axis stays last: contiguous runs (they vectorize)
        for (int64_t j = 0; j < inner; ++j) f(r * inner + j, off + j);
      } else {
        for (int64_t j = 0; j < inner; ++j) f(r * inner + j, off + j * s_last);
      }
    });
  }
};
}  // namespace

// Batched matrix transpose: dst[b] (=, or += when accumulate) src[b]^T, src [B, rows, cols].
template <class T>
static void batched_transpose(const T* src, T* dst, int64_t B, int64_t rows, int64_t cols, bool accumulate) {
  parallel_for(B, rows * cols, [&](int64_t b) {
    const T* s = src + b * rows * cols;
    T* d = dst + b * rows * cols;
    if (accumulate) transpose_into<T, true>(s, cols, rows, cols, d, rows);
    else transpose_into<T, false>(s, cols, rows, cols, d, rows);
  });
}

template <class T>
static void permute_backward(Tape<T>& tape, Node<T>& n) {
  const Shape& xs = tape.input_value(n, 0).shape();
  const PermuteMap pm(xs, n.iarg.data());
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  if (pm.is_batched_transpose(n.iarg.data())) {
    batched_transpose(g, gx, xs.prod(0, xs.ndim() - 2), xs[-1], xs[-2], true);  // dy is [.., cols, rows]
    return;
  }
  pm.for_each([&](int64_t o, int64_t i) { gx[i] += g[o]; });
}

template <class T>
Var<T> permute(Var<T> x, const std::vector<int>& perm) {
  const Shape& s = x.shape();
  TDDM_CHECK(int(perm.size()) == s.ndim(), "permute: ", perm.size(), " axes for shape ", s.str());
  std::array<int64_t, 8> p{};
  bool seen[Shape::kMaxDims] = {};
  for (int i = 0; i < s.ndim(); ++i) {
    const int a = s.normalize(perm[i]);
    TDDM_CHECK(!seen[a], "permute: axis ", perm[i], " repeated for shape ", s.str());
    seen[a] = true;
    p[i] = a;
  }
  const PermuteMap pm(s, p.data());
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(pm.out);
  const T* xv = x.value().data();
  T* o = out.data();
  if (pm.is_batched_transpose(p.data())) batched_transpose(xv, o, s.prod(0, s.ndim() - 2), s[-2], s[-1], false);
  else pm.for_each([&](int64_t oi, int64_t ii) { o[oi] = xv[ii]; });
  Var<T> y = tape.record("permute", out, {x}, permute_backward<T>);
  tape.node(y).iarg = p;
  return y;
}

template <class T>
Var<T> transpose(Var<T> x, int axis0, int axis1) {
  std::vector<int> perm(x.ndim());
  for (int i = 0; i < x.ndim(); ++i) perm[i] = i;
  std::swap(perm[x.shape().normalize(axis0)], perm[x.shape().normalize(axis1)]);
  return permute(x, perm);
}

// ----------------------------------------------------------------------------------------------
// concat along axis: x_i [outer, n_i, inner] -> y [outer, sum n_i, inner]
//   dx_i += the matching slice of dy
// iarg[0] = axis

template <class T>
static void concat_backward(Tape<T>& tape, Node<T>& n) {
  const int axis = int(n.iarg[0]);
  const Shape& ys = n.value.shape();
  const int64_t outer = ys.prod(0, axis), inner = ys.prod(axis + 1, ys.ndim()), ny = ys[axis];
  int64_t offset = 0;
  for (int k = 0; k < n.n_in; ++k) {
    const int64_t nk = tape.input_value(n, k).dim(axis);
    if (tape.input_needs_grad(n, k)) {
      T* gx = tape.input_grad(n, k).data();
      const T* g = n.grad.data();
      parallel_for(outer, nk * inner, [&](int64_t o) {
        const T* src = g + (o * ny + offset) * inner;
        T* dst = gx + o * nk * inner;
        for (int64_t i = 0; i < nk * inner; ++i) dst[i] += src[i];
      });
    }
    offset += nk;
  }
}

template <class T>
Var<T> concat(const std::vector<Var<T>>& xs, int axis) {
  TDDM_CHECK(!xs.empty(), "concat: no inputs");
  Tape<T>& tape = *xs[0].tape();
  const Shape& s0 = xs[0].shape();
  axis = s0.normalize(axis);
  int64_t total = 0;
  for (const auto& x : xs) {
    const Shape& s = x.shape();
    TDDM_CHECK(s.ndim() == s0.ndim(), "concat: shapes ", s0.str(), " and ", s.str(), " differ in rank");
    for (int i = 0; i < s.ndim(); ++i)
      TDDM_CHECK(i == axis || s[i] == s0[i], "concat: shapes ", s0.str(), " and ", s.str(), " differ off axis ", axis);
    total += s[axis];
  }
  const Shape ys = s0.with(axis, total);
  Tensor<T> out = tape.alloc(ys);
  const int64_t outer = ys.prod(0, axis), inner = ys.prod(axis + 1, ys.ndim());
  int64_t offset = 0;
  for (const auto& x : xs) {
    const int64_t nk = x.dim(axis);
    const T* src = x.value().data();
    parallel_for(outer, nk * inner, [&](int64_t o) {
      std::copy(src + o * nk * inner, src + (o + 1) * nk * inner, out.data() + (o * total + offset) * inner);
    });
    offset += nk;
  }
  Var<T> y = tape.record_span("concat", out, xs.data(), int(xs.size()), concat_backward<T>);
  tape.node(y).iarg[0] = axis;
  return y;
}

// ----------------------------------------------------------------------------------------------
// slice: x [outer, n, inner] -> y [outer, length, inner], y[o, k, i] = x[o, start + k, i]
//   dx[o, start + k, i] += dy[o, k, i]
// iarg[0] = axis, iarg[1] = start

template <class T>
static void slice_backward(Tape<T>& tape, Node<T>& n) {
  const int axis = int(n.iarg[0]);
  const int64_t start = n.iarg[1];
  const Shape& xs = tape.input_value(n, 0).shape();
  const int64_t outer = xs.prod(0, axis), inner = xs.prod(axis + 1, xs.ndim()), nx = xs[axis];
  const int64_t len = n.value.dim(axis);
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  parallel_for(outer, len * inner, [&](int64_t o) {
    const T* src = g + o * len * inner;
    T* dst = gx + (o * nx + start) * inner;
    for (int64_t i = 0; i < len * inner; ++i) dst[i] += src[i];
  });
}

template <class T>
Var<T> slice(Var<T> x, int axis, int64_t start, int64_t length) {
  const Shape& xs = x.shape();
  axis = xs.normalize(axis);
  TDDM_CHECK(start >= 0 && length >= 0 && start + length <= xs[axis], "slice: [", start, ", ", start + length,
             ") out of range on axis ", axis, " of ", xs.str());
  Tape<T>& tape = *x.tape();
  const Shape ys = xs.with(axis, length);
  Tensor<T> out = tape.alloc(ys);
  const int64_t outer = xs.prod(0, axis), inner = xs.prod(axis + 1, xs.ndim()), nx = xs[axis];
  const T* src = x.value().data();
  parallel_for(outer, length * inner, [&](int64_t o) {
    const T* from = src + (o * nx + start) * inner;
    std::copy(from, from + length * inner, out.data() + o * length * inner);
  });
  Var<T> y = tape.record("slice", out, {x}, slice_backward<T>);
  tape.node(y).iarg[0] = axis;
  tape.node(y).iarg[1] = start;
  return y;
}

template <class T>
std::vector<Var<T>> split(Var<T> x, const std::vector<int64_t>& sizes, int axis) {
  axis = x.shape().normalize(axis);
  int64_t total = 0;
  for (int64_t s : sizes) total += s;
  TDDM_CHECK(total == x.dim(axis), "split: sizes sum to ", total, " but axis ", axis, " of ", x.shape().str(), " has ",
             x.dim(axis));
  std::vector<Var<T>> parts;
  int64_t start = 0;
  for (int64_t s : sizes) {
    parts.push_back(slice(x, axis, start, s));
    start += s;
  }
  return parts;
}

// ----------------------------------------------------------------------------------------------
// gather: x [P, n, R], index [P, k] -> y [P, k, R], y[p, j, r] = x[p, index[p, j], r]
//   dx[p, index[p, j], r] += dy[p, j, r]   (parallel over p: different p never collide)
// iarg[0] = axis, iarg[1] = k; node.index = the indices (arena copy)

template <class T>
static void gather_backward(Tape<T>& tape, Node<T>& n) {
  const int axis = int(n.iarg[0]);
  const int64_t k = n.iarg[1];
  const Shape& xs = tape.input_value(n, 0).shape();
  const int64_t P = xs.prod(0, axis), nx = xs[axis], R = xs.prod(axis + 1, xs.ndim());
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  const int64_t* idx = n.index;
  parallel_for(P, k * R, [&](int64_t p) {
    for (int64_t j = 0; j < k; ++j) {
      const T* src = g + (p * k + j) * R;
      T* dst = gx + (p * nx + idx[p * k + j]) * R;
      for (int64_t r = 0; r < R; ++r) dst[r] += src[r];
    }
  });
}

template <class T>
Var<T> gather(Var<T> x, int axis, const std::vector<int64_t>& index, int64_t k) {
  const Shape& xs = x.shape();
  axis = xs.normalize(axis);
  const int64_t P = xs.prod(0, axis), nx = xs[axis], R = xs.prod(axis + 1, xs.ndim());
  TDDM_CHECK(int64_t(index.size()) == P * k, "gather: ", index.size(), " indices for ", P, " x ", k, " picks from ",
             xs.str(), " on axis ", axis);
  Tape<T>& tape = *x.tape();
  int64_t* idx = tape.alloc_index(index.size());
  for (size_t i = 0; i < index.size(); ++i) {
    TDDM_CHECK(index[i] >= 0 && index[i] < nx, "gather: index ", index[i], " out of range [0, ", nx, ") for ", xs.str());
    idx[i] = index[i];
  }
  Tensor<T> out = tape.alloc(xs.with(axis, k));
  const T* src = x.value().data();
  parallel_for(P, k * R, [&](int64_t p) {
    for (int64_t j = 0; j < k; ++j) {
      const T* from = src + (p * nx + idx[p * k + j]) * R;
      std::copy(from, from + R, out.data() + (p * k + j) * R);
    }
  });
  Var<T> y = tape.record("gather", out, {x}, gather_backward<T>);
  Node<T>& nd = tape.node(y);
  nd.iarg[0] = axis;
  nd.iarg[1] = k;
  nd.index = idx;
  return y;
}

// ----------------------------------------------------------------------------------------------
// scatter_rows: x [K, R], rows [K] -> y [n, R] zeros, y[rows[k]] = x[k];  dx[k] += dy[rows[k]]
// node.index = the row indices (arena copy)

template <class T>
static void scatter_rows_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& x = tape.input_value(n, 0);
  const int64_t K = x.dim(0), R = x.numel() / std::max<int64_t>(K, 1);
  const T* g = n.grad.data();
  T* gx = tape.input_grad(n, 0).data();
  parallel_for(K, R, [&](int64_t k) {
    const T* src = g + n.index[k] * R;
    for (int64_t r = 0; r < R; ++r) gx[k * R + r] += src[r];
  });
}

template <class T>
Var<T> scatter_rows(Var<T> x, const std::vector<int64_t>& rows, int64_t n) {
  const Shape& xs = x.shape();
  TDDM_CHECK(xs.ndim() >= 1 && int64_t(rows.size()) == xs[0], "scatter_rows: ", rows.size(), " row indices for x ", xs.str());
  Tape<T>& tape = *x.tape();
  const int64_t K = xs[0], R = xs.prod(1, xs.ndim());
  int64_t* idx = tape.alloc_index(rows.size());
  int64_t* used = tape.alloc_index(size_t(n));
  std::fill(used, used + n, 0);
  for (int64_t k = 0; k < K; ++k) {
    TDDM_CHECK(rows[k] >= 0 && rows[k] < n && !used[rows[k]], "scatter_rows: row ", rows[k], " repeated or out of range [0, ", n, ")");
    used[rows[k]] = 1;
    idx[k] = rows[k];
  }
  Tensor<T> out = tape.alloc_zeroed(xs.with(0, n));
  const T* src = x.value().data();
  parallel_for(K, R, [&](int64_t k) { std::copy(src + k * R, src + (k + 1) * R, out.data() + idx[k] * R); });
  Var<T> y = tape.record("scatter_rows", out, {x}, scatter_rows_backward<T>);
  tape.node(y).index = idx;
  return y;
}

// ----------------------------------------------------------------------------------------------
// masked_fill: x [..], mask broadcast to x -> y = mask ? value : x;  dx += mask ? 0 : dy
// saved[0] = mask

template <class T>
static void masked_fill_backward(Tape<T>& tape, Node<T>& n) {
  const Tensor<T>& mask = n.saved[0];
  const Broadcast bc(n.value.shape(), mask.shape(), "masked_fill");
  const T* g = n.grad.data();
  const T* m = mask.data();
  T* gx = tape.input_grad(n, 0).data();
  for_each_broadcast(bc, true, [&](int64_t o, int64_t, int64_t im) {
    if (m[im] == T(0)) gx[o] += g[o];
  });
}

template <class T>
Var<T> masked_fill(Var<T> x, const Tensor<T>& mask, double value) {
  const Broadcast bc(x.shape(), mask.shape(), "masked_fill");
  TDDM_CHECK(bc.out == x.shape(), "masked_fill: mask ", mask.shape().str(), " does not broadcast to ", x.shape().str());
  Tape<T>& tape = *x.tape();
  Tensor<T> out = tape.alloc(x.shape());
  const T* xv = x.value().data();
  const T* m = mask.data();
  for_each_broadcast(bc, true, [&](int64_t o, int64_t, int64_t im) { out[o] = m[im] != T(0) ? T(value) : xv[o]; });
  Var<T> y = tape.record("masked_fill", out, {x}, masked_fill_backward<T>);
  tape.node(y).saved[0] = mask;
  return y;
}

#define TDDM_INSTANTIATE(T)                                                            \
  template Var<T> reshape(Var<T>, Shape);                                              \
  template Var<T> permute(Var<T>, const std::vector<int>&);                            \
  template Var<T> transpose(Var<T>, int, int);                                         \
  template Var<T> concat(const std::vector<Var<T>>&, int);                             \
  template Var<T> slice(Var<T>, int, int64_t, int64_t);                                \
  template std::vector<Var<T>> split(Var<T>, const std::vector<int64_t>&, int);        \
  template Var<T> gather(Var<T>, int, const std::vector<int64_t>&, int64_t);           \
  template Var<T> scatter_rows(Var<T>, const std::vector<int64_t>&, int64_t);          \
  template Var<T> masked_fill(Var<T>, const Tensor<T>&, double);
TDDM_INSTANTIATE(float)
TDDM_INSTANTIATE(double)
#undef TDDM_INSTANTIATE

}  // namespace tddm::ag
