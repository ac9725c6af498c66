#include "train/init.h"

#include <filesystem>

#include "nn/safetensors.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::train {

namespace fs = std::filesystem;

std::string first_difference(const json& a, const json& b, const std::string& path) {
  if (a.is_object() && b.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it) {
      const std::string key = path.empty() ? it.key() : path + "." + it.key();
      if (!b.contains(it.key())) return key;
      const std::string d = first_difference(it.value(), b[it.key()], key);
      if (!d.empty()) return d;
    }
    for (auto it = b.begin(); it != b.end(); ++it)
      if (!a.contains(it.key())) return path.empty() ? it.key() : path + "." + it.key();
    return "";
  }
  return a == b ? "" : (path.empty() ? "(root)" : path);
}

std::vector<std::string> init_from_model_folder(const std::string& dir, const nn::ModelConfig& config,
                                                nn::TddmModel& model, bool new_parameters,
                                                const std::vector<std::string>& only) {
  TDDM_CHECK(fs::is_directory(dir), dir, ": not a model folder (no such directory) for init");
  const std::string cfg_path = (fs::path(dir) / "config.json").string();
  const json folder = load_json_file(cfg_path);
  TDDM_CHECK(folder.contains("model"), cfg_path, ": needs key 'model'");
  const nn::ModelConfig theirs = nn::ModelConfig::from_json(folder["model"], cfg_path);
  const std::string weights = (fs::path(dir) / "model.safetensors").string();
  if (new_parameters) {  // the tensors, not the configs, must agree (load_safetensors names a mismatch)
    std::vector<std::string> fresh;
    nn::load_safetensors(weights, model.params().store(), nullptr, &fresh);
    return fresh;
  }
  json a = config.to_json(), b = theirs.to_json();
  bool loads_decoder = false;
  for (const auto& p : only) loads_decoder = loads_decoder || p.starts_with("decoder") || std::string("decoder").starts_with(p);
  if (!only.empty() && !loads_decoder) a.erase("decoder"), b.erase("decoder");
  const std::string diff = first_difference(a, b, "");
  if (!diff.empty()) {
    std::string pointer = "/" + diff;
    for (char& c : pointer) c = c == '.' ? '/' : c;
    const json::json_pointer p(diff == "(root)" ? "" : pointer);
    fail("init: model key '", diff, "' differs: the run has ", a.contains(p) ? a[p].dump() : "nothing", ", ", cfg_path,
         " has ", b.contains(p) ? b[p].dump() : "nothing");
  }
  if (only.empty()) {
    nn::load_safetensors(weights, model.params().store());
    return {};
  }
  std::vector<std::string> fresh;
  nn::load_safetensors(weights, model.params().store(), nullptr, &fresh, &only);
  return fresh;
}

}  // namespace tddm::train
