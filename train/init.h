// Fine-tuning: a run that starts from a model folder's weights (`tddm train --init MODEL_DIR`,
// config key "init") instead of a fresh initialization. The optimizer starts fresh; the model config
// of the run must equal the folder's, key by key, or the run stops naming the first difference.
// With new_parameters (config key "init_new_parameters") the run's model may grow the folder's, for
// example by an ego-state token: the configs may differ, but every tensor of the folder must be a
// parameter of the run with the same shape; the run's other parameters keep their fresh values.
// With `only` (config key "init_only", name prefixes such as "encoder.") just the parameters under those
// prefixes are loaded, and the rest start fresh: the ablation protocol of a decoder trained afresh on a
// shared pretrained encoder. The model configs must then agree outside "decoder" (unless a prefix loads
// decoder tensors), so a cell may change the decoder's switches but not what the encoder was trained as.
#pragma once
#include <string>
#include <vector>

#include "nn/model.h"

namespace tddm::train {

// The dotted path of the first key whose values differ between two configs ("" when equal).
std::string first_difference(const json& a, const json& b, const std::string& path = "");

// Loads DIR/model.safetensors (the EMA weights of an export) into `model` after checking DIR/config.json's
// "model" against `config`. Returns the names of the parameters left fresh (empty unless new_parameters).
std::vector<std::string> init_from_model_folder(const std::string& dir, const nn::ModelConfig& config,
                                                nn::TddmModel& model, bool new_parameters = false,
                                                const std::vector<std::string>& only = {});

}  // namespace tddm::train
