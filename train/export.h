// Export: a training run's checkpoint -> the deployable model folder that infer/model_folder.h reads
// (model.safetensors with the EMA weights, config.json with the resolved model and inference config,
// anchors.h5, stats.json). Built beside the target and swapped in: no half-written folder ever stands
// under the final name.
#pragma once
#include <string>

namespace tddm::train {

// Exports the run's latest checkpoint, or with step > 0 the kept checkpoints/step-<step>.h5
// (log.keep_every). A staged run (train/stages.h) exports its last stage. Returns the exported step.
int64_t export_model_folder(const std::string& run_dir, const std::string& out_dir, int64_t step = 0);

}  // namespace tddm::train
