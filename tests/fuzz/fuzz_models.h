// The smallest model the fuzzers load weights, checkpoints and model folders into: reading is what
// is fuzzed, so the model is as small as the config allows (a few thousand parameters).
#pragma once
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

}  // namespace tddm::fuzz
