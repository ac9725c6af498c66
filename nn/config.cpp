#include "nn/config.h"

#include "data/anchors.h"

#include "util/error.h"
#include "util/fields.h"

namespace tddm::nn {

namespace {

// Documented upper bounds (docs/training.md, model.* sizes): far above any model this project trains, low enough that
// a typo (hidden=1e7) is an error naming the key instead of an allocation that cannot succeed.
constexpr int kMaxWidth = 16384, kMaxDepth = 256;

// Every model key, its member (the default is the member's initializer in config.h) and its range.
const Fields<ModelConfig>& model_fields() {
  using C = ModelConfig;
  static const Fields<C> f =
      Fields<C>()
          .add("hidden", &C::hidden, within(1, kMaxWidth))
          .add("heads", &C::heads, within(1, 256))
          .add("future", &C::future, within(1, kMaxWidth))
          .add("past", &C::past, within(1, kMaxWidth))
          .add("lane_points", &C::lane_points, within(1, kMaxWidth))
          .add_at<int>("encoder.mixer_depth", [](auto& c) -> auto& { return c.encoder.mixer_depth; }, within(1, kMaxDepth))
          .add_at<int>("encoder.fusion_depth", [](auto& c) -> auto& { return c.encoder.fusion_depth; }, within(0, kMaxDepth))
          .add_at<int>("encoder.agent_channels", [](auto& c) -> auto& { return c.encoder.agent_channels; }, within(1, kMaxWidth))
          .add_at<int>("encoder.agent_tokens", [](auto& c) -> auto& { return c.encoder.agent_tokens; }, within(1, kMaxWidth))
          .add_at<int>("encoder.lane_channels", [](auto& c) -> auto& { return c.encoder.lane_channels; }, within(1, kMaxWidth))
          .add_at<int>("encoder.lane_tokens", [](auto& c) -> auto& { return c.encoder.lane_tokens; }, within(1, kMaxWidth))
          .add_at<int>("encoder.max_agents", [](auto& c) -> auto& { return c.encoder.max_agents; }, within(1, 32))
          .add_at<int>("encoder.max_static", [](auto& c) -> auto& { return c.encoder.max_static; }, within(0, 5))
          .add_at<int>("encoder.max_lanes", [](auto& c) -> auto& { return c.encoder.max_lanes; }, within(1, 70))
          .add_at<double>("encoder.dropout", [](auto& c) -> auto& { return c.encoder.dropout; }, from_below(0.0, 1.0))
          .add_at<bool>("encoder.ego_state_token", [](auto& c) -> auto& { return c.encoder.ego_state_token; })
          .add_at<double>("encoder.ego_state_min_speed", [](auto& c) -> auto& { return c.encoder.ego_state_min_speed; },
                          at_least(0.0))  // m/s
          .add_at<bool>("encoder.ego_route_pose", [](auto& c) -> auto& { return c.encoder.ego_route_pose; })
          .add_at<int>("route.max_route_lanes", [](auto& c) -> auto& { return c.route.max_route_lanes; }, within(1, 25))
          .add_at<int>("route.channels", [](auto& c) -> auto& { return c.route.channels; }, within(1, kMaxWidth))
          .add_at<int>("route.tokens", [](auto& c) -> auto& { return c.route.tokens; }, within(1, kMaxWidth))
          .add_at<int>("route.mixer_depth", [](auto& c) -> auto& { return c.route.mixer_depth; }, within(0, kMaxDepth))
          .add_at<int>("decoder.depth", [](auto& c) -> auto& { return c.decoder.depth; }, within(1, kMaxDepth))
          .add_at<int>("decoder.anchors", [](auto& c) -> auto& { return c.decoder.anchors; }, within(1, data::kMaxAnchors))
          .add_at<int>("decoder.segments", [](auto& c) -> auto& { return c.decoder.segments; }, at_least(1))
          .add_at<int>("decoder.groups", [](auto& c) -> auto& { return c.decoder.groups; }, at_least(1))
          .add_at<std::string>("decoder.layout", [](auto& c) -> auto& { return c.decoder.layout; }, one_of({"channel", "sequence"}))
          .add_at<bool>("decoder.td_adaln", [](auto& c) -> auto& { return c.decoder.td_adaln; })
          .add_at<bool>("decoder.cross_anchor_attention", [](auto& c) -> auto& { return c.decoder.cross_anchor_attention; })
          .add_at<int>("decoder.mlp_ratio", [](auto& c) -> auto& { return c.decoder.mlp_ratio; }, within(1, 64))
          .add_at<int>("decoder.time_freq_dim", [](auto& c) -> auto& { return c.decoder.time_freq_dim; },
                       [](const int& v) { return v >= 2 && v <= kMaxWidth && v % 2 == 0 ? "" : cat("must be even, in [2, ", kMaxWidth, "]"); })
          .add_at<double>("decoder.time_scale", [](auto& c) -> auto& { return c.decoder.time_scale; }, finite_positive());
  return f;
}

}  // namespace

json ModelConfig::to_json() const { return model_fields().write(*this); }

json ModelConfig::defaults() { return model_fields().defaults(); }

ModelConfig ModelConfig::from_json(const json& user, const std::string& source) {
  ModelConfig c;
  model_fields().read_into(c, resolve_config(defaults(), user, source), source);
  // An untokenized trajectory (one segment) has one timestep group, whatever decoder.groups says for
  // tokenized ones: a token-count sweep sets decoder.segments alone.
  if (c.decoder.segments == 1) c.decoder.groups = 1;
  c.validate(source);
  return c;
}

// Each key's range (the table), then the rules that tie keys together.
void ModelConfig::validate(const std::string& source) const {
  model_fields().check(*this, source);
  TDDM_CHECK(hidden % heads == 0, source, ": key 'heads' (", heads, ") must divide 'hidden' (", hidden, ")");
  TDDM_CHECK(future % decoder.segments == 0, source, ": key 'decoder.segments' (", decoder.segments,
             ") must divide the ", future, " future waypoints");
  TDDM_CHECK(decoder.segments % decoder.groups == 0, source, ": key 'decoder.groups' (", decoder.groups,
             ") must divide 'decoder.segments' (", decoder.segments, ")");
  if (channel_layout())
    TDDM_CHECK(hidden % decoder.groups == 0, source, ": key 'decoder.groups' (", decoder.groups,
               ") must divide 'hidden' (", hidden, ") in the channel layout");
  TDDM_CHECK(encoder.ego_state_min_speed == 0 || encoder.ego_state_token, source,
             ": key 'encoder.ego_state_min_speed' needs 'encoder.ego_state_token'");
  TDDM_CHECK(!encoder.ego_route_pose || encoder.ego_state_token, source,
             ": key 'encoder.ego_route_pose' needs 'encoder.ego_state_token'");
}

ModelConfig load_model_config(const std::string& path, const std::vector<std::string>& overrides) {
  json j = load_json_file(path);
  apply_overrides(j, overrides);
  return ModelConfig::from_json(j, path);
}

}  // namespace tddm::nn
