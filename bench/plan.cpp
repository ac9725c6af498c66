#include "bench/plan.h"

#include <filesystem>
#include <memory>

#include "bench/reference.h"
#include "bench/timing.h"
#include "infer/model_folder.h"
#include "infer/sampler.h"
#include "nn/scene_buffers.h"
#include "util/error.h"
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
  return m;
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
    }
  };
  measure(false);
  if (o.load) {
    const BusyCore busy;
    measure(true);
  }
  set_num_threads(restore);
  if (o.torch) {
    const json j = run_reference("bench_plan_ref.py", {"--config", m.config_path, "--calls", std::to_string(o.calls)}, "bench plan");
    for (const auto& r : j["rows"])
      out.rows.push_back({cat("torch ", j["torch"].get<std::string>()), r["threads"].get<int>(), r["median_ms"].get<double>(),
                          r["p99_ms"].get<double>()});
  }
  return out;
}

}  // namespace tddm::bench
