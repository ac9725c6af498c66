// TDDM's anchor-based DiT decoder (the paper's section 4.1): trajectory tokenization into N segments in G
// groups, per-group conditioning y_g = F_time(t_g) + F_navi(route), TD-AdaLN (one adaLN network per
// group) or one shared adaLN, adaLN-Zero blocks with cross-attention to the scene, per-group final
// layer decoding L + 1 points per segment, and a score head giving one logit per anchor.
#pragma once
#include <vector>

#include "nn/config.h"
#include "nn/encoder.h"
#include "nn/layers.h"

namespace tddm::nn {

struct DecoderOutput {
  Var traj;    // [B, M, N (L + 1), 4] clean trajectories (x0), normalized
  Var logits;  // [B, M]
};

// Conditioning networks for k modulation tensors: one Linear(D, k * D / G) per group (channel layout),
// one Linear(D, k * D) per group (sequence layout), or one shared Linear(D, k * D) (TD-AdaLN off).
class AdaLN {
 public:
  AdaLN() = default;
  AdaLN(Registry& reg, const std::string& name, const ModelConfig& cfg, int k);
  // silu_y [R, G', D] (G' = G with TD-AdaLN, else 1) -> k tensors [R, P, D] for modulate / gated
  // residual: P = 1 in the channel layout or without TD-AdaLN (groups concatenated along channels),
  // P = G in the sequence layout.
  std::vector<Var> forward(Context& ctx, Var silu_y) const;

 private:
  std::vector<Linear> nets_;
  int k_ = 0, groups_ = 1;
  int64_t D_ = 0;
  bool channel_ = true, td_ = true;
};

class DecoderBlock {
 public:
  DecoderBlock(Registry& reg, const std::string& name, const ModelConfig& cfg);
  MultiheadAttention::KV cross_kv(Context& ctx, Var scene_tokens) const { return cross_attn_.project_kv(ctx, scene_tokens); }
  // x [B * M, Ta, D]
  Var forward(Context& ctx, Var x, Var silu_y, const MultiheadAttention::KV& kv, const Tensor<float>& key_mask,
              int64_t batch) const;

 private:
  const ModelConfig& cfg_;
  AdaLN adaln_;
  LayerNorm norm_cross_;  // the modulated norms are fused into layernorm_modulate (no parameters)
  MultiheadAttention self_attn_, cross_attn_;
  Mlp mlp_;
};

class Decoder {
 public:
  // Cross-attention keys and values of the scene tokens, one pair per block: computed once per
  // planning call and reused by every solver step.
  struct Cache {
    std::vector<MultiheadAttention::KV> kv;
  };

  Decoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  Cache precompute(Context& ctx, const Encoded& enc) const;
  // noisy [B, M, 80, 4] (normalized x_t of each anchor); t [B * M * G] (timestep per anchor and group).
  DecoderOutput forward(Context& ctx, const Encoded& enc, const Cache& cache, Var noisy, const std::vector<float>& t) const;
  // t as a node [B * M * G].
  DecoderOutput forward(Context& ctx, const Encoded& enc, const Cache& cache, Var noisy, Var t) const;

 private:
  Var embed_segments(Context& ctx, Var noisy) const;
  Var conditioning(Context& ctx, const Encoded& enc, Var t, int64_t M) const;
  Var final_layer(Context& ctx, Var x, Var silu_y) const;

  const ModelConfig& cfg_;
  Param segment_pos_;
  Mlp pre_project_;
  TimestepEmbedder time_embed_;
  std::vector<DecoderBlock> blocks_;
  AdaLN final_adaln_;
  std::vector<Mlp> final_ffn_;
  Mlp score_;
};

}  // namespace tddm::nn
