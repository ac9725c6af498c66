// The TDDM model: scene encoder + route encoder + anchor DiT decoder, all parameters in one registry
// under the names "encoder.*", "route_encoder.*", "decoder.*". Anchors [M, 80, 4] (normalized
// x, y, cos, sin) are data held beside the weights, not parameters.
#pragma once
#include <memory>

#include "nn/decoder.h"
#include "nn/encoder.h"

namespace tddm::nn {

class TddmModel {
 public:
  explicit TddmModel(const ModelConfig& cfg);
  TddmModel(const TddmModel&) = delete;
  TddmModel& operator=(const TddmModel&) = delete;

  const ModelConfig& config() const { return cfg_; }
  Registry& params() { return reg_; }
  const Registry& params() const { return reg_; }
  // Fills every parameter from the seed (Xavier / zeros / ones / N(0, 0.02), as DiT and Diffusion Planner initialize).
  void initialize(uint64_t seed) { reg_.initialize(seed); }

  // Scene tokens with their key mask, and the route vector.
  Encoded encode(Context& ctx, const SceneInputs& in) const;
  // The same encoding as one graph from the raw tensors (nn/encoder_dense.cpp; the ONNX export).
  Encoded encode_dense(Context& ctx, const SceneVars& in) const;
  Decoder::Cache precompute(Context& ctx, const Encoded& enc) const { return decoder_.precompute(ctx, enc); }
  DecoderOutput decode(Context& ctx, const Encoded& enc, const Decoder::Cache& cache, Var noisy,
                       const std::vector<float>& t) const {
    return decoder_.forward(ctx, enc, cache, noisy, t);
  }
  // t as a node [B * M * G] (the ONNX export's graph input).
  DecoderOutput decode(Context& ctx, const Encoded& enc, const Decoder::Cache& cache, Var noisy, Var t) const {
    return decoder_.forward(ctx, enc, cache, noisy, t);
  }

  // Parameter counts per part: encoder parts on their own, then the top-level modules.
  struct Counts {
    int64_t agents, statics, lanes, fusion, position_embedding, ego_state_token, encoder, route_encoder, decoder, total;
  };
  Counts counts() const;

 private:
  ModelConfig cfg_;
  Registry reg_;
  SceneEncoder encoder_;
  RouteEncoder route_;
  Decoder decoder_;
};

}  // namespace tddm::nn
