// Training a run folder, in one stage or several. A config with "stages" (a list of partial configs)
// trains them in turn, each laid over the config: stage K in OUT/stage-K, stage 1 from the config's
// own start (fresh weights or 'init'), each later stage from the exported EMA weights of the one
// before (OUT/stage-K/model) with a fresh optimizer, EMA and schedule, exactly as `tddm train --init`
// does. So a staged run gives the bits of the same stages run by hand, and a recipe made of a long
// schedule and a warm restart at a lower learning rate (or a change of data, or an input switched on
// with init_new_parameters) is one file.
#pragma once
#include <string>

#include "train/config.h"
#include "train/trainer.h"

namespace tddm::train {

// OUT/stage-K (K from 1).
std::string stage_dir(const std::string& out, size_t k);
// The config of stage K (from 1) of a staged run in `out`.
TrainConfig stage_config(const TrainConfig& base, const std::string& out, size_t k);
// The folder whose checkpoints hold a run's model: the run folder itself, or a staged run's last stage.
std::string final_run_dir(const std::string& run_dir);
// The steps x batch a run trains, over all its stages (each to its end_step, else its steps); 0 when
// a stage's budget is in epochs or time only (its step count depends on the data or the machine).
int64_t planned_samples(const TrainConfig& cfg);
// Whether `out` holds a run that --resume can continue (a checkpoint, or a staged run's config).
bool run_started(const std::string& out);

// The run's files, prepared by rank 0 first under MPI (the other ranks then find them).
RunData prepare_run_data_once(const TrainConfig& cfg);

// Trains the run in `out` to its end (or to stop_after steps in this call, over all stages):
// resume continues a run written by an earlier call. For a staged run the result counts the
// steps of every stage and this call's time; the validation is the last stage's.
TrainResult train_run(const TrainConfig& cfg, const std::string& out, bool resume, int64_t stop_after = 0);

}  // namespace tddm::train
