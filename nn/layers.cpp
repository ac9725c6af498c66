#include "nn/layers.h"

namespace tddm::nn {

namespace ag = tddm::ag;

Linear::Linear(Registry& reg, const std::string& name, int64_t in, int64_t out, bool bias, Init init)
    : in_features(in), out_features(out) {
  weight_ = reg.declare(join(name, "weight"), Shape{out, in}, init);
  if (bias) bias_ = reg.declare(join(name, "bias"), Shape{out}, Init::Zeros);
}

Var Linear::forward(Context& ctx, Var x) const {
  return ag::linear(x, ctx.use(weight_), bias_.valid() ? ctx.use(bias_) : Var());
}

LayerNorm::LayerNorm(Registry& reg, const std::string& name, int64_t dim, double eps, bool affine) : eps_(eps) {
  if (affine) {
    weight_ = reg.declare(join(name, "weight"), Shape{dim}, Init::Ones);
    bias_ = reg.declare(join(name, "bias"), Shape{dim}, Init::Zeros);
  }
}

Var LayerNorm::forward(Context& ctx, Var x) const {
  if (!weight_.valid()) return ag::layernorm(x, Var(), Var(), eps_);
  return ag::layernorm(x, ctx.use(weight_), ctx.use(bias_), eps_);
}

Var apply_dropout(Context& ctx, Var x, double p) {
  if (!ctx.training || p <= 0) return x;
  return ag::dropout(x, p, ctx.next_dropout_seed());
}

Mlp::Mlp(Registry& reg, const std::string& name, int64_t in, int64_t hidden, int64_t out, double dropout, Gelu gelu,
         Init out_init)
    : fc1_(reg, join(name, "fc1"), in, hidden),
      fc2_(reg, join(name, "fc2"), hidden, out, true, out_init),
      dropout_(dropout),
      gelu_(gelu) {}

Var Mlp::forward(Context& ctx, Var x) const {
  const ag::GeluApprox approx = gelu_ == Gelu::Erf ? ag::GeluApprox::Erf : ag::GeluApprox::Tanh;
  const Var pre = fc1_.forward(ctx, x);
  // Training: the activation and its dropout as one op (one pass each way; the same mask).
  const Var h = ctx.training && dropout_ > 0 ? ag::gelu_dropout(pre, approx, dropout_, ctx.next_dropout_seed())
                                             : ag::gelu(pre, approx);
  return apply_dropout(ctx, fc2_.forward(ctx, h), dropout_);
}

MixerBlock::MixerBlock(Registry& reg, const std::string& name, int64_t tokens, int64_t channels, double dropout)
    : norm1_(reg, join(name, "norm1"), channels),
      norm2_(reg, join(name, "norm2"), channels),
      token_mlp_(reg, join(name, "token_mlp"), tokens, tokens, tokens, dropout),
      channel_mlp_(reg, join(name, "channel_mlp"), channels, channels, channels, dropout) {}

// x [B, tokens, channels]
Var MixerBlock::forward(Context& ctx, Var x) const {
  Var y = ag::transpose(norm1_.forward(ctx, x), 1, 2);  // [B, channels, tokens]
  x = ag::add(x, ag::transpose(token_mlp_.forward(ctx, y), 1, 2));
  return ag::add(x, channel_mlp_.forward(ctx, norm2_.forward(ctx, x)));
}

MultiheadAttention::MultiheadAttention(Registry& reg, const std::string& name, int64_t dim, int heads)
    : q_(reg, join(name, "q_proj"), dim, dim),
      k_(reg, join(name, "k_proj"), dim, dim),
      v_(reg, join(name, "v_proj"), dim, dim),
      out_(reg, join(name, "out_proj"), dim, dim),
      heads_(heads) {}

MultiheadAttention::KV MultiheadAttention::project_kv(Context& ctx, Var memory) const {
  return {k_.forward(ctx, memory), v_.forward(ctx, memory)};
}

Var MultiheadAttention::attend(Context& ctx, Var q_in, const KV& kv, const Tensor<float>& key_mask, int64_t block) const {
  ag::AttentionOptions opt;
  opt.heads = heads_;
  opt.q_group = opt.k_group = block;
  return out_.forward(ctx, ag::attention(q_.forward(ctx, q_in), kv.k, kv.v, key_mask, opt));
}

TimestepEmbedder::TimestepEmbedder(Registry& reg, const std::string& name, int64_t dim, int freq_dim, double time_scale)
    : fc1_(reg, join(name, "fc1"), freq_dim, dim), fc2_(reg, join(name, "fc2"), dim, dim), freq_dim_(freq_dim),
      time_scale_(time_scale) {}

Var TimestepEmbedder::forward(Context& ctx, Var t) const {
  Var e = ag::timestep_embedding(t, freq_dim_, 1e4, time_scale_);
  return fc2_.forward(ctx, ag::silu(fc1_.forward(ctx, e)));
}

}  // namespace tddm::nn
