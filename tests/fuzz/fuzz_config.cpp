// JSON configs (util/config.cpp, train/config.cpp, nn/config.cpp): parsing, includes, repeated keys,
// depth, unknown keys, types and bounds, stages. Input: a training config; the project's own
// configs lie beside it (train/ and model/ of a scratch copy of configs/), so includes resolve.
#include <filesystem>

#include "nn/config.h"
#include "tests/fuzz/fuzz_common.h"
#include "train/config.h"

using namespace tddm;
namespace fs = std::filesystem;

namespace {

fs::path config_dir() {
  static const fs::path dir = [] {
    const fs::path d = fuzz::scratch_dir() / "configs";
    fs::create_directories(d);
    for (const char* sub : {"train", "model", "ablation"}) {
      const fs::path from = fs::path(TDDM_SOURCE_DIR) / "configs" / sub;
      if (fs::exists(from)) fs::copy(from, d / sub, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    }
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = (config_dir() / "train" / "fuzz-config.json").string();
  fuzz::write_bytes(path, data, size);
  // An error may name an included file rather than the input, so any one-line tddm::Error passes.
  fuzz::expect_clean([&] { train::load_train_config(path, {}); }, "");
  fuzz::expect_clean([&] { nn::load_model_config(path); }, "");
  return 0;
}
