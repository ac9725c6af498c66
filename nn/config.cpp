#include "nn/config.h"

#include <cmath>

#include "util/error.h"

namespace tddm::nn {

json ModelConfig::to_json() const {
  return {
      {"hidden", hidden},
      {"heads", heads},
      {"future", future},
      {"past", past},
      {"lane_points", lane_points},
      {"encoder",
       {{"mixer_depth", encoder.mixer_depth},
        {"fusion_depth", encoder.fusion_depth},
        {"agent_channels", encoder.agent_channels},
        {"agent_tokens", encoder.agent_tokens},
        {"lane_channels", encoder.lane_channels},
        {"lane_tokens", encoder.lane_tokens},
        {"max_agents", encoder.max_agents},
        {"max_static", encoder.max_static},
        {"max_lanes", encoder.max_lanes},
        {"dropout", encoder.dropout},
        {"ego_state_token", encoder.ego_state_token},
        {"ego_state_min_speed", encoder.ego_state_min_speed}}},
      {"route",
       {{"max_route_lanes", route.max_route_lanes},
        {"channels", route.channels},
        {"tokens", route.tokens},
        {"mixer_depth", route.mixer_depth}}},
      {"decoder",
       {{"depth", decoder.depth},
        {"anchors", decoder.anchors},
        {"segments", decoder.segments},
        {"groups", decoder.groups},
        {"layout", decoder.layout},
        {"td_adaln", decoder.td_adaln},
        {"cross_anchor_attention", decoder.cross_anchor_attention},
        {"mlp_ratio", decoder.mlp_ratio},
        {"time_freq_dim", decoder.time_freq_dim},
        {"time_scale", decoder.time_scale}}},
  };
}

json ModelConfig::defaults() { return ModelConfig{}.to_json(); }

ModelConfig ModelConfig::from_json(const json& user, const std::string& source) {
  const json j = resolve_config(defaults(), user, source);
  ModelConfig c;
  auto gi = [&](const char* key) { return get<int>(j, key, source); };
  c.hidden = gi("hidden");
  c.heads = gi("heads");
  c.future = gi("future");
  c.past = gi("past");
  c.lane_points = gi("lane_points");
  c.encoder.mixer_depth = gi("encoder.mixer_depth");
  c.encoder.fusion_depth = gi("encoder.fusion_depth");
  c.encoder.agent_channels = gi("encoder.agent_channels");
  c.encoder.agent_tokens = gi("encoder.agent_tokens");
  c.encoder.lane_channels = gi("encoder.lane_channels");
  c.encoder.lane_tokens = gi("encoder.lane_tokens");
  c.encoder.max_agents = gi("encoder.max_agents");
  c.encoder.max_static = gi("encoder.max_static");
  c.encoder.max_lanes = gi("encoder.max_lanes");
  c.encoder.dropout = get<double>(j, "encoder.dropout", source);
  c.encoder.ego_state_token = get<bool>(j, "encoder.ego_state_token", source);
  c.encoder.ego_state_min_speed = get<double>(j, "encoder.ego_state_min_speed", source);
  c.route.max_route_lanes = gi("route.max_route_lanes");
  c.route.channels = gi("route.channels");
  c.route.tokens = gi("route.tokens");
  c.route.mixer_depth = gi("route.mixer_depth");
  c.decoder.depth = gi("decoder.depth");
  c.decoder.anchors = gi("decoder.anchors");
  c.decoder.segments = gi("decoder.segments");
  c.decoder.groups = gi("decoder.groups");
  // An untokenized trajectory (one segment) has one timestep group, whatever decoder.groups says for
  // tokenized ones: a token-count sweep sets decoder.segments alone.
  if (c.decoder.segments == 1) c.decoder.groups = 1;
  c.decoder.layout = get<std::string>(j, "decoder.layout", source);
  c.decoder.td_adaln = get<bool>(j, "decoder.td_adaln", source);
  c.decoder.cross_anchor_attention = get<bool>(j, "decoder.cross_anchor_attention", source);
  c.decoder.mlp_ratio = gi("decoder.mlp_ratio");
  c.decoder.time_freq_dim = gi("decoder.time_freq_dim");
  c.decoder.time_scale = get<double>(j, "decoder.time_scale", source);
  c.validate(source);
  return c;
}

void ModelConfig::validate(const std::string& source) const {
  auto positive = [&](int v, const char* key) { TDDM_CHECK(v > 0, source, ": key '", key, "' must be positive, got ", v); };
  positive(hidden, "hidden");
  positive(heads, "heads");
  positive(future, "future");
  positive(encoder.mixer_depth, "encoder.mixer_depth");
  positive(encoder.agent_channels, "encoder.agent_channels");
  positive(encoder.agent_tokens, "encoder.agent_tokens");
  positive(encoder.lane_channels, "encoder.lane_channels");
  positive(encoder.lane_tokens, "encoder.lane_tokens");
  positive(encoder.max_agents, "encoder.max_agents");
  positive(encoder.max_lanes, "encoder.max_lanes");
  positive(route.max_route_lanes, "route.max_route_lanes");
  positive(route.channels, "route.channels");
  positive(route.tokens, "route.tokens");
  positive(decoder.depth, "decoder.depth");
  positive(decoder.anchors, "decoder.anchors");
  positive(decoder.segments, "decoder.segments");
  positive(decoder.groups, "decoder.groups");
  positive(decoder.mlp_ratio, "decoder.mlp_ratio");
  TDDM_CHECK(encoder.max_static >= 0 && encoder.fusion_depth >= 0 && route.mixer_depth >= 0, source,
             ": depths and encoder.max_static must not be negative");
  TDDM_CHECK(encoder.max_agents <= 32 && encoder.max_static <= 5 && encoder.max_lanes <= 70 && route.max_route_lanes <= 25,
             source, ": encoder caps exceed the scene tensors (32 agents, 5 static, 70 lanes, 25 route lanes)");
  TDDM_CHECK(hidden % heads == 0, source, ": key 'heads' (", heads, ") must divide 'hidden' (", hidden, ")");
  TDDM_CHECK(future % decoder.segments == 0, source, ": key 'decoder.segments' (", decoder.segments,
             ") must divide the ", future, " future waypoints");
  TDDM_CHECK(decoder.segments % decoder.groups == 0, source, ": key 'decoder.groups' (", decoder.groups,
             ") must divide 'decoder.segments' (", decoder.segments, ")");
  TDDM_CHECK(decoder.segments > 1 || decoder.groups == 1, source, ": key 'decoder.groups' must be 1 when decoder.segments = 1");
  TDDM_CHECK(decoder.layout == "channel" || decoder.layout == "sequence", source,
             ": key 'decoder.layout' must be \"channel\" or \"sequence\", got \"", decoder.layout, "\"");
  if (channel_layout())
    TDDM_CHECK(hidden % decoder.groups == 0, source, ": key 'decoder.groups' (", decoder.groups,
               ") must divide 'hidden' (", hidden, ") in the channel layout");
  TDDM_CHECK(decoder.time_freq_dim >= 2 && decoder.time_freq_dim % 2 == 0, source,
             ": key 'decoder.time_freq_dim' must be even and >= 2");
  TDDM_CHECK(encoder.dropout >= 0 && encoder.dropout < 1, source, ": key 'encoder.dropout' must be in [0, 1)");
  TDDM_CHECK(encoder.ego_state_min_speed >= 0 && std::isfinite(encoder.ego_state_min_speed), source,
             ": key 'encoder.ego_state_min_speed' must be a speed >= 0 (m/s)");
  TDDM_CHECK(encoder.ego_state_min_speed == 0 || encoder.ego_state_token, source,
             ": key 'encoder.ego_state_min_speed' needs 'encoder.ego_state_token'");
}

ModelConfig load_model_config(const std::string& path, const std::vector<std::string>& overrides) {
  json j = load_json_file(path);
  apply_overrides(j, overrides);
  return ModelConfig::from_json(j, path);
}

}  // namespace tddm::nn
