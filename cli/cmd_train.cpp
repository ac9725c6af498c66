// tddm train: a run from a config file. Data the config does not name is built on first use into the
// cache: generated scenarios and scenes (world), statistics (tddm stats) and anchors (tddm anchors).
#include <cstdio>
#include <filesystem>

#include "data/anchors.h"
#include "data/stats.h"
#include "cli/cli.h"
#include "train/trainer.h"
#include "util/files.h"
#include "world/generate.h"

namespace tddm::cli {

namespace fs = std::filesystem;

namespace {

struct TrainOptions {
  std::string config, out, resume, init;
  int64_t stop_after = 0;
  std::vector<std::string> overrides;
};

// A generated split in the cache: <cache>/world-<seed>-<count>/scenes.h5, built if absent.
std::string generated_scenes(const std::string& cache, int64_t count, uint64_t seed) {
  const fs::path dir = fs::path(cache) / cat("world-", seed, "-", count);
  const std::string scenes = (dir / "scenes.h5").string();
  if (file_exists(scenes)) return scenes;
  std::fprintf(stderr, "generating %lld scenarios (seed %llu) into %s\n", (long long)count, (unsigned long long)seed,
               dir.string().c_str());
  world::GenerateOptions g;
  g.out_dir = dir.string();
  g.count = count;
  g.seed = seed;
  world::generate_dataset(g);
  return scenes;
}

// Resolves the run's files: given ones as they are, missing ones built into the cache.
train::RunData prepare_data(const train::TrainConfig& c) {
  train::RunData d;
  d.train = c.data.train;
  d.val = c.data.val;
  if (d.train.empty()) d.train = {generated_scenes(c.data.cache, c.data.generate_scenarios, c.data.generate_seed)};
  if (d.val.empty() && c.data.generate_val_scenarios > 0)
    d.val = {generated_scenes(c.data.cache, c.data.generate_val_scenarios, c.data.generate_val_seed)};
  // Statistics and anchors live beside generated scenes, or in the cache for the user's own files.
  const fs::path base = c.data.train.empty() ? fs::path(d.train[0]).parent_path()
                                             : fs::path(c.data.cache) / fs::path(d.train[0]).stem();
  make_dirs(base.string());
  d.stats = c.data.stats;
  // Fine-tuning keeps the normalization and anchors the weights were trained with, unless given.
  if (!c.init.empty() && d.stats.empty()) d.stats = (fs::path(c.init) / "stats.json").string();
  if (!c.init.empty() && c.data.anchors.empty()) d.anchors = (fs::path(c.init) / "anchors.h5").string();
  if (d.stats.empty()) {
    d.stats = (base / "stats.json").string();
    if (!file_exists(d.stats)) {
      std::fprintf(stderr, "computing statistics of %s\n", d.train[0].c_str());
      data::compute_stats(d.train).save(d.stats);
    }
  }
  if (d.anchors.empty()) d.anchors = c.data.anchors;
  if (d.anchors.empty()) {
    d.anchors = (base / cat("anchors-k", c.model.decoder.anchors, "-seed", c.data.anchor_seed, ".h5")).string();
    if (!file_exists(d.anchors)) {
      std::fprintf(stderr, "building %d anchors from %s\n", c.model.decoder.anchors, d.train[0].c_str());
      const data::NormStats stats = d.stats == "diffusion_planner" ? data::NormStats::diffusion_planner() : data::NormStats::load(d.stats);
      data::KMeansOptions km;
      km.k = c.model.decoder.anchors;
      km.seed = c.data.anchor_seed;
      const data::Anchors a = data::build_anchors(d.train, stats, km);
      a.save(d.anchors);
      data::draw_anchors(a, fs::path(d.anchors).replace_extension(".svg").string());
    }
  }
  return d;
}

void print_result(const train::TrainResult& r, const std::string& out) {
  const auto& v = r.final_val;
  std::printf("%s after %lld steps (%.1f s, %.1f samples/s)%s\n", out.c_str(), (long long)r.steps, r.seconds, r.samples_per_s,
              r.interrupted ? " - stopped early, checkpoint saved" : "");
  if (v.samples > 0)
    std::printf("validation (%d samples, EMA weights): loss %.4f  accuracy %.3f  ADE top %.3f m / min %.3f m  FDE top %.3f m "
                "/ min %.3f m\n",
                v.samples, v.loss, v.accuracy, v.top_ade, v.min_ade, v.top_fde, v.min_fde);
}

void run_train(const TrainOptions& o) {
  train::TrainConfig cfg;
  train::RunData files;
  std::string out;
  const bool resume = !o.resume.empty();
  TDDM_CHECK(!(resume && !o.init.empty()), "train: --init starts a new run from a model folder, --resume continues a run: give one");
  if (resume) {
    out = o.resume;
    json saved = load_json_file((fs::path(out) / "config.json").string());
    apply_overrides(saved, o.overrides);
    cfg = train::train_config_from_json(saved, (fs::path(out) / "config.json").string());
    files = train::load_run_data((fs::path(out) / "files.json").string());
  } else {
    TDDM_CHECK(!o.config.empty(), "train: give --config FILE (or --resume DIR)");
    std::vector<std::string> overrides = o.overrides;
    if (!o.init.empty()) overrides.push_back("init=" + json(o.init).dump());
    cfg = train::load_train_config(o.config, overrides);
    out = o.out.empty() ? cfg.out : o.out;
    TDDM_CHECK(!out.empty(), o.config, ": no run folder: set 'out' or pass --out");
    // Before any data is generated: a missing starting folder is an error of the command line.
    TDDM_CHECK(cfg.init.empty() || fs::is_directory(cfg.init), cfg.init, ": no such model folder to start from (key 'init' / "
               "--init; write it with tddm export first)");
    files = prepare_data(cfg);
  }
  train::Trainer trainer(cfg, files, out, resume);
  print_result(trainer.run(o.stop_after), out);
}

}  // namespace

void add_train_commands(CLI::App& app) {
  static TrainOptions o;
  auto* cmd = app.add_subcommand("train", "train a model from a config file");
  cmd->add_option("--config", o.config, "training config JSON");
  cmd->add_option("--out", o.out, "run folder (default: the config's 'out')");
  cmd->add_option("--resume", o.resume, "continue the run in this folder from its checkpoint");
  cmd->add_option("--stop-after", o.stop_after,
                  "end this session after N steps with a checkpoint (the schedule stays the configured one; --resume continues)");
  cmd->add_option("--init", o.init, "start from this model folder's weights (fine-tuning; fresh optimizer)");
  cmd->add_option("overrides", o.overrides, "key.sub=value overrides");
  cmd->callback([] { run_train(o); });
}

}  // namespace tddm::cli
