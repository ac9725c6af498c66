// Fine-tuning: a run that starts from a model folder's weights (`tddm train --init MODEL_DIR`,
// config key "init") instead of a fresh initialization. The optimizer starts fresh; the model config
// of the run must equal the folder's, key by key, or the run stops naming the first difference.
#pragma once
#include <string>

#include "nn/model.h"

namespace tddm::train {

// Loads DIR/model.safetensors (the EMA weights of an export) into `model` after checking DIR/config.json's
// "model" against `config`.
void init_from_model_folder(const std::string& dir, const nn::ModelConfig& config, nn::TddmModel& model);

}  // namespace tddm::train
