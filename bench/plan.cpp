#include "bench/plan.h"

#include <algorithm>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include "bench/reference.h"
#include "bench/timing.h"
#include "infer/model_folder.h"
#include "infer/onnx_export.h"
#include "infer/sampler.h"
#include "nn/scene_buffers.h"
#include "util/error.h"
#include "util/h5.h"
#include "util/loop_pool.h"
#include "util/rng.h"

namespace tddm::bench {

namespace {

// The model to time: a folder's, or a config's with small random weights (not adaLN-Zero's zeros,
// which would make every block an identity) and random anchors.
struct TimedModel {
  infer::ModelFolder folder;
  std::unique_ptr<nn::TddmModel> owned;
  nn::TddmModel* model = nullptr;
  infer::SamplerOptions sampler;
  std::vector<float> anchors;
  std::string config_path;  // what the PyTorch reference reads
  json model_json;          // the model config (the ONNX graphs' metadata)
};

TimedModel load_timed_model(const PlanBenchOptions& o) {
  TDDM_CHECK(o.model.empty() != o.config.empty(), "bench plan: give --model DIR or --config MODEL.json");
  TimedModel m;
  if (!o.model.empty()) {
    m.folder = infer::load_model_folder(o.model);
    m.model = m.folder.model.get();
    m.sampler = m.folder.sampler;
    m.anchors = m.folder.anchors.normalized(m.folder.stats);
    m.config_path = (std::filesystem::path(o.model) / "config.json").string();
    m.model_json = m.folder.config.at("model");
    return m;
  }
  m.owned = std::make_unique<nn::TddmModel>(nn::load_model_config(o.config));
  m.owned->initialize(1);
  Rng rng(3);
  for (float& v : m.owned->params().store().values()) v += float(rng.normal(0, 0.02));
  m.model = m.owned.get();
  m.anchors.resize(size_t(m.model->config().decoder.anchors) * m.model->config().future * 4);
  for (float& v : m.anchors) v = float(rng.normal(0, 0.3));
  m.config_path = o.config;
  m.model_json = m.model->config().to_json();
  return m;
}

// The ONNX Runtime rows: the model's graphs and the bench's scene and noise in a temporary folder,
// timed by tests/reference/bench_onnx_ref.py.
void onnx_rows(TimedModel& m, const nn::SceneBuffers& scene, const infer::SamplerNoise& noise, const PlanBenchOptions& o,
               PlanBench& out) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / cat("tddm_bench_onnx_", ::getpid());
  struct Remove {
    std::filesystem::path p;
    ~Remove() { std::filesystem::remove_all(p); }
  } remove{dir};
  const auto& cfg = m.model->config();
  data::ColumnStats unit{{0, 0, 0, 0}, {1, 1, 1, 1}};
  infer::write_onnx_graphs(infer::trace_onnx_graphs({*m.model, m.model_json, m.sampler, m.anchors, unit, out.what}), dir.string());
  const std::string inputs = (dir / "inputs.h5").string();
  {
    h5::File f = h5::File::create(inputs);
    h5::Group g = h5::Group::create(f.root(), "scene");
    auto put = [&](const char* key, const std::vector<float>& v, h5::Dims dims) { h5::write(g.loc(), key, v, dims); };
    put("neighbor_agents_past", scene.agents, {1, 32, 21, 11});
    put("static_objects", scene.statics, {1, 5, 10});
    put("lanes", scene.lanes, {1, 70, 20, 12});
    put("lanes_speed_limit", scene.speed, {1, 70, 1});
    put("lanes_has_speed_limit", scene.has_speed, {1, 70, 1});
    put("route_lanes", scene.route, {1, 25, 20, 12});
    put("ego_current_state", scene.ego, {1, 10});
    std::vector<float> eps;
    for (const auto& e : noise.eps) eps.insert(eps.end(), e.begin(), e.end());
    h5::write(f.root(), "noise", eps, {hsize_t(noise.eps.size()), hsize_t(cfg.decoder.anchors), hsize_t(cfg.future), 4});
  }
  std::string threads;
  for (int t : o.threads) threads += (threads.empty() ? "" : ",") + std::to_string(t);
  std::vector<std::string> args = {"--model", dir.string(), "--inputs", inputs, "--calls", std::to_string(o.calls), "--threads", threads};
  if (o.profile) args.push_back("--profile");
  const json j = run_reference("bench_onnx_ref.py", args,
                               "bench plan --onnx", "onnxruntime installed? tools/setup.sh installs it");
  for (const auto& r : j["rows"]) {
    PlanRow row{cat("onnxruntime ", j["onnxruntime"].get<std::string>()), r["threads"].get<int>(), r["median_ms"].get<double>(),
                r["p99_ms"].get<double>()};
    row.encoder_ms = r["encoder_ms"].get<double>(), row.first_call_ms = r["first_call_ms"].get<double>();
    out.rows.push_back(row);
  }
  out.onnx_options = j["options"].dump();
  if (j.contains("profile"))
    for (const auto& [op, ms] : j["profile"].items()) out.onnx_profile.push_back({op, ms.get<double>()});
  std::sort(out.onnx_profile.begin(), out.onnx_profile.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
}

}  // namespace

PlanBench run_plan_bench(const PlanBenchOptions& o) {
  TDDM_CHECK(o.calls >= 1, "bench plan: --calls must be at least 1");
  TimedModel m = load_timed_model(o);
  nn::TddmModel& model = *m.model;
  const auto& cfg = model.config();
  infer::Sampler sampler(model, m.anchors, m.sampler);
  const infer::SamplerNoise noise = infer::SamplerNoise::draw(0, 2, cfg.decoder.anchors, cfg.future);
  const nn::SceneBuffers scene = nn::random_scene(1, 20, 3, 40, 7);
  ag::Tape<float> tape;
  auto plan_once = [&] {
    tape.reset();
    ag::NoGradGuard<float> guard(tape);
    nn::Context ctx{tape, model.params()};
    nn::Encoded enc = model.encode(ctx, scene.view());
    sampler.sample(ctx, enc, model.precompute(ctx, enc), noise);
  };
  // The split: the encoder with the cross-attention cache, and the first decoder call alone.
  const int P = sampler.paths();
  std::vector<float> first_x(size_t(P) * cfg.decoder.anchors * cfg.future * 4, 0.1f);
  std::vector<float> first_t(size_t(P) * cfg.decoder.anchors * cfg.decoder.groups, float(m.sampler.t_max));
  auto encode_once = [&] {
    tape.reset();
    ag::NoGradGuard<float> guard(tape);
    nn::Context ctx{tape, model.params()};
    nn::Encoded enc = model.encode(ctx, scene.view());
    return std::make_pair(enc, model.precompute(ctx, enc));
  };
  auto time_split = [&](PlanRow& row) {
    std::vector<double> enc_ms, call_ms;
    for (int i = 0; i < o.calls; ++i) {
      Timer t;
      auto [enc, cache] = encode_once();
      enc_ms.push_back(t.ms());
      ag::NoGradGuard<float> guard(tape);
      nn::Context ctx{tape, model.params()};
      Timer c;
      model.decode(ctx, enc, cache, tape.constant_copy(first_x.data(), ag::Shape{1, P * cfg.decoder.anchors, cfg.future, 4}), first_t);
      call_ms.push_back(c.ms());
    }
    row.encoder_ms = percentile(enc_ms, 50), row.first_call_ms = percentile(call_ms, 50);
  };
  PlanBench out;
  out.what = o.model.empty() ? o.config : o.model;
  out.steps = m.sampler.steps;
  out.paths = sampler.paths();
  out.anchors = cfg.decoder.anchors;
  const int restore = num_threads();
  auto measure = [&](bool loaded) {
    for (int threads : o.threads) {
      set_num_threads(threads);
      for (int i = 0; i < 3; ++i) plan_once();  // warm-up
      const int64_t stalls_before = LoopPool::get().stalls();
      std::vector<double> ms;
      for (int i = 0; i < o.calls; ++i) {
        Timer t;
        plan_once();
        ms.push_back(t.ms());
      }
      out.rows.push_back({loaded ? "tddm (ours), one core busy" : "tddm (ours)", threads, percentile(ms, 50),
                          percentile(ms, 99), loaded, LoopPool::get().stalls() - stalls_before});
      if (o.onnx && !loaded) time_split(out.rows.back());
    }
  };
  measure(false);
  if (o.profile) {  // one thread, the forward time of each op kind per planning call
    set_num_threads(1);
    tape.set_profiling(true);
    for (int i = 0; i < o.calls; ++i) plan_once();
    tape.set_profiling(false);
    for (const auto& [op, t] : tape.profile()) out.profile.push_back({op, t.forward_s * 1e3 / o.calls});
    std::sort(out.profile.begin(), out.profile.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  }
  if (o.load) {
    const BusyCore busy;
    measure(true);
  }
  set_num_threads(restore);
  if (o.onnx) onnx_rows(m, scene, noise, o, out);
  if (o.torch) {
    const json j = run_reference("bench_plan_ref.py", {"--config", m.config_path, "--calls", std::to_string(o.calls)}, "bench plan");
    for (const auto& r : j["rows"])
      out.rows.push_back({cat("torch ", j["torch"].get<std::string>()), r["threads"].get<int>(), r["median_ms"].get<double>(),
                          r["p99_ms"].get<double>()});
  }
  return out;
}

}  // namespace tddm::bench
