#include "train/export.h"

#include <unistd.h>

#include <filesystem>

#include "nn/safetensors.h"
#include "train/checkpoint.h"
#include "train/config.h"
#include "train/stages.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::train {

namespace fs = std::filesystem;

namespace {

// The files an export writes; anything else in an existing folder (a model card, check.json) is the
// user's and moves into the new folder with it.
bool written_by_export(const fs::path& name) {
  for (const char* f : {"model.safetensors", "config.json", "anchors.h5", "stats.json"})
    if (name == f) return true;
  return false;
}

// An existing --out is replaced only when it is empty or a model folder (its config.json says so):
// never a folder that holds something else, which replacing would delete.
void check_replaceable(const fs::path& out) {
  if (!fs::exists(out)) return;
  TDDM_CHECK(fs::is_directory(out), out.string(), ": exists and is not a folder; choose another --out");
  if (fs::is_empty(out)) return;
  const fs::path cfg = out / "config.json";
  bool model_folder = false;
  if (fs::exists(cfg)) {
    try {
      model_folder = load_json_file(cfg.string()).value("format", "") == "tddm.model_folder";
    } catch (const Error&) {
    }
  }
  TDDM_CHECK(model_folder, out.string(), ": exists and is not a model folder (no config.json with format "
             "tddm.model_folder); refusing to replace it: choose another --out or remove it yourself");
}

}  // namespace

int64_t export_model_folder(const std::string& staged_or_run_dir, const std::string& out_dir, int64_t step) {
  const std::string run_dir = final_run_dir(staged_or_run_dir);  // a staged run's model is its last stage's
  const std::string cfg_path = (fs::path(run_dir) / "config.json").string();
  const json run = load_json_file(cfg_path);
  const TrainConfig cfg = train_config_from_json(run, cfg_path);
  nn::TddmModel model(cfg.model);
  std::vector<float> ema;
  AdamW adam(size_t(model.params().store().numel()));
  TrainState state;
  const fs::path ck = step > 0 ? fs::path(run_dir) / "checkpoints" / cat("step-", step, ".h5") : fs::path(run_dir) / "checkpoint.h5";
  TDDM_CHECK(fs::exists(ck), ck.string(), ": no such checkpoint", step > 0 ? " (kept checkpoints need log.keep_every)" : "");
  load_checkpoint(ck.string(), model, ema, adam, state);
  const json config = {{"format", "tddm.model_folder"},
                       {"format_version", nn::kModelFolderVersion},
                       {"model", cfg.model.to_json()},
                       {"inference", cfg.inference.to_json()},  // every sampler key the run fixed
                       {"diffusion", run["diffusion"]},
                       {"source", {{"run", fs::absolute(run_dir).string()}, {"step", state.step}, {"weights", "ema"}}}};
  const fs::path out(out_dir), tmp(out_dir + ".tmp." + std::to_string(::getpid()));
  check_replaceable(out);
  fs::remove_all(tmp);
  struct RemoveUnlessMoved {  // a failed export (a full disk, say) leaves no half-written folder
    fs::path path;
    bool moved = false;
    ~RemoveUnlessMoved() {
      std::error_code ec;
      if (!moved) fs::remove_all(path, ec);
    }
  } partial{tmp};
  make_dirs(tmp.string());
  nn::save_safetensors((tmp / "model.safetensors").string(), model.params().store(),
                       {{"config", cfg.model.to_json().dump()}, {"format", "tddm"}, {"weights", "ema"}}, &ema);
  write_text_atomic((tmp / "config.json").string(), config.dump(2) + "\n");
  fs::copy_file(fs::path(run_dir) / "anchors.h5", tmp / "anchors.h5");
  fs::copy_file(fs::path(run_dir) / "stats.json", tmp / "stats.json");
  if (fs::exists(out))
    for (const auto& e : fs::directory_iterator(out))
      if (!written_by_export(e.path().filename()))
        fs::copy(e.path(), tmp / e.path().filename(), fs::copy_options::recursive | fs::copy_options::copy_symlinks);
  const fs::path old(out_dir + ".old." + std::to_string(::getpid()));
  if (fs::exists(out)) fs::rename(out, old);
  fs::rename(tmp, out);
  partial.moved = true;
  fs::remove_all(old);
  remove_stale_temporaries(out_dir);  // folders of exports killed before their rename
  return state.step;
}

}  // namespace tddm::train
