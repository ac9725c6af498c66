#include "train/step.h"

#include <cmath>

#include "autograd/ops.h"
#include "util/dist.h"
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
    : model_(model), objective_(objective), shards_(std::max(1, shards)) {
  const dist::Group& g = dist::world();
  TDDM_CHECK(shards_ % g.size == 0, "train: ", shards_, " shards cannot be split evenly over ", g.size,
             " ranks (set 'shards' to a multiple of the rank count)");
  const int local = shards_ / g.size;
  first_shard_ = g.rank * local;
  for (int i = 0; i < local; ++i) {
    tapes_.push_back(std::make_unique<ag::Tape<float>>());
    grads_.emplace_back(size_t(model.params().store().numel()), 0.0f);
  }
}

std::pair<int, int> ShardedStep::rank_part(int batch_size) const {
  const int S = shards_, L = int(tapes_.size());
  return {int(int64_t(first_shard_) * batch_size / S), int(int64_t(first_shard_ + L) * batch_size / S)};
}

double ShardedStep::forward_flops() const {
  double f = 0;
  for (const auto& t : tapes_) f += t->flops();
  return f;
}

StepResult ShardedStep::run(const data::SceneBatch& part, int batch_size, uint64_t seed, int64_t step) {
  const int S = shards_, L = int(tapes_.size()), B = batch_size;
  TDDM_CHECK(B >= S, "train: a batch of ", B, " samples cannot fill ", S, " shards");
  // Plain variables, not a structured binding: clang 14 (the sanitizer build) cannot capture a binding.
  const auto part_range = rank_part(B);
  const int offset = part_range.first, part_end = part_range.second;
  TDDM_CHECK(part.size == part_end - offset, "train: this rank's part holds ", part.size, " samples, its shards need ",
             part_end - offset);
  const auto& cfg = model_.config();
  const int64_t M = cfg.decoder.anchors;
  // Per shard: weighted loss, l1, continuity, bce, accuracy, finite (gathered from every rank).
  constexpr int kFields = 6;
  std::vector<double> mine(size_t(L) * kFields, 0.0);
  // Shard s holds samples [s B / S, (s + 1) B / S); its loss is weighted by its share of the batch.
  auto run_shard = [&](int64_t l) {
    const int64_t s = first_shard_ + l;
    const int begin = int(s * B / S), end = int((s + 1) * B / S);
    const data::SceneBatch shard = slice_batch(part, begin - offset, end - offset);
    ag::Tape<float>& tape = *tapes_[l];
    tape.reset();
    std::fill(grads_[l].begin(), grads_[l].end(), 0.0f);
    const uint64_t key = uint64_t(step) * 64 + uint64_t(s);
    nn::Context ctx{tape, model_.params(), true, Rng::derive(seed ^ 0xd5ull, key).next_u64()};
    ctx.grad_base = grads_[l].data();
    nn::Encoded enc = model_.encode(ctx, nn::scene_inputs(shard));
    nn::Decoder::Cache cache = model_.precompute(ctx, enc);
    Rng rng = Rng::derive(seed, key);
    NoisedInputs in = objective_.noise(shard, rng);
    nn::DecoderOutput o =
        model_.decode(ctx, enc, cache, tape.constant_copy(in.noisy.data(), ag::Shape{shard.size, M, cfg.future, 4}), in.t);
    LossTerms t = objective_.loss(ctx, o, shard, in);
    const double w = double(shard.size) / double(B);
    double* r = &mine[size_t(l) * kFields];
    r[0] = t.total.value()[0] * w, r[1] = t.l1 * w, r[2] = t.continuity * w, r[3] = t.bce * w, r[4] = t.accuracy * w;
    r[5] = std::isfinite(r[0]) ? 1.0 : 0.0;
    if (r[5] != 0.0) tape.backward(ag::scale(t.total, w));
  };
  // Always inside a parallel region: kernels then run single-threaded, so the bits depend on the
  // shards only, not on the thread count; a shard's error reaches the caller instead of terminating.
  parallel_for_ordered(L, 0, run_shard);
  std::vector<double> all(size_t(S) * kFields);
  dist::allgather(mine.data(), mine.size() * sizeof(double), all.data());
  StepResult r;
  for (int s = 0; s < S; ++s) {  // shard order, as one process sums them
    const double* sh = &all[size_t(s) * kFields];
    r.loss += sh[0], r.l1 += sh[1], r.continuity += sh[2], r.bce += sh[3], r.accuracy += sh[4];
    if (sh[5] == 0.0) r.non_finite = "loss";
  }
  if (!r.non_finite.empty()) return r;
  // Sum the shards' gradients in shard order into the store.
  auto& store = model_.params().store();
  float* g = store.grads().data();
  const int64_t n = store.numel();
  std::vector<const float*> local;
  for (const auto& v : grads_) local.push_back(v.data());
  const double comm0 = dist::comm_seconds();
  dist::ordered_shard_sum(local, first_shard_, S, n, g);  // one process: the same loop, no messages
  exchange_s_ = dist::comm_seconds() - comm0;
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
