// Writes the seed files of the fuzz corpora that the project's own writers make (tiny weights, a
// checkpoint, anchors, a model folder's config.json and stats.json):
//   fuzz_make_seeds tests/fuzz/corpus
// The scene, scenario and config seeds are files the CLI and configs/ already hold (tools/fuzz.sh).
#include <filesystem>
#include <fstream>
#include <iostream>

#include "data/anchors.h"
#include "data/stats.h"
#include "infer/sampler.h"
#include "nn/model.h"
#include "nn/safetensors.h"
#include "tests/fuzz/fuzz_models.h"
#include "train/checkpoint.h"

using namespace tddm;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: fuzz_make_seeds CORPUS_DIR\n";
    return 2;
  }
  const fs::path out = argv[1];
  for (const char* d : {"safetensors", "checkpoint", "anchors", "model_folder"}) fs::create_directories(out / d);
  const nn::ModelConfig cfg = fuzz::tiny_model_config();
  nn::TddmModel model(cfg);
  model.initialize(1);
  nn::save_safetensors((out / "safetensors" / "tiny.safetensors").string(), model.params().store(),
                       {{"config", cfg.to_json().dump()}});

  const size_t n = size_t(model.params().store().numel());
  train::AdamW adam(n);
  adam.set_steps(3);
  train::TrainState state;
  state.step = 3, state.samples = 12;
  train::save_checkpoint((out / "checkpoint" / "tiny.h5").string(), model, model.params().store().values(), adam,
                         state, {{"steps", 10}, {"model", cfg.to_json()}});

  const data::Anchors anchors = fuzz::straight_anchors(cfg.decoder.anchors);
  anchors.save((out / "anchors" / "tiny.h5").string());

  const json folder_config = {{"format_version", nn::kModelFolderVersion},
                              {"model", cfg.to_json()},
                              {"inference", infer::SamplerOptions{}.to_json()}};
  const fs::path stats_tmp = out / "model_folder" / "stats.tmp.json";
  data::NormStats::diffusion_planner().save(stats_tmp.string());
  std::ifstream stats_in(stats_tmp);
  const std::string stats((std::istreambuf_iterator<char>(stats_in)), std::istreambuf_iterator<char>());
  fs::remove(stats_tmp);
  std::ofstream((out / "model_folder" / "tiny.txt").string()) << folder_config.dump(2) << "\n#stats.json\n" << stats;
  std::cout << "wrote seeds under " << out.string() << "\n";
  return 0;
}
