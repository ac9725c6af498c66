// tddm train: a run from a config file. Data the config does not name is built on first use into the
// cache: generated scenarios and scenes (world), statistics (tddm stats) and anchors (tddm anchors).
#include <cstdio>
#include <filesystem>

#include "cli/cli.h"
#include "train/stages.h"
#include "util/dist.h"

namespace tddm::cli {

namespace fs = std::filesystem;

namespace {

struct TrainOptions {
  std::string config, out, resume, init;
  int64_t stop_after = 0;
  std::vector<std::string> overrides;
};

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
  std::string out;
  const bool resume = !o.resume.empty();
  TDDM_CHECK(!(resume && !o.init.empty()), "train: --init starts a new run from a model folder, --resume continues a run: give one");
  if (resume) {
    out = o.resume;
    json saved = load_json_file((fs::path(out) / "config.json").string());
    apply_overrides(saved, o.overrides);
    cfg = train::train_config_from_json(saved, (fs::path(out) / "config.json").string());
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
  }
  const train::TrainResult r = train::train_run(cfg, out, resume, o.stop_after);
  if (dist::world().rank == 0) print_result(r, out);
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
