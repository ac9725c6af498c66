#include "train/step.h"

#include <cmath>

#include "autograd/kernels.h"
#include "autograd/ops.h"
#include "util/parallel.h"

namespace tddm::train {

namespace ag = tddm::ag;

data::SceneBatch slice_batch(const data::SceneBatch& b, int begin, int end) {
  data::SceneBatch s;
  s.size = end - begin;
  auto part = [&](const std::vector<float>& v, std::vector<float>& dst) {
    if (v.empty() || b.size == 0) return;
    const size_t per = v.size() / size_t(b.size);
    dst.assign(v.begin() + size_t(begin) * per, v.begin() + size_t(end) * per);
  };
  part(b.ego_current_state, s.ego_current_state);
  part(b.ego_agent_past, s.ego_agent_past);
  part(b.neighbor_agents_past, s.neighbor_agents_past);
  part(b.neighbor_agents_future, s.neighbor_agents_future);
  part(b.static_objects, s.static_objects);
  part(b.lanes, s.lanes);
  part(b.lanes_speed_limit, s.lanes_speed_limit);
  part(b.lanes_has_speed_limit, s.lanes_has_speed_limit);
  part(b.route_lanes, s.route_lanes);
  part(b.route_lanes_speed_limit, s.route_lanes_speed_limit);
  part(b.route_lanes_has_speed_limit, s.route_lanes_has_speed_limit);
  part(b.ego_future_traj, s.ego_future_traj);
  part(b.ego_agent_future, s.ego_agent_future);
  auto strings = [&](const std::vector<std::string>& v, std::vector<std::string>& dst) {
    if (int(v.size()) == b.size) dst.assign(v.begin() + begin, v.begin() + end);
  };
  strings(b.scenario_id, s.scenario_id);
  strings(b.scenario_type, s.scenario_type);
  if (int(b.frame_index.size()) == b.size) s.frame_index.assign(b.frame_index.begin() + begin, b.frame_index.begin() + end);
  if (int(b.index.size()) == b.size) s.index.assign(b.index.begin() + begin, b.index.begin() + end);
  return s;
}

ShardedStep::ShardedStep(nn::TddmModel& model, const Objective& objective, int shards)
    : model_(model), objective_(objective) {
  for (int i = 0; i < std::max(1, shards); ++i) {
    tapes_.push_back(std::make_unique<ag::Tape<float>>());
    grads_.emplace_back(size_t(model.params().store().numel()), 0.0f);
  }
}

StepResult ShardedStep::run(const data::SceneBatch& batch, uint64_t seed, int64_t step) {
  const int S = std::min<int>(shards(), batch.size), B = batch.size;
  const auto& cfg = model_.config();
  const int64_t M = cfg.decoder.anchors;
  struct Shard {
    double loss = 0, l1 = 0, cont = 0, bce = 0, acc = 0;
    bool finite = true;
  };
  std::vector<Shard> out(static_cast<size_t>(S));
  // Shard s holds samples [s B / S, (s + 1) B / S); its loss is weighted by its share of the batch.
  auto run_shard = [&](int64_t s) {
    const int begin = int(s * B / S), end = int((s + 1) * B / S);
    const data::SceneBatch part = slice_batch(batch, begin, end);
    ag::Tape<float>& tape = *tapes_[s];
    tape.reset();
    std::fill(grads_[s].begin(), grads_[s].end(), 0.0f);
    const uint64_t key = uint64_t(step) * 64 + uint64_t(s);
    nn::Context ctx{tape, model_.params(), true, Rng::derive(seed ^ 0xd5ull, key).next_u64()};
    ctx.grad_base = grads_[s].data();
    nn::Encoded enc = model_.encode(ctx, nn::scene_inputs(part));
    nn::Decoder::Cache cache = model_.precompute(ctx, enc);
    Rng rng = Rng::derive(seed, key);
    NoisedInputs in = objective_.noise(part, rng);
    nn::DecoderOutput o =
        model_.decode(ctx, enc, cache, tape.constant_copy(in.noisy.data(), ag::Shape{part.size, M, cfg.future, 4}), in.t);
    LossTerms t = objective_.loss(ctx, o, part, in);
    const double w = double(part.size) / double(B);
    Shard& r = out[s];
    r.loss = t.total.value()[0] * w, r.l1 = t.l1 * w, r.cont = t.continuity * w, r.bce = t.bce * w, r.acc = t.accuracy * w;
    r.finite = std::isfinite(r.loss);
    if (r.finite) tape.backward(ag::scale(t.total, w));
  };
  // Always inside a parallel region: kernels then run single-threaded, so the bits depend on the
  // shards only, not on the thread count; a shard's error reaches the caller instead of terminating.
  parallel_for_ordered(S, 0, run_shard);
  StepResult r;
  for (const Shard& sh : out) {
    r.loss += sh.loss, r.l1 += sh.l1, r.continuity += sh.cont, r.bce += sh.bce, r.accuracy += sh.acc;
    if (!sh.finite) r.non_finite = "loss";
  }
  if (!r.non_finite.empty()) return r;
  // Sum the shards' gradients in shard order into the store.
  auto& store = model_.params().store();
  float* g = store.grads().data();
  const int64_t n = store.numel();
  ag::parallel_for(n, S, [&](int64_t i) {
    float acc = 0;
    for (int s = 0; s < S; ++s) acc += grads_[s][i];
    g[i] = acc;
  });
  for (const auto& e : store.entries()) {
    const float* p = g + e.offset;
    for (int64_t i = 0; i < e.shape.numel(); ++i)
      if (!std::isfinite(p[i])) {
        r.non_finite = "gradient of '" + e.name + "'";
        return r;
      }
  }
  return r;
}

}  // namespace tddm::train
