// Diffusion Planner's scene encoder and route encoder (Diffusion Planner's paper, appendix A), reading normalized scene
// tensors. Padded agents, static objects and lanes are skipped (not only masked): only valid rows go
// through the per-object networks, and their results are scattered back into zero slots.
#pragma once
#include <vector>

#include "nn/config.h"
#include "nn/layers.h"

namespace tddm::nn {

// Normalized scene tensors of a batch (row-major views with a leading batch axis; slot counts as in
// docs/scene-tensors.md). The model reads the first max_* slots of each key.
struct SceneInputs {
  int64_t batch = 0;
  const float* neighbor_agents_past = nullptr;   // [B, 32, 21, 11]
  const float* static_objects = nullptr;         // [B, 5, 10]
  const float* lanes = nullptr;                  // [B, 70, 20, 12]
  const float* lanes_speed_limit = nullptr;      // [B, 70, 1]
  const float* lanes_has_speed_limit = nullptr;  // [B, 70, 1], 0 / 1
  const float* route_lanes = nullptr;            // [B, 25, 20, 12]
  const float* ego_current_state = nullptr;      // [B, 10]
  // Slots per sample in the arrays above.
  int agent_slots = 32, static_slots = 5, lane_slots = 70, route_slots = 25;
};

// The same scene tensors as nodes of a tape, [B, slots, ...] each (the dense path's inputs, and the
// ONNX encoder graph's inputs): SceneInputs' seven arrays with their batch and slot axes.
struct SceneVars {
  Var neighbor_agents_past, static_objects, lanes, lanes_speed_limit, lanes_has_speed_limit, route_lanes,
      ego_current_state;
};
// Constants over the arrays of `in` (no copy).
SceneVars scene_vars(Tape<float>& tape, const SceneInputs& in);

// What the decoder attends to: tokens [B, T, D] with a key mask [B, T] (1 = a real object), and one
// route vector [B, D] per scene.
struct Encoded {
  Var tokens;
  Tensor<float> key_mask;
  Var route;
  Var mask;  // the key mask as a node (the dense path only; its value is key_mask)
  int64_t batch() const { return tokens.dim(0); }
};

// Mixer-based encoder of a set of polylines/histories: per-row Mlp over features, Mlp over points,
// mixer blocks, mean over tokens. Shared by agents, lanes and the route.
class MixerEncoder {
 public:
  MixerEncoder() = default;
  MixerEncoder(Registry& reg, const std::string& name, int64_t features, int64_t points, int64_t channels,
               int64_t tokens, int depth, double dropout);
  // x [N, points, features] -> [N, channels]
  Var forward(Context& ctx, Var x) const;

 private:
  Mlp channel_pre_project_, token_pre_project_;
  std::vector<MixerBlock> mixer_;
};

class AgentEncoder {
 public:
  AgentEncoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  // -> [B, max_agents, D], zero rows for absent agents; valid[b * max_agents + p] set.
  Var forward(Context& ctx, const SceneInputs& in, std::vector<uint8_t>& valid) const;
  // Dense path (encoder_dense.cpp): every slot encoded, absent ones zeroed by the mask.
  // agents [B, slots, 21, 11] -> [B, max_agents, D]; valid [B, max_agents] (1 = present).
  Var forward_dense(Context& ctx, Var agents, Var& valid) const;

 private:
  const ModelConfig& cfg_;
  MixerEncoder mixer_;
  Linear type_emb_;
  LayerNorm norm_;
  Mlp emb_project_;
};

class StaticEncoder {
 public:
  StaticEncoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  Var forward(Context& ctx, const SceneInputs& in, std::vector<uint8_t>& valid) const;
  // static_objects [B, slots, 10] -> [B, max_static, D]; valid [B, max_static].
  Var forward_dense(Context& ctx, Var statics, Var& valid) const;

 private:
  const ModelConfig& cfg_;
  Mlp projection_;
};

class LaneEncoder {
 public:
  LaneEncoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  Var forward(Context& ctx, const SceneInputs& in, std::vector<uint8_t>& valid) const;
  // lanes [B, slots, 20, 12], speed limit and its flag [B, slots, 1] -> [B, max_lanes, D]; valid [B, max_lanes].
  Var forward_dense(Context& ctx, const SceneVars& in, Var& valid) const;

 private:
  const ModelConfig& cfg_;
  MixerEncoder mixer_;
  Linear speed_limit_emb_, traffic_emb_;
  Param unknown_speed_emb_;
  LayerNorm norm_;
  Mlp emb_project_;
};

// x += MHA(q = LN(x), k = v = x, key padding mask); x += Mlp(LN(x)); final LN.
class FusionEncoder {
 public:
  FusionEncoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  Var forward(Context& ctx, Var x, const Tensor<float>& key_mask) const;

 private:
  struct Block {
    LayerNorm norm1, norm2;
    MultiheadAttention attn;
    Mlp mlp;
  };
  std::vector<Block> blocks_;
  LayerNorm norm_;
  double dropout_;
};

class SceneEncoder {
 public:
  SceneEncoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  // tokens = [agents, static, lanes (, ego)] + position/type embedding, then fusion.
  Var forward(Context& ctx, const SceneInputs& in, Tensor<float>& key_mask) const;
  // The same function as one graph of ops from the raw tensors (no host-side selection of present
  // slots): what the ONNX export traces. mask [B, T] is the key mask as a node.
  Var forward_dense(Context& ctx, const SceneVars& in, Var& mask) const;

 private:
  Var position_embedding(Context& ctx, const SceneInputs& in, const std::vector<uint8_t>& valid) const;
  Var position_embedding_dense(Context& ctx, const SceneVars& in, Var valid) const;

  const ModelConfig& cfg_;
  AgentEncoder agents_;
  StaticEncoder static_;
  LaneEncoder lanes_;
  Linear pos_emb_;
  Mlp ego_state_;
  FusionEncoder fusion_;
};

class RouteEncoder {
 public:
  RouteEncoder(Registry& reg, const std::string& name, const ModelConfig& cfg);
  // -> [B, D]; zero for scenes without route lanes.
  Var forward(Context& ctx, const SceneInputs& in) const;
  Var forward_dense(Context& ctx, Var route_lanes) const;  // route_lanes [B, slots, 20, 12]

 private:
  const ModelConfig& cfg_;
  MixerEncoder mixer_;
  LayerNorm norm_;
  Mlp emb_project_;
};

}  // namespace tddm::nn

namespace tddm::nn {

// A view of any batch type with the section-1 keys as contiguous float vectors (data::SceneBatch):
// templated so that nn needs no dependency on data.
template <class Batch>
SceneInputs scene_inputs(const Batch& b) {
  SceneInputs in;
  in.batch = b.size;
  in.neighbor_agents_past = b.neighbor_agents_past.data();
  in.static_objects = b.static_objects.data();
  in.lanes = b.lanes.data();
  in.lanes_speed_limit = b.lanes_speed_limit.data();
  in.lanes_has_speed_limit = b.lanes_has_speed_limit.data();
  in.route_lanes = b.route_lanes.data();
  in.ego_current_state = b.ego_current_state.data();
  return in;
}

}  // namespace tddm::nn
