// Fused multi-head attention: one op for scores, masks, softmax and the weighted sum. Per (batch,
// head) block the scores live only in per-thread scratch: the forward keeps each query row's
// log-sum-exp, and the backward recomputes the probabilities from it instead of storing a
// [B, H, Tq, Tk] matrix between the passes (FlashAttention's scheme; with a few hundred keys a
// row block's scores fit in L1, so each row's softmax is exact in one pass and no running rescale
// is needed). The products run on autograd/tile_gemm.h's register tiles; K, V and the gradient's
// operands are packed once per head. Parallel over (batch, head); each block is one thread's, so
// the bits do not depend on the thread count.
#include <cmath>
#include <limits>
#include <vector>

#include "autograd/kernels.h"
#include "autograd/ops.h"
#include "autograd/tile_gemm.h"
#include "autograd/transpose.h"

namespace tddm::ag {

namespace {

template <class T>
constexpr T kInf = std::numeric_limits<T>::infinity();

template <class T>
using RowArray = Eigen::Map<Eigen::Array<T, 1, Eigen::Dynamic>>;
template <class T>
using ConstRowArray = Eigen::Map<const Eigen::Array<T, 1, Eigen::Dynamic>>;

// Query rows per softmax block: a multiple of tile_gemm's 6-row band.
constexpr int64_t kRowBlock = 48;

struct AttnDims {
  int64_t B, Tq, Tk, D, H, dh, qg, kg;
  int64_t Tkp, dhp;  // Tk and dh rounded up to whole vectors (packed row widths)
};

template <class T>
AttnDims make_dims(int64_t B, int64_t Tq, int64_t Tk, int64_t D, int64_t H, int64_t qg, int64_t kg) {
  return {B, Tq, Tk, D, H, D / H, qg, kg, round_to_lanes<T>(Tk), round_to_lanes<T>(D / H)};
}

// Per-thread scratch that grows to the largest head seen and is then reused.
template <class T>
T* head_scratch(size_t n) {
  thread_local std::vector<T> buf;
  if (buf.size() < n) buf.resize(n);
  return buf.data();
}

// dst [rows, cols_p] = scale * src [rows, cols] (row stride ld), the padding columns zero.
template <class T>
void pack_rows(const T* src, int64_t ld, int64_t rows, int64_t cols, int64_t cols_p, T scale, T* dst) {
  for (int64_t r = 0; r < rows; ++r) {
    for (int64_t c = 0; c < cols; ++c) dst[r * cols_p + c] = scale * src[r * ld + c];
    for (int64_t c = cols; c < cols_p; ++c) dst[r * cols_p + c] = T(0);
  }
}

// dst [cols, rows_p] = scale * src^T, src [rows, cols] with row stride ld; padding columns zero.
template <class T>
void pack_transposed(const T* src, int64_t ld, int64_t rows, int64_t cols, int64_t rows_p, T scale, T* dst) {
  transpose_into<T, false>(src, ld, rows, cols, dst, rows_p, scale);
  for (int64_t c = 0; c < cols; ++c) std::fill(dst + c * rows_p + rows, dst + (c + 1) * rows_p, T(0));
}

// dst [rows, cols] (row stride ld) += src [rows, cols_p].
template <class T>
void add_rows(const T* src, int64_t rows, int64_t cols, int64_t cols_p, T* dst, int64_t ld) {
  for (int64_t r = 0; r < rows; ++r)
    for (int64_t c = 0; c < cols; ++c) dst[r * ld + c] += src[r * cols_p + c];
}

// Query i's scores, in place over the padded width: key bias added (0, or -inf for a padded key
// and for the padding columns), keys outside the query's block -inf. Returns the row's maximum.
template <class T>
T mask_scores(const AttnDims& d, int64_t i, const T* bias, T* s) {
  namespace ei = Eigen::internal;
  using P = TilePacket<T>;
  constexpr int64_t L = tile_lanes<T>();
  P mx = ei::pset1<P>(-kInf<T>);
  for (int64_t j = 0; j < d.Tkp; j += L) {
    const P x = ei::padd(ei::ploadu<P>(s + j), ei::ploadu<P>(bias + j));
    ei::pstoreu(s + j, x);
    mx = ei::pmax(mx, x);
  }
  if (d.qg <= 0) return ei::predux_max(mx);
  const int64_t lo = (i / d.qg) * d.kg, hi = lo + d.kg;
  std::fill(s, s + lo, -kInf<T>);
  std::fill(s + hi, s + d.Tkp, -kInf<T>);
  T m = -kInf<T>;
  for (int64_t j = lo; j < hi; ++j) m = std::max(m, s[j]);
  return m;
}

// exp(x - shift) where x > -inf, exactly 0 where x = -inf (Eigen's exp gives a denormal there).
template <class T>
TilePacket<T> masked_exp(TilePacket<T> x, TilePacket<T> shift) {
  namespace ei = Eigen::internal;
  return ei::pand(ei::pexp(ei::psub(x, shift)), ei::pcmp_lt(ei::pset1<TilePacket<T>>(-kInf<T>), x));
}

// A masked score row [Tkp] -> its softmax, in place; returns the log-sum-exp (+inf, and a zero row,
// when no key is visible).
template <class T>
T softmax_row(const AttnDims& d, T mx, T* s) {
  namespace ei = Eigen::internal;
  using P = TilePacket<T>;
  constexpr int64_t L = tile_lanes<T>();
  if (mx == -kInf<T>) {
    std::fill(s, s + d.Tkp, T(0));
    return kInf<T>;
  }
  const P shift = ei::pset1<P>(mx);
  P sum = ei::pset1<P>(T(0));
  for (int64_t j = 0; j < d.Tkp; j += L) {
    const P e = masked_exp<T>(ei::ploadu<P>(s + j), shift);
    ei::pstoreu(s + j, e);
    sum = ei::padd(sum, e);
  }
  const T total = ei::predux(sum);
  const P inv = ei::pset1<P>(T(1) / total);
  for (int64_t j = 0; j < d.Tkp; j += L) ei::pstoreu(s + j, ei::pmul(ei::ploadu<P>(s + j), inv));
  return mx + std::log(total);
}

// The backward's row i: s (raw scores) -> P = exp(s + bias - lse), in place, with keys outside the
// query's block 0; and dp (dO V^T) -> dS = sc P * (dp - delta), in place (sc = 1 / sqrt(dh), the
// factor dQ and dK share). One pass: the backward needs no row maximum, lse is the forward's.
template <class T>
void softmax_grad_row(const AttnDims& d, int64_t i, const T* bias, T lse, T delta, T sc, T* s, T* dp) {
  namespace ei = Eigen::internal;
  using P = TilePacket<T>;
  constexpr int64_t L = tile_lanes<T>();
  if (lse == kInf<T>) {  // no visible key: no gradient
    std::fill(s, s + d.Tkp, T(0));
    std::fill(dp, dp + d.Tkp, T(0));
    return;
  }
  const P shift = ei::pset1<P>(lse), dl = ei::pset1<P>(delta), scale = ei::pset1<P>(sc);
  for (int64_t j = 0; j < d.Tkp; j += L) {
    const P p = masked_exp<T>(ei::padd(ei::ploadu<P>(s + j), ei::ploadu<P>(bias + j)), shift);
    ei::pstoreu(s + j, p);
    ei::pstoreu(dp + j, ei::pmul(ei::pmul(p, scale), ei::psub(ei::ploadu<P>(dp + j), dl)));
  }
  if (d.qg <= 0) return;
  const int64_t lo = (i / d.qg) * d.kg, hi = lo + d.kg;
  for (T* row : {s, dp}) {
    std::fill(row, row + lo, T(0));
    std::fill(row + hi, row + d.Tkp, T(0));
  }
}

template <class T>
struct HeadView {
  int64_t off_q, off_k;  // first element of this (b, h) in [B, Tq, D] and [B, Tk, D]
  const T* bias;         // [Tkp] of batch b
};

template <class T>
HeadView<T> head_view(const AttnDims& d, int64_t bh, const T* key_bias) {
  const int64_t b = bh / d.H, h = bh % d.H;
  return {b * d.Tq * d.D + h * d.dh, b * d.Tk * d.D + h * d.dh, key_bias + b * d.Tkp};
}

}  // namespace

// ----------------------------------------------------------------------------------------------
// attention: q [B, Tq, D], k, v [B, Tk, D], D = H * dh -> out [B, Tq, D]
//   per (b, h):  S = Q K^T / sqrt(dh) + mask;  P = softmax_rows(S);  O = P V;  lse = log rowsum(exp S)
//   backward:    P = exp(S - lse) (recomputed);  dV += P^T dO;  dP = dO V^T;  delta_i = dO_i . O_i;
//                dS = P * (dP - delta) / sqrt(dh);  dQ += dS K;  dK += dS^T Q
//   (delta = rowsum(dP * P), since dP_i . P_i = dO_i . (P V)_i.)
// saved[0] = lse [B, H, Tq] (+inf for a query that sees no key), saved[1] = key mask [B, Tk] (or empty),
// saved[2] = key bias [B, Tkp] (0 or -inf, padding columns -inf);
// iarg = B, Tq, Tk, D, H, q_group, k_group; farg[0] = 1 / sqrt(dh)

template <class T>
static void attention_backward(Tape<T>& tape, Node<T>& n) {
  const AttnDims d = make_dims<T>(n.iarg[0], n.iarg[1], n.iarg[2], n.iarg[3], n.iarg[4], n.iarg[5], n.iarg[6]);
  const T sc = T(n.farg[0]);
  const T *q = tape.input_value(n, 0).data(), *k = tape.input_value(n, 1).data(), *v = tape.input_value(n, 2).data();
  const T *o = n.value.data(), *g = n.grad.data(), *lse = n.saved[0].data(), *key_bias = n.saved[2].data();
  T* gq = tape.input_needs_grad(n, 0) ? tape.input_grad(n, 0).data() : nullptr;
  T* gk = tape.input_needs_grad(n, 1) ? tape.input_grad(n, 1).data() : nullptr;
  T* gv = tape.input_needs_grad(n, 2) ? tape.input_grad(n, 2).data() : nullptr;
  const int64_t tkp = d.Tkp, dhp = d.dhp, tq = d.Tq, tk = d.Tk, rb = kRowBlock;
  // A head of whole vectors (dh = dhp) is read in place as the tiles' B operand (rows of stride D)
  // and accumulated straight into the gradients; otherwise it is packed into padded scratch first,
  // since a tile's padding columns would read and write the next head.
  const bool direct = d.dh == dhp;
  parallel_for(d.B * d.H, 10 * tq * tk * d.dh, [&](int64_t bh) {
    const HeadView<T> hv = head_view(d, bh, key_bias);
    // Scratch: K^T sc and V^T [dh, Tkp]; one row block's P and dS [48, Tkp]; unless direct, K [Tk,
    // dhp], dK and dV sums [Tk, dhp], and a row block's dO, Q and dQ [48, dhp]. Row blocks keep the
    // working set in L1 and L2.
    const int64_t packed = direct ? 0 : 3 * tk * dhp + 3 * rb * dhp;
    T* kt = head_scratch<T>(size_t(2 * d.dh * tkp + 2 * rb * tkp + packed));
    T *vt = kt + d.dh * tkp, *P = vt + d.dh * tkp, *dS = P + rb * tkp;
    T *kp = dS + rb * tkp, *dk = kp + tk * dhp, *dv = dk + tk * dhp, *dop = dv + tk * dhp, *qp = dop + rb * dhp,
      *dq = qp + rb * dhp;
    pack_transposed(k + hv.off_k, d.D, tk, d.dh, tkp, sc, kt);
    pack_transposed(v + hv.off_k, d.D, tk, d.dh, tkp, T(1), vt);
    // B operands [rows, dh] and where dK and dV accumulate: in place (row stride D), or packed.
    const int64_t ld = direct ? d.D : dhp;
    const T* k_rows = k + hv.off_k;
    if (!direct) {
      pack_rows(k_rows, d.D, tk, d.dh, dhp, T(1), kp);
      k_rows = kp;
      std::fill(dk, dk + 2 * tk * dhp, T(0));
    }
    T* dk_sum = direct && gk ? gk + hv.off_k : dk;
    T* dv_sum = direct && gv ? gv + hv.off_k : dv;
    const T* lse_h = lse + bh * tq;
    for (int64_t i0 = 0; i0 < tq; i0 += rb) {
      const int64_t rows = std::min(rb, tq - i0);
      const T *qb = q + hv.off_q + i0 * d.D, *gb = g + hv.off_q + i0 * d.D, *ob = o + hv.off_q + i0 * d.D;
      tile_gemm(rows, tkp, d.dh, qb, d.D, int64_t(1), kt, tkp, P, tkp);   // S
      tile_gemm(rows, tkp, d.dh, gb, d.D, int64_t(1), vt, tkp, dS, tkp);  // dP = dO V^T
      for (int64_t r = 0; r < rows; ++r) {
        const int64_t i = i0 + r;
        const T delta = ConstRowArray<T>(gb + r * d.D, d.dh).matrix().dot(ConstRowArray<T>(ob + r * d.D, d.dh).matrix());
        softmax_grad_row(d, i, hv.bias, lse_h[i], delta, sc, P + r * tkp, dS + r * tkp);  // dS carries sc
      }
      if (gv) {
        const T* dO_rows = gb;
        if (!direct) pack_rows(gb, d.D, rows, d.dh, dhp, T(1), dop), dO_rows = dop;
        tile_gemm_acc(tk, dhp, rows, P, int64_t(1), tkp, dO_rows, ld, dv_sum, ld);  // dV += P^T dO
      }
      if (gk) {
        const T* q_rows = qb;
        if (!direct) pack_rows(qb, d.D, rows, d.dh, dhp, T(1), qp), q_rows = qp;
        tile_gemm_acc(tk, dhp, rows, dS, int64_t(1), tkp, q_rows, ld, dk_sum, ld);  // dK += dS^T Q
      }
      if (gq && direct) {
        tile_gemm_acc(rows, dhp, tk, dS, tkp, int64_t(1), k_rows, ld, gq + hv.off_q + i0 * d.D, d.D);  // dQ += dS K
      } else if (gq) {
        tile_gemm(rows, dhp, tk, dS, tkp, int64_t(1), k_rows, ld, dq, dhp);
        add_rows(dq, rows, d.dh, dhp, gq + hv.off_q + i0 * d.D, d.D);
      }
    }
    if (gv && !direct) add_rows(dv, tk, d.dh, dhp, gv + hv.off_k, d.D);
    if (gk && !direct) add_rows(dk, tk, d.dh, dhp, gk + hv.off_k, d.D);
  });
}

template <class T>
Var<T> attention(Var<T> q, Var<T> k, Var<T> v, const Tensor<T>& key_mask, AttentionOptions opt) {
  const Shape &qs = q.shape(), &ks = k.shape(), &vs = v.shape();
  TDDM_CHECK(qs.ndim() == 3 && ks.ndim() == 3 && vs == ks && qs[0] == ks[0] && qs[2] == ks[2], "attention: q ", qs.str(),
             ", k ", ks.str(), ", v ", vs.str(), " must be [B, Tq, D], [B, Tk, D], [B, Tk, D]");
  TDDM_CHECK(opt.heads > 0 && qs[2] % opt.heads == 0, "attention: width ", qs[2], " not divisible by ", opt.heads, " heads");
  const AttnDims d = make_dims<T>(qs[0], qs[1], ks[1], qs[2], opt.heads, opt.q_group, opt.k_group);
  if (!key_mask.empty())
    TDDM_CHECK(key_mask.numel() == d.B * d.Tk, "attention: key mask ", key_mask.shape().str(), " does not match keys ",
               ks.str(), " (expected [B, Tk])");
  if (d.qg > 0)
    TDDM_CHECK(d.kg > 0 && d.Tq % d.qg == 0 && d.Tk % d.kg == 0 && d.Tq / d.qg == d.Tk / d.kg,
               "attention: block mask groups ", d.qg, "/", d.kg, " do not tile ", d.Tq, " queries and ", d.Tk, " keys");
  Tape<T>& tape = *q.tape();
  Tensor<T> out = tape.alloc(qs);
  Tensor<T> lse = tape.alloc(Shape{d.B, d.H, d.Tq});
  const T sc = T(1) / std::sqrt(T(d.dh));
  const T *qv = q.value().data(), *kv = k.value().data(), *vv = v.value().data();
  // Additive key mask (0 visible, -inf padded) so masking runs vectorized with the scores.
  // Padded to whole vectors: the padding columns are keys no query sees.
  Tensor<T> key_bias = tape.alloc(Shape{d.B, d.Tkp});
  for (int64_t b = 0; b < d.B; ++b)
    for (int64_t j = 0; j < d.Tkp; ++j)
      key_bias[b * d.Tkp + j] = j < d.Tk && (key_mask.empty() || key_mask[b * d.Tk + j] != T(0)) ? T(0) : -kInf<T>;
  const int64_t tkp = d.Tkp, dhp = d.dhp;
  parallel_for(d.B * d.H, 4 * d.Tq * d.Tk * d.dh, [&](int64_t bh) {
    const HeadView<T> hv = head_view(d, bh, key_bias.data());
    // Scratch: K^T sc [dh, Tkp], V [Tk, dhp], one row block's scores [48, Tkp] and output [48, dhp].
    T* kt = head_scratch<T>(size_t(d.dh * tkp + d.Tk * dhp + kRowBlock * (tkp + dhp)));
    T *vp = kt + d.dh * tkp, *S = vp + d.Tk * dhp, *tile = S + kRowBlock * tkp;
    pack_transposed(kv + hv.off_k, d.D, d.Tk, d.dh, tkp, sc, kt);
    pack_rows(vv + hv.off_k, d.D, d.Tk, d.dh, dhp, T(1), vp);
    T* lse_h = lse.data() + bh * d.Tq;
    for (int64_t i0 = 0; i0 < d.Tq; i0 += kRowBlock) {
      const int64_t rows = std::min(kRowBlock, d.Tq - i0);
      tile_gemm(rows, tkp, d.dh, qv + hv.off_q + i0 * d.D, d.D, int64_t(1), kt, tkp, S, tkp);  // S = Q K^T sc
      for (int64_t r = 0; r < rows; ++r) {
        T* s = S + r * tkp;
        lse_h[i0 + r] = softmax_row(d, mask_scores(d, i0 + r, hv.bias, s), s);
      }
      tile_gemm(rows, dhp, d.Tk, S, tkp, int64_t(1), vp, dhp, tile, dhp);  // O = P V
      for (int64_t r = 0; r < rows; ++r)
        std::copy(tile + r * dhp, tile + r * dhp + d.dh, out.data() + hv.off_q + (i0 + r) * d.D);
    }
  });
  tape.add_flops(4.0 * double(d.B) * double(d.Tq) * double(d.Tk) * double(d.D));
  Var<T> y = tape.record("attention", out, {q, k, v}, attention_backward<T>);
  Node<T>& nd = tape.node(y);
  nd.saved[0] = lse;
  nd.saved[1] = key_mask;  // the graph's own mask tensor: what ONNX export translates
  nd.saved[2] = key_bias;
  nd.iarg = {d.B, d.Tq, d.Tk, d.D, d.H, d.qg, d.kg, 0};
  nd.farg[0] = double(sc);
  return y;
}

template Var<float> attention(Var<float>, Var<float>, Var<float>, const Tensor<float>&, AttentionOptions);
template Var<double> attention(Var<double>, Var<double>, Var<double>, const Tensor<double>&, AttentionOptions);

}  // namespace tddm::ag
