#include "train/stages.h"

#include <cstdio>
#include <filesystem>

#include "nn/model.h"
#include "train/export.h"
#include "train/init.h"
#include "train/prepare.h"
#include "util/dist.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::train {

namespace fs = std::filesystem;

namespace {

std::string stage_model_dir(const std::string& out, size_t k) { return (fs::path(stage_dir(out, k)) / "model").string(); }

bool stage_done(const std::string& out, size_t k) { return file_exists(stage_model_dir(out, k) + "/config.json"); }

// The step a finished stage ended at (its model folder records it).
int64_t finished_steps(const std::string& out, size_t k) {
  const std::string path = stage_model_dir(out, k) + "/config.json";
  return load_json_file(path).at("source").at("step").get<int64_t>();
}

// A fresh staged run owns its stage folders: anything an earlier run left in them (a checkpoint, an
// exported model) would otherwise be taken for this run's progress by a later --resume.
void clear_stage_folders(const std::string& out, size_t stages) {
  for (size_t k = 1; k <= stages; ++k) fs::remove_all(stage_dir(out, k));
}

// Before anything trains: a stage whose model differs from the one before's must grow it
// (init_new_parameters, every tensor kept with its shape), or the run would stop hours in.
void check_stage_models(const TrainConfig& cfg, const std::string& out) {
  for (size_t k = 2; k <= cfg.stages.size(); ++k) {
    const TrainConfig before = stage_config(cfg, out, k - 1), stage = stage_config(cfg, out, k);
    const std::string diff = first_difference(stage.model.to_json(), before.model.to_json());
    if (diff.empty()) continue;
    const std::string where = cat("stages[", k - 1, "]");
    TDDM_CHECK(stage.init_new_parameters, where, ": model key '", diff, "' differs from the stage before's: set "
               "\"init_new_parameters\": true in this stage to grow that model (its tensors kept, new ones fresh)");
    nn::TddmModel a(before.model), b(stage.model);
    const auto& grown = b.params().store();
    for (const auto& e : a.params().store().entries()) {
      const auto p = grown.find(e.name);
      TDDM_CHECK(p.valid() && grown.entry(p).shape == e.shape, where, ": the stage before's tensor '", e.name,
                 "' is ", p.valid() ? "of another shape" : "missing", " in this stage's model (model key '", diff, "')");
    }
  }
}

}  // namespace

std::string stage_dir(const std::string& out, size_t k) { return (fs::path(out) / cat("stage-", k)).string(); }

TrainConfig stage_config(const TrainConfig& base, const std::string& out, size_t k) {
  TDDM_CHECK(k >= 1 && k <= base.stages.size(), "stage ", k, " of a run with ", base.stages.size(), " stages");
  json j = stage_json(base.resolved, base.stages[k - 1]);
  if (k > 1) j["init"] = stage_model_dir(out, k - 1);
  // A later stage continues the whole model of the one before: the base's init_only chose what stage 1
  // loads, not what later stages drop (freeze, by contrast, carries over unless a stage sets it).
  if (k > 1 && !base.stages[k - 1].contains("init_only")) j["init_only"] = json::array();
  return train_config_from_json(j, cat(out, " stage ", k));
}

std::string final_run_dir(const std::string& run_dir) {
  const std::string cfg = (fs::path(run_dir) / "config.json").string();
  if (!file_exists(cfg)) return run_dir;  // the caller's own check names what is missing
  const json j = load_json_file(cfg);
  if (!j.contains("stages") || !j["stages"].is_array() || j["stages"].empty()) return run_dir;
  return stage_dir(run_dir, j["stages"].size());
}

int64_t planned_samples(const TrainConfig& cfg) {
  auto samples = [](const TrainConfig& c) -> int64_t {
    if (c.steps <= 0) return 0;  // a time limit only shortens a step budget: the steps bound it
    return (c.end_step > 0 ? c.end_step : c.steps) * c.batch_size;
  };
  if (cfg.stages.empty()) return samples(cfg);
  int64_t total = 0;
  for (size_t k = 1; k <= cfg.stages.size(); ++k) {
    const int64_t n = samples(stage_config(cfg, "planned", k));
    if (n == 0) return 0;
    total += n;
  }
  return total;
}

bool run_started(const std::string& out) {
  if (file_exists((fs::path(out) / "checkpoint.h5").string())) return true;
  const std::string cfg = (fs::path(out) / "config.json").string();
  return file_exists(cfg) && load_json_file(cfg).contains("stages");
}

RunData prepare_run_data_once(const TrainConfig& cfg) {
  RunData files;
  if (dist::world().rank == 0) files = prepare_run_data(cfg);
  dist::barrier();
  if (dist::world().rank != 0) files = prepare_run_data(cfg);
  return files;
}

TrainResult train_run(const TrainConfig& cfg, const std::string& out, bool resume, int64_t stop_after) {
  if (cfg.stages.empty()) {
    const RunData files = resume ? load_run_data((fs::path(out) / "files.json").string()) : prepare_run_data_once(cfg);
    Trainer trainer(cfg, files, out, resume);
    return trainer.run(stop_after);
  }
  const bool writer = dist::world().rank == 0;
  const size_t n = cfg.stages.size();
  check_stage_models(cfg, out);
  if (!resume && writer) {
    make_dirs(out);
    clear_stage_folders(out, n);
    write_text_atomic((fs::path(out) / "config.json").string(), cfg.resolved.dump(2) + "\n");
  }
  dist::barrier();
  TrainResult total;
  int64_t session_steps = 0;
  double session_samples = 0;
  for (size_t k = 1; k <= n; ++k) {
    if (stage_done(out, k)) {
      total.steps += finished_steps(out, k);
      continue;
    }
    if (stop_after > 0 && session_steps >= stop_after) {
      total.interrupted = true;
      break;
    }
    const TrainConfig stage = stage_config(cfg, out, k);
    const std::string dir = stage_dir(out, k);
    const bool stage_resume = file_exists((fs::path(dir) / "checkpoint.h5").string());
    if (writer) std::fprintf(stderr, "stage %zu of %zu%s: %s\n", k, n, stage_resume ? " (resumed)" : "", dir.c_str());
    const RunData files = stage_resume ? load_run_data((fs::path(dir) / "files.json").string()) : prepare_run_data_once(stage);
    Trainer trainer(stage, files, dir, stage_resume);
    const int64_t before = trainer.step();
    const TrainResult r = trainer.run(stop_after > 0 ? stop_after - session_steps : 0);
    session_steps += r.steps - before;
    total.seconds += r.seconds;
    session_samples += r.samples_per_s * r.seconds;
    total.steps += r.steps;
    total.final_val = r.final_val;
    if (r.interrupted) {
      total.interrupted = true;
      break;
    }
    if (writer) export_model_folder(dir, stage_model_dir(out, k));
    dist::barrier();  // the next stage reads the exported folder on every rank
  }
  total.samples_per_s = total.seconds > 0 ? session_samples / total.seconds : 0;
  return total;
}

}  // namespace tddm::train
