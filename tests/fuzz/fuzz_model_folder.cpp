// Model folders (infer/model_folder.cpp): config.json (format version, model, inference keys) and
// stats.json are the input, split at the first line "#stats.json"; the folder's model.safetensors
// and anchors.h5 are a valid tiny model's, written once, so a good config reaches the weights.
#include <filesystem>
#include <string_view>

#include "data/anchors.h"
#include "data/stats.h"
#include "infer/model_folder.h"
#include "nn/model.h"
#include "nn/safetensors.h"
#include "tests/fuzz/fuzz_common.h"
#include "tests/fuzz/fuzz_models.h"

using namespace tddm;
namespace fs = std::filesystem;

namespace {

fs::path folder() {
  static const fs::path dir = [] {
    const fs::path d = fuzz::scratch_dir() / "model";
    fs::create_directories(d);
    const nn::ModelConfig cfg = fuzz::tiny_model_config();
    nn::TddmModel model(cfg);
    model.initialize(1);
    nn::save_safetensors((d / "model.safetensors").string(), model.params().store(), {{"config", cfg.to_json().dump()}});
    const data::Anchors anchors = fuzz::straight_anchors(cfg.decoder.anchors);
    anchors.save((d / "anchors.h5").string());
    return d;
  }();
  return dir;
}

// A config.json asking for a model of gigabytes is legitimate (the loader builds it, then refuses
// the tiny weights): the fuzzer skips those inputs instead of reporting them as out-of-memory.
bool every_integer_at_most(const json& j, int64_t bound) {
  if (j.is_number_integer()) return j.get<int64_t>() <= bound;
  if (j.is_structured())
    for (const auto& v : j)
      if (!every_integer_at_most(v, bound)) return false;
  return true;
}

bool modest_model(const fs::path& config_path) {
  try {
    const json c = load_json_file(config_path.string());
    return !c.is_object() || !c.contains("model") || every_integer_at_most(c["model"], 128);
  } catch (const std::exception&) {
    return true;  // the loader reports it
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const fs::path dir = folder();
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const size_t split = input.find("\n#stats.json\n");
  const std::string_view config = input.substr(0, split);
  const std::string_view stats = split == std::string_view::npos ? std::string_view() : input.substr(split + 13);
  fuzz::write_bytes(dir / "config.json", reinterpret_cast<const uint8_t*>(config.data()), config.size());
  fuzz::write_bytes(dir / "stats.json", reinterpret_cast<const uint8_t*>(stats.data()), stats.size());
  if (!modest_model(dir / "config.json")) return 0;
  // The error names the folder's file at fault (config.json or stats.json), both under dir.
  fuzz::expect_clean([&] { infer::load_model_folder(dir.string()); }, dir.string());
  return 0;
}
