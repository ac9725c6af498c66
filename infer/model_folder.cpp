#include "infer/model_folder.h"

#include <filesystem>

#include "nn/safetensors.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::infer {

namespace fs = std::filesystem;

ModelFolder load_model_folder(const std::string& dir, const std::vector<std::string>& overrides) {
  ModelFolder f;
  f.dir = dir;
  TDDM_CHECK(fs::is_directory(dir), dir, ": not a model folder (no such directory)");
  const std::string cfg_path = (fs::path(dir) / "config.json").string();
  f.config = load_json_file(cfg_path);
  TDDM_CHECK(f.config.contains("model") && f.config.contains("inference"), cfg_path, ": needs keys 'model' and 'inference'");
  // Folders exported before the format was versioned carry no version: they are version 1.
  const json version = f.config.value("format_version", json(kModelFolderVersion));
  TDDM_CHECK(version.is_number_integer() && version.get<int>() == kModelFolderVersion, cfg_path, ": key 'format_version' is ",
             version.dump(), ", this build reads model folders of version ", kModelFolderVersion);
  f.model_config = nn::ModelConfig::from_json(f.config["model"], cfg_path);
  // Sampler overrides: inference.<key>=value, the key of training configs and config.json alike.
  json root = {{"inference", f.config["inference"]}};
  for (const auto& o : overrides) {
    TDDM_CHECK(o.rfind("inference.", 0) == 0, "tddm planner: override '", o,
               "' must start with 'inference.' (e.g. inference.cfg_scale=1.5)");
    apply_override(root, o);
  }
  f.sampler = SamplerOptions::from_json(root["inference"], cfg_path, "inference.");
  f.stats = data::NormStats::load((fs::path(dir) / "stats.json").string());
  f.anchors = data::Anchors::load((fs::path(dir) / "anchors.h5").string());
  TDDM_CHECK(f.anchors.k == f.model_config.decoder.anchors, (fs::path(dir) / "anchors.h5").string(), ": ", f.anchors.k,
             " anchors for a model with decoder.anchors = ", f.model_config.decoder.anchors);
  f.model = std::make_unique<nn::TddmModel>(f.model_config);
  nn::load_safetensors((fs::path(dir) / "model.safetensors").string(), f.model->params().store());
  return f;
}

}  // namespace tddm::infer
