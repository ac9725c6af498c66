// The model's configuration: every width, depth, cap and switch of the encoder and decoder.
// configs/model/paper.json holds the paper's values (also the defaults here); unknown keys, wrong
// types and impossible combinations are errors that name the key.
#pragma once
#include <string>

#include "util/config.h"

namespace tddm::nn {

struct EncoderConfig {
  int mixer_depth = 3, fusion_depth = 3;
  int agent_channels = 128, agent_tokens = 64;  // inner widths of the agent encoder
  int lane_channels = 128, lane_tokens = 64;    // inner widths of the lane encoder
  int max_agents = 32, max_static = 5, max_lanes = 70;
  double dropout = 0.1;
  bool ego_state_token = false;
  // Below this ego speed (m/s) the token's kinematics are zeroed, in training and inference (the
  // caller applies it to the raw sample: data::InputRules). 0: never.
  double ego_state_min_speed = 0.0;
  // The token's (y, cos, sin) carry the ego's pose relative to the nearest route lane (data::InputRules).
  bool ego_route_pose = false;
};

struct RouteConfig {
  int max_route_lanes = 25;
  int channels = 64, tokens = 32, mixer_depth = 1;
};

struct DecoderConfig {
  int depth = 3;
  int anchors = 20;     // M
  int segments = 4;     // N (divides 80)
  int groups = 2;       // G (divides N)
  std::string layout = "channel";  // "channel" (paper) or "sequence"
  bool td_adaln = true;
  bool cross_anchor_attention = false;
  int mlp_ratio = 4;
  int time_freq_dim = 256;
  double time_scale = 1.0;  // t is fed to the sinusoidal embedding as t * time_scale
};

struct ModelConfig {
  int hidden = 192;  // D
  int heads = 6;
  int future = 80;   // waypoints per trajectory
  int past = 21;     // agent history frames
  int lane_points = 20;
  EncoderConfig encoder;
  RouteConfig route;
  DecoderConfig decoder;

  int segment_len() const { return future / decoder.segments; }  // L
  bool channel_layout() const { return decoder.layout == "channel"; }
  int scene_tokens() const {
    return encoder.max_agents + encoder.max_static + encoder.max_lanes + (encoder.ego_state_token ? 1 : 0);
  }

  // The defaults as JSON: also the schema that user files are checked against.
  static json defaults();
  // Resolves user JSON over the defaults and validates; `source` names the file in errors.
  static ModelConfig from_json(const json& user, const std::string& source);
  json to_json() const;
  void validate(const std::string& source) const;
};

// Reads a model config file (with "include" and key=value overrides).
ModelConfig load_model_config(const std::string& path, const std::vector<std::string>& overrides = {});

}  // namespace tddm::nn
