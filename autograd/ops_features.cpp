// Feature ops: what the encoder computes from raw scene tensors before any weight touches them
// (validity flags, lane headings, timestep embeddings). They are data, not learnt, so none has a
// backward; they exist as ops so that the whole forward, feature building included, is one graph on
// the tape (the dense encoder path, and the ONNX export that reads it: infer/onnx_graph.cpp).
#include <cmath>
#include <vector>

#include "autograd/ops.h"

namespace tddm::ag {

// ----------------------------------------------------------------------------------------------
// nonzero_any: x [P.., R..] with P.. = x.shape[:first_axis] -> [P..], 1 where any element of the
// trailing block is nonzero (NaN counts as nonzero), else 0.  iarg[0] = first_axis

template <class T>
Var<T> nonzero_any(Var<T> x, int first_axis) {
  Tape<T>& tape = *x.tape();
  const Shape& xs = x.shape();
  TDDM_CHECK(first_axis >= 1 && first_axis < xs.ndim(), "nonzero_any: first axis ", first_axis, " for ", xs.str());
  Shape out_shape;
  for (int i = 0; i < first_axis; ++i) out_shape.push_back(xs[i]);
  const int64_t rows = out_shape.numel(), width = xs.numel() / std::max<int64_t>(rows, 1);
  Tensor<T> out = tape.alloc(out_shape);
  const T* v = x.value().data();
  for (int64_t r = 0; r < rows; ++r) {
    bool any = false;
    for (int64_t k = 0; k < width && !any; ++k) any = v[r * width + k] != T(0);
    out[r] = any ? T(1) : T(0);
  }
  Var<T> y = tape.record("nonzero_any", out, {x}, nullptr);
  tape.node(y).iarg[0] = first_axis;
  return y;
}

// ----------------------------------------------------------------------------------------------
// heading_unit: x [.., 2] = (dx, dy) -> [.., 2] = (cos h, sin h), h = atan2(dy, dx) (h = 0 at the
// origin, so (1, 0)), computed as the host code of the compact encoder path computes it.

template <class T>
Var<T> heading_unit(Var<T> x) {
  Tape<T>& tape = *x.tape();
  TDDM_CHECK(x.ndim() >= 1 && x.shape()[x.ndim() - 1] == 2, "heading_unit: last dim must be 2, got ", x.shape().str());
  Tensor<T> out = tape.alloc(x.shape());
  const T* v = x.value().data();
  for (int64_t i = 0; i < x.value().numel() / 2; ++i) {
    const T h = std::atan2(v[2 * i + 1], v[2 * i]);
    out[2 * i] = std::cos(h), out[2 * i + 1] = std::sin(h);
  }
  return tape.record("heading_unit", out, {x}, nullptr);
}

// ----------------------------------------------------------------------------------------------
// timestep_embedding: t [N] -> [N, dim]; s_n = T(t_n * time_scale), out[n, i] = cos(s_n f_i) (i < half),
// sin(s_n f_{i-half}) (i >= half), f_i = exp(-ln(max_period) i / half); an odd dim leaves a zero last
// column.  iarg[0] = dim; farg[0] = max_period, farg[1] = time_scale

template <class T>
Var<T> timestep_embedding(Var<T> t, int dim, double max_period, double time_scale) {
  Tape<T>& tape = *t.tape();
  TDDM_CHECK(dim >= 2, "timestep_embedding: dim ", dim, " < 2");
  TDDM_CHECK(t.ndim() == 1, "timestep_embedding: t must be [N], got ", t.shape().str());
  const int64_t N = t.dim(0), half = dim / 2;
  Tensor<T> out = tape.alloc_zeroed(Shape{N, dim});
  std::vector<double> f(static_cast<size_t>(half));  // the frequencies, once per call (not per timestep)
  for (int64_t i = 0; i < half; ++i) f[size_t(i)] = std::exp(-std::log(max_period) * double(i) / double(half));
  for (int64_t n = 0; n < N; ++n) {
    const T s = T(double(t.value()[n]) * time_scale);
    for (int64_t i = 0; i < half; ++i) {
      const double arg = double(s) * f[size_t(i)];
      out[n * dim + i] = T(std::cos(arg));
      out[n * dim + half + i] = T(std::sin(arg));
    }
  }
  Var<T> y = tape.record("timestep_embedding", out, {t}, nullptr);
  tape.node(y).iarg[0] = dim;
  tape.node(y).farg[0] = max_period, tape.node(y).farg[1] = time_scale;
  return y;
}

#define TDDM_INSTANTIATE(T)                                        \
  template Var<T> nonzero_any(Var<T>, int);                        \
  template Var<T> heading_unit(Var<T>);                            \
  template Var<T> timestep_embedding(Var<T>, int, double, double);
TDDM_INSTANTIATE(float)
TDDM_INSTANTIATE(double)
#undef TDDM_INSTANTIATE

}  // namespace tddm::ag
