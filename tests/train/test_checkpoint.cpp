// Checkpoints: a round trip restores everything; a checkpoint holding a non-finite value or a negative
// counter is refused where it is read (resume and export both read through load_checkpoint).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "nn/model.h"
#include "tests/error_of.h"
#include "train/checkpoint.h"

using namespace tddm;

namespace {

nn::ModelConfig tiny() {
  nn::ModelConfig cfg;
  cfg.hidden = 16, cfg.heads = 2, cfg.encoder.fusion_depth = 1, cfg.decoder.depth = 1;
  return cfg;
}

std::string load_error(const std::string& path) {
  nn::TddmModel model(tiny());
  std::vector<float> ema;
  train::AdamW adam;
  train::TrainState state;
  return test::error_of([&] { train::load_checkpoint(path, model, ema, adam, state); });
}

}  // namespace

TEST(Checkpoint, RoundTripsAndRefusesNonFiniteValuesAndNegativeCounters) {
  const std::string path =
      (std::filesystem::temp_directory_path() / ("tddm_test_checkpoint_" + std::to_string(::getpid()) + ".h5")).string();
  nn::TddmModel model(tiny());
  model.initialize(3);
  const size_t n = size_t(model.params().store().numel());
  std::vector<float> ema = model.params().store().values();
  train::AdamW adam(n);
  adam.set_steps(12);
  train::TrainState state;
  state.step = 12, state.samples = 768;
  const json config = {{"steps", 100}};

  train::save_checkpoint(path, model, ema, adam, state, config);
  {
    nn::TddmModel back(tiny());
    std::vector<float> ema_back;
    train::AdamW adam_back;
    train::TrainState state_back;
    train::load_checkpoint(path, back, ema_back, adam_back, state_back);
    EXPECT_EQ(back.params().store().values(), model.params().store().values());
    EXPECT_EQ(ema_back, ema);
    EXPECT_EQ(adam_back.steps(), 12);
    EXPECT_EQ(state_back.step, 12);
    EXPECT_EQ(state_back.samples, 768);
  }

  const auto& last = model.params().store().entries().back();
  std::vector<float> bad_ema = ema;
  bad_ema[size_t(last.offset)] = std::nanf("");
  train::save_checkpoint(path, model, bad_ema, adam, state, config);
  std::string err = load_error(path);
  EXPECT_NE(err.find("dataset 'ema' holds nan in parameter '" + last.name + "'"), std::string::npos) << err;

  adam.m()[0] = INFINITY;
  train::save_checkpoint(path, model, ema, adam, state, config);
  err = load_error(path);
  EXPECT_NE(err.find("dataset 'adam_m' holds inf"), std::string::npos) << err;
  adam.m()[0] = 0;

  state.step = -5;
  train::save_checkpoint(path, model, ema, adam, state, config);
  err = load_error(path);
  EXPECT_NE(err.find("negative or non-finite counters (step -5"), std::string::npos) << err;
  std::filesystem::remove(path);
}
