// The training loop: batches from the loader, the objective, backward, non-finite checks, clipping,
// AdamW, EMA; metrics.jsonl lines, validation, checkpoints (every K steps, at the end, on SIGINT or
// the wall-clock limit), a progress bar, and a loss-curve picture at the end.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "data/stats.h"
#include "nn/model.h"
#include "train/config.h"
#include "train/objective.h"

namespace tddm::train {

// Files the run reads (resolved by the caller: given, or generated into the cache).
struct RunData {
  std::vector<std::string> train, val;
  std::string stats, anchors;
};
// A run folder's files.json: the files a run trained on, beside its config.json (which holds the
// configuration only), so that --resume reads the same data.
void save_run_data(const RunData& d, const std::string& path);
RunData load_run_data(const std::string& path);

// Validation figures (trajectory errors in metres).
struct ValMetrics {
  int samples = 0;
  double loss = 0, l1 = 0, continuity = 0, bce = 0, accuracy = 0;
  // From one model call with every group at t_max: the top-scored anchor's prediction, and the best of
  // all anchors' predictions (min over anchors).
  double top_ade = 0, top_fde = 0, min_ade = 0, min_fde = 0;
};

// The validation figures of a model on a set of batches (eval mode, no gradients, fixed noise).
ValMetrics validate(nn::TddmModel& model, const Objective& objective, const data::NormStats& stats,
                    const std::vector<data::SceneBatch>& batches, uint64_t seed, double t_max);

struct TrainResult {
  int64_t steps = 0;
  double seconds = 0;
  double samples_per_s = 0;
  bool interrupted = false;  // SIGINT or the wall-clock limit
  ValMetrics final_val;
};

class Trainer {
 public:
  // out: the run folder (created). resume: continue from out/checkpoint.h5.
  Trainer(TrainConfig cfg, RunData data, std::string out, bool resume);
  ~Trainer();
  // Trains to the configured end. stop_after > 0 stops this session after that many steps as an
  // interruption would (checkpoint, then return): tests use it to check that resuming is exact.
  TrainResult run(int64_t stop_after = 0);

  // The model after construction (weights restored when resuming); exposed for tests.
  nn::TddmModel& model() { return *model_; }
  const std::vector<float>& ema() const { return ema_; }
  // Steps trained so far (restored when resuming).
  int64_t step() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<nn::TddmModel> model_;
  std::vector<float> ema_;
};

// The loss-curve picture of a run folder's metrics.jsonl (train and validation loss, validation ADE).
void plot_metrics(const std::string& metrics_jsonl, const std::string& svg_path);

}  // namespace tddm::train
