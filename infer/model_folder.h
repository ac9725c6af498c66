// The deployable model folder (written by `tddm export`, cli/cmd_export.cpp; read by `tddm plan`, `tddm simulate --planner
// tddm`, `tddm evaluate` and `tddm bench plan`):
//   model.safetensors  EMA weights, the model config in its metadata
//   config.json        {"model": ..., "inference": ..., "diffusion": ..., "source": ...}
//   anchors.h5         [M, 80, 4] in metres
//   stats.json         normalization statistics
#pragma once
#include <memory>
#include <string>

#include "data/anchors.h"
#include "data/stats.h"
#include "infer/sampler.h"
#include "nn/model.h"
#include "nn/safetensors.h"

namespace tddm::infer {

using nn::kModelFolderVersion;  // config.json's "format_version" (nn/safetensors.h)

struct ModelFolder {
  std::string dir;
  json config;
  nn::ModelConfig model_config;
  SamplerOptions sampler;  // from config.json's "inference" (with overrides applied)
  data::NormStats stats;
  data::Anchors anchors;
  std::unique_ptr<nn::TddmModel> model;
};

// Loads and checks every file; overrides ("inference.steps=3", "inference.cfg_scale=1.5") reach the sampler.
ModelFolder load_model_folder(const std::string& dir, const std::vector<std::string>& overrides = {});

}  // namespace tddm::infer
