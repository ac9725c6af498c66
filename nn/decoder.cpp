#include "nn/decoder.h"

#include "util/error.h"

namespace tddm::nn {

namespace ag = tddm::ag;

// ---------------------------------------------------------------------------------------------
AdaLN::AdaLN(Registry& reg, const std::string& name, const ModelConfig& cfg, int k)
    : k_(k), groups_(cfg.decoder.groups), D_(cfg.hidden), channel_(cfg.channel_layout()), td_(cfg.decoder.td_adaln) {
  if (!td_) {
    nets_.emplace_back(reg, name, D_, k * D_, true, Init::Zeros);
    return;
  }
  const int64_t width = channel_ ? k * D_ / groups_ : k * D_;
  for (int g = 0; g < groups_; ++g) nets_.emplace_back(reg, join(name, std::to_string(g)), D_, width, true, Init::Zeros);
}

std::vector<Var> AdaLN::forward(Context& ctx, Var silu_y) const {
  std::vector<Var> mods;
  if (!td_) {  // one network: [R, 1, k D] -> k x [R, 1, D]
    Var out = nets_[0].forward(ctx, silu_y);
    for (int i = 0; i < k_; ++i) mods.push_back(ag::slice(out, 2, i * D_, D_));
    return mods;
  }
  std::vector<Var> per_group;
  for (int g = 0; g < groups_; ++g) per_group.push_back(nets_[g].forward(ctx, ag::slice(silu_y, 1, g, 1)));  // [R, 1, w]
  if (channel_) {
    // Modulation i = the groups' i-th chunks side by side along channels: [R, 1, D].
    const int64_t Dg = D_ / groups_;
    for (int i = 0; i < k_; ++i) {
      std::vector<Var> chunks;
      for (int g = 0; g < groups_; ++g) chunks.push_back(ag::slice(per_group[g], 2, i * Dg, Dg));
      mods.push_back(groups_ == 1 ? chunks[0] : ag::concat(chunks, 2));
    }
  } else {
    // Modulation i per group at full width: [R, G, D]; tokens of group g use row g.
    Var all = groups_ == 1 ? per_group[0] : ag::concat(per_group, 1);  // [R, G, k D]
    for (int i = 0; i < k_; ++i) mods.push_back(ag::slice(all, 2, i * D_, D_));
  }
  return mods;
}

// ---------------------------------------------------------------------------------------------
DecoderBlock::DecoderBlock(Registry& reg, const std::string& name, const ModelConfig& cfg)
    : cfg_(cfg),
      adaln_(reg, join(name, "adaLN"), cfg, 6),
      norm_cross_(reg, join(name, "norm_cross"), cfg.hidden, 1e-5, true),
      self_attn_(reg, join(name, "self_attn"), cfg.hidden, cfg.heads),
      cross_attn_(reg, join(name, "cross_attn"), cfg.hidden, cfg.heads),
      mlp_(reg, join(name, "mlp"), cfg.hidden, int64_t(cfg.decoder.mlp_ratio) * cfg.hidden, cfg.hidden, 0.0, Gelu::Tanh) {}

// x += g1 * SelfAttn(modulate(LN(x), s1, c1));  x += CrossAttn(LN(x), scene);  x += g2 * MLP(modulate(LN(x), s2, c2))
Var DecoderBlock::forward(Context& ctx, Var x, Var silu_y, const MultiheadAttention::KV& kv, const Tensor<float>& key_mask,
                          int64_t batch) const {
  const std::vector<Var> m = adaln_.forward(ctx, silu_y);
  const Var &shift_msa = m[0], &scale_msa = m[1], &gate_msa = m[2];  // DiT's names
  const Var &shift_mlp = m[3], &scale_mlp = m[4], &gate_mlp = m[5];
  const int64_t R = x.dim(0), Ta = x.dim(1), D = x.dim(2), M = R / batch;
  Var h = ag::layernorm_modulate(x, shift_msa, scale_msa, 1e-6);
  Var a;
  if (cfg_.decoder.cross_anchor_attention) {
    Var hs = ag::reshape(h, Shape{batch, M * Ta, D});
    a = ag::reshape(self_attn_.forward(ctx, hs, hs, Tensor<float>()), Shape{R, Ta, D});
  } else {
    a = self_attn_.forward(ctx, h, h, Tensor<float>());  // within each anchor's tokens
  }
  x = ag::gated_residual(x, gate_msa, a);
  // Cross-attention: all anchors of a scene query the same scene tokens in one call.
  Var q = ag::reshape(norm_cross_.forward(ctx, x), Shape{batch, M * Ta, D});
  x = ag::add(x, ag::reshape(cross_attn_.attend(ctx, q, kv, key_mask), Shape{R, Ta, D}));
  h = ag::layernorm_modulate(x, shift_mlp, scale_mlp, 1e-6);
  return ag::gated_residual(x, gate_mlp, mlp_.forward(ctx, h));
}

// ---------------------------------------------------------------------------------------------
Decoder::Decoder(Registry& reg, const std::string& name, const ModelConfig& cfg)
    : cfg_(cfg),
      segment_pos_(reg.declare(join(name, "segment_pos.weight"), Shape{cfg.decoder.segments, int64_t(cfg.segment_len()) * 4},
                               Init::Normal002)),
      pre_project_(reg, join(name, "pre_project"), int64_t(cfg.segment_len()) * 4, cfg.hidden,
                   cfg.channel_layout() ? cfg.hidden / cfg.decoder.groups : cfg.hidden, 0.0, Gelu::Tanh),
      time_embed_(reg, join(name, "time_embed"), cfg.hidden, cfg.decoder.time_freq_dim, cfg.decoder.time_scale),
      final_adaln_(reg, join(name, "final.adaLN"), cfg, 2),
      score_(reg, join(name, "score"), cfg.hidden, cfg.hidden, 1, 0.0, Gelu::Tanh) {
  for (int i = 0; i < cfg.decoder.depth; ++i) blocks_.emplace_back(reg, join(name, "blocks." + std::to_string(i)), cfg);
  const int64_t in = cfg.channel_layout() ? cfg.hidden / cfg.decoder.groups : cfg.hidden;
  const int64_t out = int64_t(cfg.segment_len() + 1) * 4;
  for (int g = 0; g < cfg.decoder.groups; ++g)
    final_ffn_.emplace_back(reg, join(name, "final.ffn." + std::to_string(g)), in, cfg.hidden, out, 0.0, Gelu::Tanh, Init::Zeros);
}

Decoder::Cache Decoder::precompute(Context& ctx, const Encoded& enc) const {
  Cache c;
  for (const auto& b : blocks_) c.kv.push_back(b.cross_kv(ctx, enc.tokens));
  return c;
}

// noisy [B, M, 80, 4] -> segments [R, N, L * 4] + segment embedding -> F_pre -> tokens [R, Ta, D]
Var Decoder::embed_segments(Context& ctx, Var noisy) const {
  const int64_t R = noisy.dim(0) * noisy.dim(1), N = cfg_.decoder.segments, G = cfg_.decoder.groups, L = cfg_.segment_len();
  Var seg = ag::add(ag::reshape(noisy, Shape{R, N, L * 4}), ctx.use(segment_pos_));
  Var h = pre_project_.forward(ctx, seg);  // [R, N, D / G] (channel) or [R, N, D] (sequence)
  if (!cfg_.channel_layout()) return h;
  // Segment n = g (N / G) + j of group g becomes channel slice g of token j.
  const int64_t Ta = N / G, Dg = cfg_.hidden / G;
  h = ag::permute(ag::reshape(h, Shape{R, G, Ta, Dg}), {0, 2, 1, 3});
  return ag::reshape(h, Shape{R, Ta, int64_t(cfg_.hidden)});
}

// y_g = F_time(t_g) + F_navi(route): [R, G, D]; without TD-AdaLN one y from the mean timestep: [R, 1, D].
Var Decoder::conditioning(Context& ctx, const Encoded& enc, Var t, int64_t M) const {
  const int64_t B = enc.batch(), G = cfg_.decoder.groups, D = cfg_.hidden;
  const int64_t Gy = cfg_.decoder.td_adaln ? G : 1;
  Var times = cfg_.decoder.td_adaln ? t : ag::mean(ag::reshape(t, Shape{B * M, G}), 1);  // [B M Gy]
  Var y = ag::reshape(time_embed_.forward(ctx, times), Shape{B, M, Gy, D});
  y = ag::add(y, ag::reshape(enc.route, Shape{B, 1, 1, D}));
  return ag::reshape(y, Shape{B * M, Gy, D});
}

// Per-group adaLN (shift, scale) then the group's FFN on its segments: [R, N, (L + 1) 4].
Var Decoder::final_layer(Context& ctx, Var x, Var silu_y) const {
  const std::vector<Var> m = final_adaln_.forward(ctx, silu_y);
  Var h = ag::layernorm_modulate(x, m[0], m[1], 1e-6);
  const int64_t R = x.dim(0), Ta = x.dim(1), G = cfg_.decoder.groups, N = cfg_.decoder.segments;
  std::vector<Var> parts;
  if (cfg_.channel_layout()) {
    const int64_t Dg = cfg_.hidden / G;
    Var hg = ag::reshape(h, Shape{R, Ta, G, Dg});
    for (int64_t g = 0; g < G; ++g)
      parts.push_back(final_ffn_[g].forward(ctx, ag::reshape(ag::slice(hg, 2, g, 1), Shape{R, Ta, Dg})));
  } else {
    for (int64_t g = 0; g < G; ++g) parts.push_back(final_ffn_[g].forward(ctx, ag::slice(h, 1, g * (N / G), N / G)));
  }
  return G == 1 ? parts[0] : ag::concat(parts, 1);
}

DecoderOutput Decoder::forward(Context& ctx, const Encoded& enc, const Cache& cache, Var noisy, const std::vector<float>& t) const {
  return forward(ctx, enc, cache, noisy, ctx.tape.constant_copy(t.data(), Shape{int64_t(t.size())}));
}

DecoderOutput Decoder::forward(Context& ctx, const Encoded& enc, const Cache& cache, Var noisy, Var t) const {
  const int64_t B = enc.batch(), M = noisy.dim(1), N = cfg_.decoder.segments, G = cfg_.decoder.groups;
  TDDM_CHECK(noisy.ndim() == 4 && noisy.dim(0) == B && noisy.dim(2) == cfg_.future && noisy.dim(3) == 4,
             "decoder: noisy anchors ", noisy.shape().str(), " must be [", B, ", M, ", cfg_.future, ", 4]");
  TDDM_CHECK(t.ndim() == 1 && t.dim(0) == B * M * G, "decoder: timesteps ", t.shape().str(), " for [", B, ", ", M, ", ", G, "]");
  Var silu_y = ag::silu(conditioning(ctx, enc, t, M));
  Var x = embed_segments(ctx, noisy);
  for (size_t i = 0; i < blocks_.size(); ++i) x = blocks_[i].forward(ctx, x, silu_y, cache.kv[i], enc.key_mask, B);
  Var logits = ag::reshape(score_.forward(ctx, ag::mean(x, 1)), Shape{B, M});
  const int64_t P = cfg_.segment_len() + 1;
  Var traj = ag::reshape(final_layer(ctx, x, silu_y), Shape{B, M, N * P, 4});
  return {traj, logits};
}

}  // namespace tddm::nn
