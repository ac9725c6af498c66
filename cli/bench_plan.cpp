// tddm bench plan: latency of one planning call (encoder + every solver step, both CFG paths) at batch 1
// with 1 and 2 threads: median and p99. A model folder, or a model config with random weights; the
// PyTorch reference runs the same algorithm in the same table with --torch.
#include <cstdio>
#include <filesystem>

#include "infer/model_folder.h"
#include "infer/sampler.h"
#include "nn/scene_buffers.h"
#include "cli/bench_util.h"
#include "cli/cli.h"
#include "util/files.h"
#include "util/rng.h"
#include "util/threads.h"

namespace tddm::cli {

namespace {

struct PlanBenchOptions {
  std::string model, config;
  int calls = 50;
  bool json = false, torch = false;
};

struct Row {
  std::string impl;
  int threads;
  double median_ms, p99_ms;
};

void run_plan_bench(const PlanBenchOptions& o) {
  TDDM_CHECK(o.model.empty() != o.config.empty(), "bench plan: give --model DIR or --config MODEL.json");
  std::unique_ptr<nn::TddmModel> owned;
  infer::ModelFolder folder;
  nn::TddmModel* model = nullptr;
  infer::SamplerOptions opts;
  std::vector<float> anchors;
  std::string torch_config;
  if (!o.model.empty()) {
    folder = infer::load_model_folder(o.model);
    model = folder.model.get();
    opts = folder.sampler;
    anchors = folder.anchors.normalized(folder.stats);
    torch_config = (std::filesystem::path(o.model) / "config.json").string();
  } else {
    owned = std::make_unique<nn::TddmModel>(nn::load_model_config(o.config));
    owned->initialize(1);
    Rng rng(3);
    for (float& v : owned->params().store().values()) v += float(rng.normal(0, 0.02));  // not adaLN-Zero's zeros
    model = owned.get();
    anchors.resize(size_t(model->config().decoder.anchors) * model->config().future * 4);
    for (float& v : anchors) v = float(rng.normal(0, 0.3));
    torch_config = o.config;
  }
  const auto& cfg = model->config();
  infer::Sampler sampler(*model, anchors, opts);
  const infer::SamplerNoise noise = infer::SamplerNoise::draw(0, 2, cfg.decoder.anchors, cfg.future);
  const nn::SceneBuffers scene = nn::random_scene(1, 20, 3, 40, 7);
  ag::Tape<float> tape;
  auto plan_once = [&] {
    tape.reset();
    ag::NoGradGuard<float> guard(tape);
    nn::Context ctx{tape, model->params()};
    nn::Encoded enc = model->encode(ctx, scene.view());
    sampler.sample(ctx, enc, model->precompute(ctx, enc), noise);
  };
  std::vector<Row> rows;
  const int restore = num_threads();
  for (int threads : {1, 2}) {
    set_num_threads(threads);
    for (int i = 0; i < 3; ++i) plan_once();
    std::vector<double> ms;
    for (int i = 0; i < o.calls; ++i) {
      Timer t;
      plan_once();
      ms.push_back(t.ms());
    }
    rows.push_back({"tddm (ours)", threads, percentile(ms, 50), percentile(ms, 99)});
  }
  set_num_threads(restore);
  if (o.torch) {
    const std::string out = "/tmp/tddm_bench_plan_ref.json";
    const std::string cmd = cat(reference_command("bench_plan_ref.py"), " --config ", torch_config, " --calls ", o.calls,
                                " --out ", out);
    std::fprintf(stderr, "running the PyTorch reference: %s\n", cmd.c_str());
    TDDM_CHECK(std::system(cmd.c_str()) == 0, "bench plan: the PyTorch reference failed (tools/setup.sh --torch)");
    const json j = json::parse(read_text(out));
    for (const auto& r : j["rows"])
      rows.push_back({cat("torch ", j["torch"].get<std::string>()), r["threads"].get<int>(), r["median_ms"].get<double>(),
                      r["p99_ms"].get<double>()});
  }
  const std::string what = o.model.empty() ? o.config : o.model;
  if (o.json) {
    for (const auto& r : rows)
      std::printf("{\"model\": \"%s\", \"impl\": \"%s\", \"threads\": %d, \"steps\": %d, \"paths\": %d, \"median_ms\": %.3f, "
                  "\"p99_ms\": %.3f}\n",
                  what.c_str(), r.impl.c_str(), r.threads, opts.steps, sampler.paths(), r.median_ms, r.p99_ms);
    return;
  }
  std::printf("planning call of %s: %d solver steps, %d CFG path(s), M = %d anchors, batch 1, %d calls\n", what.c_str(),
              opts.steps, sampler.paths(), cfg.decoder.anchors, o.calls);
  std::printf("%-32s %7s %10s %10s\n", "implementation", "threads", "median ms", "p99 ms");
  for (const auto& r : rows) std::printf("%-32s %7d %10.2f %10.2f\n", r.impl.c_str(), r.threads, r.median_ms, r.p99_ms);
}

}  // namespace

void add_bench_plan(CLI::App& bench) {
  static PlanBenchOptions o;
  auto* cmd = bench.add_subcommand("plan", "latency of a planning call (encoder + all solver steps, both paths)");
  cmd->add_option("--model", o.model, "model folder (tddm export)");
  cmd->add_option("--config", o.config, "or a model config JSON, random weights");
  cmd->add_option("--calls", o.calls, "timed calls per thread count")->capture_default_str();
  cmd->add_flag("--json", o.json, "one JSON object per line");
  cmd->add_flag("--torch", o.torch, "also time the PyTorch reference running the same algorithm");
  cmd->callback([] { run_plan_bench(o); });
}

}  // namespace tddm::cli
