// The smallest model the fuzzers load weights, checkpoints and model folders into: reading is what
// is fuzzed, so the model is as small as the config allows (a few thousand parameters).
#pragma once
#include "data/anchors.h"
#include "nn/config.h"

namespace tddm::fuzz {

inline nn::ModelConfig tiny_model_config() {
  nn::ModelConfig cfg;
  cfg.hidden = 8, cfg.heads = 2, cfg.encoder.fusion_depth = 1, cfg.decoder.depth = 1;
  cfg.encoder.mixer_depth = 1, cfg.encoder.agent_channels = 8, cfg.encoder.agent_tokens = 8;
  cfg.encoder.lane_channels = 8, cfg.encoder.lane_tokens = 8;
  cfg.route.channels = 8, cfg.route.tokens = 8;
  cfg.decoder.anchors = 4, cfg.decoder.mlp_ratio = 1, cfg.decoder.time_freq_dim = 16;
  return cfg;
}

// k straight anchors of 80 steps, a speed per anchor: valid, so a fuzzed config reaches the weights.
inline data::Anchors straight_anchors(int k) {
  data::Anchors anchors;
  anchors.k = k;
  anchors.metres.assign(size_t(k) * 80 * 4, 0.0f);
  for (int a = 0; a < k; ++a)
    for (int t = 0; t < 80; ++t) {
      float* p = &anchors.metres[(size_t(a) * 80 + t) * 4];
      p[0] = 0.5f * float(t + 1) * float(a + 1), p[2] = 1.0f;
    }
  anchors.sizes.assign(size_t(k), 1);
  return anchors;
}

}  // namespace tddm::fuzz
