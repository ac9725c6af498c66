#include "nn/model.h"

#include "util/error.h"
#include "util/memory.h"

namespace tddm::nn {

TddmModel::TddmModel(const ModelConfig& cfg)
    : cfg_(cfg), encoder_(reg_, "encoder", cfg_), route_(reg_, "route_encoder", cfg_), decoder_(reg_, "decoder", cfg_) {
  // Checked before finalize() allocates weights and gradients: a config far too wide must name its
  // sizes, not end in bad_alloc.
  const double bytes = double(reg_.count()) * 2 * sizeof(float), limit = physical_memory_bytes();
  TDDM_CHECK(bytes <= limit, "model config: ", reg_.count(), " parameters (hidden ", cfg.hidden, ", decoder.depth ",
             cfg.decoder.depth, ", decoder.mlp_ratio ", cfg.decoder.mlp_ratio, ") need ", bytes / 1e9,
             " GB for weights and gradients, more than this machine's ", limit / 1e9, " GB of memory");
  reg_.finalize();
  reg_.initialize(0);
}

Encoded TddmModel::encode(Context& ctx, const SceneInputs& in) const {
  Encoded e;
  e.tokens = encoder_.forward(ctx, in, e.key_mask);
  e.route = route_.forward(ctx, in);
  return e;
}

Encoded TddmModel::encode_dense(Context& ctx, const SceneVars& in) const {
  Encoded e;
  e.tokens = encoder_.forward_dense(ctx, in, e.mask);
  e.key_mask = e.mask.value();
  e.route = route_.forward_dense(ctx, in.route_lanes);
  return e;
}

TddmModel::Counts TddmModel::counts() const {
  Counts c;
  c.agents = reg_.count("encoder.agent.");
  c.statics = reg_.count("encoder.static.");
  c.lanes = reg_.count("encoder.lane.");
  c.fusion = reg_.count("encoder.fusion.");
  c.position_embedding = reg_.count("encoder.pos_emb.");
  c.ego_state_token = reg_.count("encoder.ego_state.");
  c.encoder = reg_.count("encoder.");
  c.route_encoder = reg_.count("route_encoder.");
  c.decoder = reg_.count("decoder.");
  c.total = reg_.count();
  return c;
}

}  // namespace tddm::nn
