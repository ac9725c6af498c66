// safetensors reader (nn/safetensors.cpp): header length, JSON header, offsets against the file and
// the model, non-finite weights. Input: a whole .safetensors file, loaded into a tiny model.
#include "nn/model.h"
#include "nn/safetensors.h"
#include "tests/fuzz/fuzz_common.h"
#include "tests/fuzz/fuzz_models.h"

using namespace tddm;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static nn::TddmModel model(fuzz::tiny_model_config());
  static const std::string path = (fuzz::scratch_dir() / "weights.safetensors").string();
  fuzz::write_bytes(path, data, size);
  fuzz::expect_clean([&] { nn::read_safetensors_metadata(path); }, path);
  fuzz::expect_clean([&] { nn::load_safetensors(path, model.params().store()); }, path);
  return 0;
}
