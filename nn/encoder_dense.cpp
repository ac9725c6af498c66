// The scene and route encoders as one graph of ops from the raw scene tensors: every slot is encoded
// and the absent ones are zeroed by their validity flag, where the compact path (encoder.cpp) selects
// the present slots on the host and encodes only those. Both compute the same function (tests/nn:
// EncoderDense.*); this one has no host-side data flow, so the ONNX export traces it as the graph.
#include "nn/encoder.h"

namespace tddm::nn {

namespace ag = tddm::ag;

namespace {

// The first n slots of axis 1 (inputs may carry more slots than the model reads).
Var first_slots(Var x, int64_t n) { return x.dim(1) == n ? x : ag::slice(x, 1, 0, n); }

// x [.., 4] with zeros appended up to 7 channels, plus a one-hot in channel `kind` (4, 5 or 6):
// the position embedding's input [x, y, cos, sin, one-hot(agent, static, lane)].
Var with_type_one_hot(Context& ctx, Var xy_cs, int kind) {
  Var zeros = ag::scale(ag::slice(xy_cs, xy_cs.ndim() - 1, 0, 3), 0.0);  // [.., 3], shaped like the data
  const float one_hot[7] = {0, 0, 0, 0, kind == 4 ? 1.0f : 0.0f, kind == 5 ? 1.0f : 0.0f, kind == 6 ? 1.0f : 0.0f};
  return ag::add(ag::concat<float>({xy_cs, zeros}, xy_cs.ndim() - 1), ctx.tape.constant_copy(one_hot, Shape{7}));
}

// [B, P] flags -> [B, P, 1], to zero the absent rows of [B, P, D].
Var masked(Var rows, Var valid) { return ag::mul(rows, ag::reshape(valid, Shape{valid.dim(0), valid.dim(1), 1})); }

}  // namespace

SceneVars scene_vars(Tape<float>& tape, const SceneInputs& in) {
  auto view = [&](const float* p, Shape s) { return tape.constant(Tensor<float>(const_cast<float*>(p), s)); };
  const int64_t B = in.batch;
  return {view(in.neighbor_agents_past, Shape{B, in.agent_slots, 21, 11}), view(in.static_objects, Shape{B, in.static_slots, 10}),
          view(in.lanes, Shape{B, in.lane_slots, 20, 12}), view(in.lanes_speed_limit, Shape{B, in.lane_slots, 1}),
          view(in.lanes_has_speed_limit, Shape{B, in.lane_slots, 1}), view(in.route_lanes, Shape{B, in.route_slots, 20, 12}),
          view(in.ego_current_state, Shape{B, 10})};
}

// agents [B, slots, V, 11]: 8 features + a per-frame flag per frame, the type one-hot of the last frame.
Var AgentEncoder::forward_dense(Context& ctx, Var agents, Var& valid) const {
  const int64_t B = agents.dim(0), P = cfg_.encoder.max_agents, V = cfg_.past;
  Var a = first_slots(agents, P);                                           // [B, P, V, 11]
  valid = ag::nonzero_any(a, 2);                                            // [B, P]
  Var features = ag::slice(a, 3, 0, 8);                                     // [B, P, V, 8]
  Var frame_flag = ag::reshape(ag::nonzero_any(features, 3), Shape{B, P, V, 1});
  Var x = ag::reshape(ag::concat<float>({features, frame_flag}, 3), Shape{B * P, V, 9});
  Var type = ag::reshape(ag::slice(ag::slice(a, 2, V - 1, 1), 3, 8, 3), Shape{B * P, 3});
  Var h = ag::add(mixer_.forward(ctx, x), type_emb_.forward(ctx, type));   // [B P, channels]
  h = emb_project_.forward(ctx, norm_.forward(ctx, h));                    // [B P, D]
  return masked(ag::reshape(h, Shape{B, P, cfg_.hidden}), valid);
}

Var StaticEncoder::forward_dense(Context& ctx, Var statics, Var& valid) const {
  const int64_t B = statics.dim(0), S = cfg_.encoder.max_static;
  Var s = first_slots(statics, S);  // [B, S, 10]
  valid = ag::nonzero_any(s, 2);    // [B, S]
  return masked(projection_.forward(ctx, s), valid);
}

Var LaneEncoder::forward_dense(Context& ctx, const SceneVars& in, Var& valid) const {
  const int64_t B = in.lanes.dim(0), L = cfg_.encoder.max_lanes, V = cfg_.lane_points;
  Var lanes = first_slots(in.lanes, L);                                    // [B, L, V, 12]
  Var features = ag::slice(lanes, 3, 0, 8);                                // [B, L, V, 8]
  valid = ag::nonzero_any(features, 2);                                    // [B, L]
  Var x = ag::reshape(features, Shape{B * L, V, 8});
  Var traffic = ag::reshape(ag::slice(ag::slice(lanes, 2, 0, 1), 3, 8, 4), Shape{B * L, 4});
  Var has_limit = ag::reshape(ag::nonzero_any(first_slots(in.lanes_has_speed_limit, L), 2), Shape{B * L, 1});
  Var limit = ag::reshape(first_slots(in.lanes_speed_limit, L), Shape{B * L, 1});
  Var unknown = ag::add_scalar(ag::scale(has_limit, -1.0), 1.0);          // 1 where no limit is known
  Var speed = ag::add(ag::mul(unknown, ctx.use(unknown_speed_emb_)), ag::mul(has_limit, speed_limit_emb_.forward(ctx, limit)));
  Var h = ag::add(ag::add(mixer_.forward(ctx, x), speed), traffic_emb_.forward(ctx, traffic));
  h = emb_project_.forward(ctx, norm_.forward(ctx, h));
  return masked(ag::reshape(h, Shape{B, L, cfg_.hidden}), valid);
}

// Agents: last frame's (x, y, cos, sin); statics: their first four columns; lanes: the middle
// point's (x, y) and the heading of its (dx, dy).
Var SceneEncoder::position_embedding_dense(Context& ctx, const SceneVars& in, Var valid) const {
  const int64_t A = cfg_.encoder.max_agents, S = cfg_.encoder.max_static, L = cfg_.encoder.max_lanes, V = cfg_.past;
  const int64_t B = in.lanes.dim(0), mid = cfg_.lane_points / 2;
  Var agents = ag::reshape(ag::slice(ag::slice(first_slots(in.neighbor_agents_past, A), 2, V - 1, 1), 3, 0, 4), Shape{B, A, 4});
  std::vector<Var> parts = {with_type_one_hot(ctx, agents, 4)};
  if (S > 0) parts.push_back(with_type_one_hot(ctx, ag::slice(first_slots(in.static_objects, S), 2, 0, 4), 5));
  Var point = ag::reshape(ag::slice(first_slots(in.lanes, L), 2, mid, 1), Shape{B, L, 12});
  Var lane = ag::concat<float>({ag::slice(point, 2, 0, 2), ag::heading_unit(ag::slice(point, 2, 2, 2))}, 2);
  parts.push_back(with_type_one_hot(ctx, lane, 6));
  return masked(pos_emb_.forward(ctx, ag::concat(parts, 1)), valid);  // [B, T0, D]
}

Var SceneEncoder::forward_dense(Context& ctx, const SceneVars& in, Var& mask) const {
  Var va, vs, vl;
  std::vector<Var> parts = {agents_.forward_dense(ctx, in.neighbor_agents_past, va)}, flags = {va};
  if (cfg_.encoder.max_static > 0) {
    parts.push_back(static_.forward_dense(ctx, in.static_objects, vs));
    flags.push_back(vs);
  }
  parts.push_back(lanes_.forward_dense(ctx, in, vl));
  flags.push_back(vl);
  Var valid = ag::concat(flags, 1);                                                  // [B, T0]
  Var x = ag::add(ag::concat(parts, 1), position_embedding_dense(ctx, in, valid));  // [B, T0, D]
  mask = valid;
  if (cfg_.encoder.ego_state_token) {
    const int64_t B = x.dim(0);
    Var ego = ego_state_.forward(ctx, ag::reshape(in.ego_current_state, Shape{B, 1, 10}));
    x = ag::concat<float>({x, ego}, 1);
    mask = ag::concat<float>({valid, ag::add_scalar(ag::scale(ag::slice(valid, 1, 0, 1), 0.0), 1.0)}, 1);  // the ego token: always visible
  }
  return fusion_.forward(ctx, x, mask.value());
}

Var RouteEncoder::forward_dense(Context& ctx, Var route_lanes) const {
  const int64_t B = route_lanes.dim(0), R = cfg_.route.max_route_lanes, V = cfg_.lane_points;
  Var points = ag::slice(first_slots(route_lanes, R), 3, 0, 4);  // [B, R, V, 4]
  Var valid = ag::reshape(ag::nonzero_any(points, 1), Shape{B, 1});
  Var h = emb_project_.forward(ctx, norm_.forward(ctx, mixer_.forward(ctx, ag::reshape(points, Shape{B, R * V, 4}))));
  return ag::mul(h, valid);
}

}  // namespace tddm::nn
