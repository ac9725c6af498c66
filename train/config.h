// A training run described by one JSON file: data, model, objective switches, optimizer, schedule,
// EMA, batch, length, wall-clock limit, seed, logging, output. Defaults below; "include" of other
// files; key.sub=value overrides; unknown keys, wrong types and impossible combinations are errors
// naming the key. The resolved config (with the model config inlined) is saved in the run folder.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "data/augment.h"
#include "nn/config.h"
#include "nn/sampler_options.h"

namespace tddm::train {

using tddm::json;

struct DataConfig {
  std::vector<std::string> train, val;  // scene-tensor files; empty: generated into the cache
  int generate_scenarios = 0, generate_val_scenarios = 0;
  uint64_t generate_seed = 1, generate_val_seed = 2;
  std::string cache = "cache";
  std::string stats;    // stats.json; "" = computed from the training files (cached); "diffusion_planner" = preset
  std::string anchors;  // anchors.h5; "" = k-means on the training files (cached)
  uint64_t anchor_seed = 0;
  int workers = 2;
  int shuffle_window = 16;
  bool augment = true;
  data::AugmentOptions augment_options;  // data.augment_probability, _min_speed, _half_width (enabled: augment)
  std::vector<std::string> scenario_types;
  int val_samples = 512;  // validation subset (evenly spaced over the val files)
};

struct OptimConfig {
  double lr = 5e-4, weight_decay = 0.01, beta1 = 0.9, beta2 = 0.999, eps = 1e-8;
  double grad_clip = 5.0;  // max global grad norm; 0 = off
  int warmup_steps = 500;
  std::string schedule = "constant";  // "constant" or "cosine" (after warm-up, down to min_lr)
  double min_lr = 0.0;
  double ema_decay = 0.999;
  bool ema_warmup = true;  // decay = min(ema_decay, (1 + step) / (10 + step))
};

struct ObjectiveConfig {
  double t_min = 1e-3, t_max = 1.0;  // config keys diffusion.t_min, diffusion.t_max
  // The paper's independent noise: each group's timestep drawn on its own (off: one t per anchor).
  bool independent_noise = true;     // diffusion.independent_noise
  double lambda = 1.0;               // loss.lambda: BCE weight (mean over anchors)
  double gamma = 1.0;                // loss.gamma: continuity weight
  // loss.channel_weights: the L1 term's weight of each normalized channel (x, y, cos, sin). With
  // positions over 20 m a lateral metre costs 0.05 while a heading error of 0.05 rad costs the same;
  // a larger y weight asks the plan to place itself in its lane (diagnosis.md, section 5.8).
  std::array<double, 4> channel_weights = {1.0, 1.0, 1.0, 1.0};
  // loss.kept_slot: weight of a second L1 term on the slot the model scores highest, for samples whose
  // top slot is not the labelled anchor (a mean over the whole batch). Inference keeps the top slot's
  // plan whether or not it is the expert's nearest anchor; without this term only the labelled slot
  // is ever trained toward the expert (issue 14: the top slot on recorded scenes is the labelled one
  // in 0.54 of samples).
  double kept_slot = 0.0;
};

struct TrainConfig {
  nn::ModelConfig model;
  std::string model_source;  // where the model config came from
  DataConfig data;
  OptimConfig optim;
  ObjectiveConfig objective;
  // Every sampler key, stored with the run and exported to the model folder. "inference.t_max" left
  // null is the objective's t_max.
  nn::SamplerOptions inference;
  int batch_size = 64;
  int shards = 2;          // data-parallel micro-batches per step (fixes the arithmetic, not the threads)
  int64_t steps = 0;       // > 0: train this many steps ...
  double epochs = 0;       // ... else this many epochs
  int64_t end_step = 0;    // > 0: end the run at this step of its schedule (a cut schedule; 0 = its end)
  double time_limit_s = 0; // wall-clock limit (0 = none): stop, checkpoint, finish
  uint64_t seed = 3407;
  int threads = 0;         // 0 = all cores
  int log_every = 50, val_every = 500, checkpoint_every = 1000;
  int keep_every = 0;  // also keep checkpoints/step-N.h5 every N steps (scaling studies); 0 = off
  std::string out;         // run folder
  std::string nan_policy = "stop";  // "stop" or "skip"
  std::string init;                 // a model folder whose weights start the run (fine-tuning); "" = fresh
  bool init_new_parameters = false;  // the run's model may add parameters to init's (they start fresh)
  std::vector<std::string> init_only;  // load only init's parameters under these name prefixes ([] = all)
  std::vector<std::string> freeze;     // parameters under these name prefixes are not trained
  bool progress = true;
  // Stages (train/stages.h): partial configs laid over this one and trained in turn, each from the
  // one before's exported weights. Empty: one run.
  std::vector<json> stages;

  json resolved;  // the full resolved config (model inlined), saved as config.json
};

// The defaults (also the schema checked against): every key below, once, from the structs'
// initializers through the field table in config.cpp.
json train_defaults();
// Reads a config file with its includes and overrides. A "model" key holds either a model config
// object or the path of a model config file (relative to the file that names it).
TrainConfig load_train_config(const std::string& path, const std::vector<std::string>& overrides);
// From an already resolved config (a run folder's config.json).
TrainConfig train_config_from_json(const json& resolved, const std::string& source);
// One stage's config: the resolved base config without its stages, with the stage's keys laid over it.
json stage_json(const json& resolved_base, const json& stage);

}  // namespace tddm::train
