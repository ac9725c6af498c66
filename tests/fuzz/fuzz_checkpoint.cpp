// Training checkpoints (train/checkpoint.cpp): the stored config, parameters, EMA, AdamW moments,
// counters and the loader's position, loaded into a tiny model.
#include "nn/model.h"
#include "tests/fuzz/fuzz_common.h"
#include "tests/fuzz/fuzz_h5.h"
#include "tests/fuzz/fuzz_models.h"
#include "train/checkpoint.h"

using namespace tddm;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static nn::TddmModel model(fuzz::tiny_model_config());
  const fuzz::H5Image image("fuzz-checkpoint.h5", data, size);
  fuzz::expect_clean([&] { train::checkpoint_config(image.path()); }, image.path());
  fuzz::expect_clean(
      [&] {
        std::vector<float> ema;
        train::AdamW adam;
        train::TrainState state;
        train::load_checkpoint(image.path(), model, ema, adam, state);
      },
      image.path());
  return 0;
}
