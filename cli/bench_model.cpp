// tddm bench model: training-step time (the trainer's data-parallel step: forward, TDDM's loss, backward)
// and samples/s, and batch-1 forward latency, at a realistic occupancy (20 agents, 40 lanes, 3 static
// objects), with 1 and 2 threads; optionally the PyTorch reference (tests/reference/bench_ref.py) on the
// same config and batch in the same table.
#include <algorithm>
#include <cstdio>
#include <memory>

#include "data/batch.h"
#include "nn/model.h"
#include "nn/scene_buffers.h"
#include "cli/bench_util.h"
#include "cli/cli.h"
#include "train/step.h"
#include "util/files.h"
#include "util/rng.h"
#include "util/threads.h"

namespace tddm::cli {

namespace ag = tddm::ag;
using nn::Var;

namespace {

struct ModelBenchOptions {
  std::string config;
  std::vector<std::string> overrides;
  int batch = 32;
  int shards = 2;
  bool json = false;
  bool torch = false;
  bool profile = false;
};

// A training batch at the stated occupancy: random scene tensors, random normalized targets.
data::SceneBatch make_batch(const nn::ModelConfig& cfg, int B, uint64_t seed) {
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

// Time per op kind over a few training steps (forward time is attributed to the op recorded next).
// Single-threaded, one shard: where a training step's time goes by op kind.
void print_profile(nn::TddmModel& model, const train::Objective& obj, const data::SceneBatch& b) {
  ag::Tape<float> tape;
  tape.set_profiling(true);
  for (int i = 0; i < 3; ++i) {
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
  }
  tape.set_profiling(false);
  std::vector<std::pair<std::string, ag::Tape<float>::OpTime>> ops(tape.profile().begin(), tape.profile().end());
  std::sort(ops.begin(), ops.end(), [](auto& a, auto& b) {
    return a.second.forward_s + a.second.backward_s > b.second.forward_s + b.second.backward_s;
  });
  std::printf("%-22s %8s %12s %12s\n", "op (3 steps)", "calls", "forward ms", "backward ms");
  for (auto& [name, t] : ops) std::printf("%-22s %8lld %12.1f %12.1f\n", name.c_str(), (long long)t.calls, t.forward_s * 1e3, t.backward_s * 1e3);
}

struct Figures {
  std::string impl;
  int threads;
  double step_ms, samples_per_s, latency_ms;
};

std::vector<Figures> run_torch(const ModelBenchOptions& o) {
  const std::string out = "/tmp/tddm_bench_ref.json";
  const std::string cmd = cat(reference_command("bench_ref.py"), " --config ", o.config, " --batch ", o.batch, " --out ", out);
  std::fprintf(stderr, "running the PyTorch reference: %s\n", cmd.c_str());
  if (std::system(cmd.c_str()) != 0) fail("bench model: the PyTorch reference failed (is torch installed? tools/setup.sh --torch)");
  json j = json::parse(read_text(out));
  std::vector<Figures> rows;
  for (const auto& r : j["rows"])
    rows.push_back({cat("torch ", j["torch"].get<std::string>()), r["threads"].get<int>(), r["step_ms"].get<double>(),
                    r["samples_per_s"].get<double>(), r["latency_ms"].get<double>()});
  return rows;
}

void run_model_bench(const ModelBenchOptions& o) {
  const nn::ModelConfig cfg = nn::load_model_config(o.config, o.overrides);
  nn::TddmModel model(cfg);
  model.initialize(1);
  train::TrainConfig tc;
  const auto objective = make_objective(cfg, tc);
  train::ShardedStep step(model, *objective, o.shards);
  const int B = o.batch;
  const data::SceneBatch batch = make_batch(cfg, B, 11), single = make_batch(cfg, 1, 12);
  ag::Tape<float> tape;
  std::vector<Figures> rows;
  const int restore = num_threads();
  for (int threads : {1, 2}) {
    set_num_threads(threads);
    int64_t k = 0;
    const double step_s = median_seconds([&] { step.run(batch, 1, k++); }, 5, 0.2);
    const double lat = median_seconds([&] { forward_once(model, tape, single); }, 7, 0.1);
    rows.push_back({"tddm (ours)", threads, step_s * 1e3, double(B) / step_s, lat * 1e3});
  }
  set_num_threads(restore);
  if (o.profile) print_profile(model, *objective, batch);
  if (o.torch)
    for (auto& r : run_torch(o)) rows.push_back(r);
  if (o.json) {
    for (const auto& r : rows)
      std::printf("{\"config\": \"%s\", \"impl\": \"%s\", \"batch\": %d, \"threads\": %d, \"step_ms\": %.3f, "
                  "\"samples_per_s\": %.1f, \"latency_ms\": %.3f}\n",
                  o.config.c_str(), r.impl.c_str(), o.batch, r.threads, r.step_ms, r.samples_per_s, r.latency_ms);
    return;
  }
  std::printf("model %s (%lld parameters), batch %d, occupancy 20 agents / 3 static / 40 lanes, M = %d anchors\n",
              o.config.c_str(), (long long)model.counts().total, o.batch, cfg.decoder.anchors);
  std::printf("%-32s %7s %14s %11s %22s\n", "implementation", "threads", "train step ms", "samples/s", "batch-1 forward ms");
  for (const auto& r : rows)
    std::printf("%-32s %7d %14.1f %11.1f %22.2f\n", r.impl.c_str(), r.threads, r.step_ms, r.samples_per_s, r.latency_ms);
}

}  // namespace

void add_bench_model(CLI::App& bench) {
  static ModelBenchOptions o;
  auto* cmd = bench.add_subcommand("model", "training-step time and batch-1 latency of a model config");
  cmd->add_option("--config", o.config, "model config JSON")->required();
  cmd->add_option("--batch", o.batch, "training batch size")->capture_default_str();
  cmd->add_option("--shards", o.shards, "data-parallel shards of a training step (as the trainer)")->capture_default_str();
  cmd->add_flag("--json", o.json, "one JSON object per line");
  cmd->add_flag("--profile", o.profile, "print time per op kind");
  cmd->add_flag("--torch", o.torch, "also run the PyTorch reference (tests/reference/bench_ref.py) in the same table");
  cmd->add_option("overrides", o.overrides, "key=value overrides of the config");
  cmd->callback([] { run_model_bench(o); });
}

}  // namespace tddm::cli
