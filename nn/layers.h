// Building blocks, each mapping onto its PyTorch namesake: Linear, LayerNorm, Mlp (timm's
// Linear-GELU-Linear with dropout), MixerBlock, MultiheadAttention, TimestepEmbedder.
#pragma once
#include "autograd/ops.h"
#include "nn/registry.h"

namespace tddm::nn {

class Linear {
 public:
  Linear() = default;
  // weight [out, in] Xavier-uniform (or `init`), bias [out] zero.
  Linear(Registry& reg, const std::string& name, int64_t in, int64_t out, bool bias = true, Init init = Init::XavierUniform);
  Var forward(Context& ctx, Var x) const;
  int64_t in_features = 0, out_features = 0;

 private:
  Param weight_, bias_;
};

class LayerNorm {
 public:
  LayerNorm() = default;
  LayerNorm(Registry& reg, const std::string& name, int64_t dim, double eps = 1e-5, bool affine = true);
  Var forward(Context& ctx, Var x) const;

 private:
  Param weight_, bias_;
  double eps_ = 1e-5;
};

enum class Gelu { Erf, Tanh };

// fc1 -> GELU -> dropout -> fc2 -> dropout (timm's Mlp).
class Mlp {
 public:
  Mlp() = default;
  Mlp(Registry& reg, const std::string& name, int64_t in, int64_t hidden, int64_t out, double dropout = 0.0,
      Gelu gelu = Gelu::Erf, Init out_init = Init::XavierUniform);
  Var forward(Context& ctx, Var x) const;

 private:
  Linear fc1_, fc2_;
  double dropout_ = 0;
  Gelu gelu_ = Gelu::Erf;
};

Var apply_dropout(Context& ctx, Var x, double p);

// MLP-Mixer block on x [B, tokens, channels]:
//   x += token_mlp(LN(x) transposed to [B, channels, tokens]) transposed back;  x += channel_mlp(LN(x))
class MixerBlock {
 public:
  MixerBlock() = default;
  MixerBlock(Registry& reg, const std::string& name, int64_t tokens, int64_t channels, double dropout);
  Var forward(Context& ctx, Var x) const;

 private:
  LayerNorm norm1_, norm2_;
  Mlp token_mlp_, channel_mlp_;
};

// Multi-head attention with separate q/k/v projections and an output projection.
class MultiheadAttention {
 public:
  struct KV {
    Var k, v;
  };
  MultiheadAttention() = default;
  MultiheadAttention(Registry& reg, const std::string& name, int64_t dim, int heads);
  // Keys and values of a memory [B, Tk, D], reusable across calls (cross-attention caches).
  KV project_kv(Context& ctx, Var memory) const;
  // q_in [B, Tq, D] attends to kv; key_mask [B, Tk] (nonzero = visible) or empty; block > 0 limits
  // attention to blocks of `block` tokens (queries and keys alike).
  Var attend(Context& ctx, Var q_in, const KV& kv, const Tensor<float>& key_mask, int64_t block = 0) const;
  Var forward(Context& ctx, Var q_in, Var memory, const Tensor<float>& key_mask, int64_t block = 0) const {
    return attend(ctx, q_in, project_kv(ctx, memory), key_mask, block);
  }

 private:
  Linear q_, k_, v_, out_;
  int heads_ = 1;
};

// DiT's timestep embedder: sinusoidal(t * scale, freq_dim) -> Linear -> SiLU -> Linear.
class TimestepEmbedder {
 public:
  TimestepEmbedder() = default;
  TimestepEmbedder(Registry& reg, const std::string& name, int64_t dim, int freq_dim = 256, double time_scale = 1.0);
  // t [N] timesteps -> [N, dim]
  Var forward(Context& ctx, Var t) const;

 private:
  Linear fc1_, fc2_;
  int freq_dim_ = 256;
  double time_scale_ = 1.0;
};

}  // namespace tddm::nn
