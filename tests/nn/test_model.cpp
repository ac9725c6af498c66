// Model structure: the paper's parameter counts, config errors, safetensors round trip and errors.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "nn/model.h"
#include "nn/safetensors.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::nn;

TEST(Model, PaperParameterCountsExact) {
  const ModelConfig cfg = load_model_config(std::string(TDDM_SOURCE_DIR) + "/configs/model/paper.json");
  TddmModel model(cfg);
  const auto n = model.counts();
  EXPECT_EQ(n.agents, 211520);
  EXPECT_EQ(n.statics, 39168);
  EXPECT_EQ(n.lanes, 211840);
  EXPECT_EQ(n.fusion, 1334976);
  EXPECT_EQ(n.position_embedding, 1536);
  EXPECT_EQ(n.route_encoder, 81920);
  EXPECT_EQ(n.ego_state_token, 0);
  EXPECT_EQ(n.encoder, 211520 + 39168 + 211840 + 1334976 + 1536);
}

TEST(Model, ConfigErrorsNameTheKey) {
  auto expect_error = [](const json& j, const std::string& needle) {
    try {
      ModelConfig::from_json(j, "model.json");
      FAIL() << "expected an error mentioning " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error({{"decoder", {{"segments", 3}}}}, "decoder.segments");   // 3 does not divide 80
  expect_error({{"decoder", {{"segments", 4}, {"groups", 3}}}}, "decoder.groups");
  expect_error({{"decoder", {{"layuot", "channel"}}}}, "decoder.layout");  // misspelt: suggestion names it
  expect_error({{"decoder", {{"layout", "diagonal"}}}}, "decoder.layout");
  expect_error({{"heads", 5}}, "heads");
  expect_error({{"encoder", {{"max_agents", 40}}}}, "key 'encoder.max_agents' must lie in [1, 32], got 40");  // the scene tensors' cap
}

TEST(Model, SafetensorsRoundTripAndMismatchNamed) {
  ModelConfig cfg;
  cfg.hidden = 16, cfg.heads = 2, cfg.encoder.fusion_depth = 1, cfg.decoder.depth = 1;
  TddmModel a(cfg);
  a.initialize(7);
  const auto dir = std::filesystem::temp_directory_path() / "tddm_test_safetensors";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "m.safetensors").string();
  save_safetensors(path, a.params().store(), {{"config", cfg.to_json().dump()}});
  TddmModel b(cfg);
  json meta = load_safetensors(path, b.params().store());
  EXPECT_EQ(a.params().store().values(), b.params().store().values());
  EXPECT_EQ(ModelConfig::from_json(json::parse(meta["config"].get<std::string>()), "meta").hidden, 16);

  ModelConfig other = cfg;
  other.decoder.mlp_ratio = 2;
  TddmModel c(other);
  try {
    load_safetensors(path, c.params().store());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("decoder.blocks.0.mlp.fc1.weight"), std::string::npos) << e.what();
  }
  // A truncated file is an error naming it.
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 100);
  EXPECT_THROW(load_safetensors(path, b.params().store()), Error);
}
