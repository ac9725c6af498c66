#include "bench/model.h"

#include "util/dist.h"

#include <algorithm>
#include <memory>

#include "bench/peak.h"
#include "bench/reference.h"
#include "data/batch.h"
#include "nn/model.h"
#include "nn/scene_buffers.h"
#include "train/step.h"
#include "util/rng.h"

namespace tddm::bench {

namespace {

using nn::Var;

// A training batch at the stated occupancy: random scene tensors, random normalized targets.
data::SceneBatch make_batch(int B, uint64_t seed) {
  data::SceneBatch b = data::empty_batch(B);
  const nn::SceneBuffers sc = nn::random_scene(B, 20, 3, 40, seed);
  b.neighbor_agents_past = sc.agents, b.static_objects = sc.statics, b.lanes = sc.lanes;
  b.lanes_speed_limit = sc.speed, b.lanes_has_speed_limit = sc.has_speed, b.route_lanes = sc.route, b.ego_current_state = sc.ego;
  Rng rng(seed + 1);
  for (float& v : b.ego_future_traj) v = float(rng.normal());
  return b;
}

std::unique_ptr<train::Objective> make_objective(const nn::ModelConfig& model, train::TrainConfig& tc) {
  tc.model = model;
  Rng rng(5);
  std::vector<float> anchors(size_t(model.decoder.anchors * model.future * 4));
  for (float& v : anchors) v = float(rng.normal());
  return std::make_unique<train::Objective>(tc, anchors, std::vector<float>{-0.5f, 0.0f, 1.0f, 0.0f});
}

// Batch-1 forward: encoders and one decoder call on all M anchors, no gradients.
void forward_once(nn::TddmModel& model, ag::Tape<float>& tape, const data::SceneBatch& b) {
  const auto& cfg = model.config();
  tape.reset();
  ag::NoGradGuard<float> guard(tape);
  nn::Context ctx{tape, model.params()};
  nn::Encoded enc = model.encode(ctx, nn::scene_inputs(b));
  const int64_t M = cfg.decoder.anchors;
  Var noisy = tape.constant(tape.alloc_zeroed(ag::Shape{1, M, cfg.future, 4}));
  model.decode(ctx, enc, model.precompute(ctx, enc), noisy, std::vector<float>(size_t(M * cfg.decoder.groups), 0.5f));
}

// Where a training step's time goes by op kind: single-threaded, one shard, three steps after two
// unprofiled ones. The warm-up matters: the tape's first step and the step after it (whose arena is
// one merged block of the first's high-water size) touch fresh pages, and their page faults once
// made memory-bound ops (permutes, adds) look several times slower than in training.
std::vector<OpProfileRow> profile_steps(nn::TddmModel& model, const train::Objective& obj, const data::SceneBatch& b) {
  ag::Tape<float> tape;
  constexpr int kWarmUp = 2, kProfiled = 3;
  double wall_s = 0;
  for (int i = 0; i < kWarmUp + kProfiled; ++i) {
    Timer timer;
    tape.set_profiling(i >= kWarmUp);
    tape.reset();
    model.params().store().zero_grad();
    nn::Context ctx{tape, model.params(), true, 1};
    nn::Encoded enc = model.encode(ctx, nn::scene_inputs(b));
    Rng rng(static_cast<uint64_t>(i));
    train::NoisedInputs in = obj.noise(b, rng);
    const auto& cfg = model.config();
    nn::DecoderOutput o = model.decode(ctx, enc, model.precompute(ctx, enc),
                                       tape.constant_copy(in.noisy.data(), ag::Shape{b.size, cfg.decoder.anchors, cfg.future, 4}), in.t);
    tape.backward(obj.loss(ctx, o, b, in).total);
    if (i >= kWarmUp) wall_s += timer.seconds();
  }
  tape.set_profiling(false);
  std::vector<OpProfileRow> rows;
  double ops_s = 0;
  for (const auto& [name, t] : tape.profile()) {
    rows.push_back({name, int64_t(t.calls), t.forward_s * 1e3, t.backward_s * 1e3});
    ops_s += t.forward_s + t.backward_s;
  }
  // The steps' wall time that no op's tick covers: leaves and constants (each restarts the clock),
  // and the work between ops that records nothing (inputs, noise, masks, gradient zeroing).
  rows.push_back({"(between ops)", 0, std::max(0.0, wall_s - ops_s) * 1e3, 0.0});
  std::sort(rows.begin(), rows.end(), [](const OpProfileRow& a, const OpProfileRow& b) {
    return a.forward_ms + a.backward_ms > b.forward_ms + b.backward_ms;
  });
  return rows;
}

std::vector<ModelRow> torch_rows(const ModelBenchOptions& o) {
  const json j = run_reference("bench_ref.py", {"--config", o.config, "--batch", std::to_string(o.batch)}, "bench model");
  std::vector<ModelRow> rows;
  for (const auto& r : j["rows"])
    rows.push_back({cat("torch ", j["torch"].get<std::string>()), r["threads"].get<int>(), r["step_ms"].get<double>(),
                    r["samples_per_s"].get<double>(), r["latency_ms"].get<double>()});
  return rows;
}

double sum_over_ranks(double mine) {
  std::vector<double> all(size_t(dist::world().size));
  dist::allgather(&mine, sizeof(double), all.data());
  double s = 0;
  for (double v : all) s += v;
  return s;
}

}  // namespace

ModelBench run_model_bench(const ModelBenchOptions& o) {
  TDDM_CHECK(o.batch >= 1 && o.shards >= 1 && o.shards <= o.batch, "bench model: --batch ", o.batch, " and --shards ",
             o.shards, " need 1 <= shards <= batch");
  const nn::ModelConfig cfg = nn::load_model_config(o.config, o.overrides);
  nn::TddmModel model(cfg);
  model.initialize(1);
  train::TrainConfig tc;
  const auto objective = make_objective(cfg, tc);
  train::ShardedStep step(model, *objective, o.shards);
  const data::SceneBatch batch = make_batch(o.batch, 11), single = make_batch(1, 12);
  ag::Tape<float> tape;
  ModelBench out;
  out.parameters = model.counts().total;
  out.anchors = cfg.decoder.anchors;
  const int restore = num_threads();
  // Under mpirun each rank steps its part of the batch, as the trainer does (util/dist.h).
  const auto [first, last] = step.rank_part(o.batch);
  const data::SceneBatch part = dist::world().size > 1 ? train::slice_batch(batch, first, last) : batch;
  const std::string impl = dist::world().size > 1 ? cat("tddm (ours), ", dist::world().size, " ranks") : "tddm (ours)";
  for (int threads : o.threads) peak_for_threads(threads);  // the yardstick first, before any load
  auto measure = [&](const std::string& impl, int threads) {
    set_num_threads(threads);
    int64_t k = 0;
    double exchange_s = 0;
    dist::take_comm_seconds();
    const double step_s = median_seconds([&] { step.run(part, o.batch, 1, k++), exchange_s += step.exchange_seconds(); },
                                         o.step_timing);
    const double comm_s = dist::take_comm_seconds() / double(std::max<int64_t>(1, k));
    exchange_s /= double(std::max<int64_t>(1, k));
    const double lat = median_seconds([&] { forward_once(model, tape, single); }, o.latency_timing);
    // Every rank steps its part: the whole job's FLOPs over its wall time against all ranks' cores.
    out.step_flops = 3.0 * sum_over_ranks(step.forward_flops());
    const double peak = peak_for_threads(threads) * dist::world().size;
    out.rows.push_back({impl, threads, step_s * 1e3, double(o.batch) / step_s, lat * 1e3, comm_s * 1e3,
                        out.step_flops / step_s * 1e-9 / peak, exchange_s * 1e3});
  };
  for (int threads : o.threads) measure(impl, threads);
  if (o.load) {
    const BusyCore busy;
    for (int threads : o.threads) measure(impl + ", one core busy", threads);
  }
  if (o.profile) {  // single-threaded, as its header says: its per-op times add up to the 1-thread step
    set_num_threads(1);
    out.profile = profile_steps(model, *objective, batch);
  }
  set_num_threads(restore);
  if (o.torch)
    for (ModelRow& r : torch_rows(o)) {
      r.peak_fraction = out.step_flops / (r.step_ms * 1e-3) * 1e-9 / peak_for_threads(r.threads);
      out.rows.push_back(std::move(r));
    }
  return out;
}

}  // namespace tddm::bench
