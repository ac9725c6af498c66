// Model structure: the paper's parameter counts, config errors, safetensors round trip and errors.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "nn/model.h"
#include "nn/safetensors.h"
#include "tests/error_of.h"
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

TEST(Model, SizesBeyondMemoryAreNamedErrorsNotBadAlloc) {
  // Issue 20: hidden=1e7 ended in "std::bad_alloc". Each width key has a documented bound...
  EXPECT_NE(test::error_of([] { ModelConfig::from_json({{"hidden", 10000000}}, "m.json"); })
                .find("key 'hidden' must lie in [1, 16384], got 10000000"),
            std::string::npos);
  EXPECT_NE(test::error_of([] { ModelConfig::from_json({{"decoder", {{"anchors", 10000000}}}}, "m.json"); })
                .find("decoder.anchors"),
            std::string::npos);
  // ... and a model inside every bound that still cannot fit is refused before its weights exist.
  const ModelConfig huge = ModelConfig::from_json({{"hidden", 16384}, {"heads", 16}, {"decoder", {{"depth", 256}}}}, "m.json");
  const std::string e = test::error_of([&] { TddmModel m(huge); });
  EXPECT_NE(e.find("parameters (hidden 16384, decoder.depth 256"), std::string::npos) << e;
  EXPECT_NE(e.find("GB of memory"), std::string::npos) << e;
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

namespace {

// A safetensors file's header, and a rewrite of it with the same data bytes (what a hostile or
// buggy exporter could produce).
struct SafetensorsFile {
  json header;
  std::string data;
  static SafetensorsFile read(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    uint64_t len = 0;
    for (int i = 7; i >= 0; --i) len = (len << 8) | uint8_t(bytes[size_t(i)]);
    return {json::parse(bytes.substr(8, len)), bytes.substr(8 + len)};
  }
  void write(const std::string& path) const {
    const std::string text = header.dump();
    std::string bytes(8, '\0');
    for (int i = 0; i < 8; ++i) bytes[size_t(i)] = char((uint64_t(text.size()) >> (8 * i)) & 0xff);
    std::ofstream(path, std::ios::binary) << bytes << text << data;
  }
};

std::string load_error(const std::string& path, ag::ParameterStore<float>& store) {
  return test::error_of([&] { load_safetensors(path, store); });
}

}  // namespace

TEST(Model, SafetensorsRefusesOverlapsGapsAndNonFiniteWeights) {
  ModelConfig cfg;
  cfg.hidden = 16, cfg.heads = 2, cfg.encoder.fusion_depth = 1, cfg.decoder.depth = 1;
  TddmModel a(cfg);
  a.initialize(7);
  const auto dir = std::filesystem::temp_directory_path() / ("tddm_test_safetensors_layout_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string good = (dir / "good.safetensors").string(), bad = (dir / "bad.safetensors").string();
  save_safetensors(good, a.params().store(), {});
  TddmModel b(cfg);
  ASSERT_EQ(load_error(good, b.params().store()), "");

  // Two tensors of one size pointed at the same bytes: each would load, one as the other.
  SafetensorsFile f = SafetensorsFile::read(good);
  std::string first, second;
  for (auto it = f.header.begin(); it != f.header.end() && second.empty(); ++it)
    for (auto jt = std::next(it); jt != f.header.end(); ++jt)
      if (it.key() != "__metadata__" && jt.key() != "__metadata__" && it.value()["shape"] == jt.value()["shape"]) {
        first = it.key(), second = jt.key();
        break;
      }
  ASSERT_FALSE(second.empty());
  SafetensorsFile overlap = f;
  overlap.header[second]["data_offsets"] = f.header[first]["data_offsets"];
  overlap.write(bad);
  EXPECT_NE(load_error(bad, b.params().store()).find("overlap in the data section"), std::string::npos);

  SafetensorsFile trailing = f;
  trailing.data += std::string(4, '\0');
  trailing.write(bad);
  EXPECT_NE(load_error(bad, b.params().store()).find("4 bytes at the end of the data section"), std::string::npos);

  SafetensorsFile reversed = f;
  reversed.header[first]["data_offsets"] = {f.header[first]["data_offsets"][1], f.header[first]["data_offsets"][0]};
  reversed.write(bad);
  EXPECT_NE(load_error(bad, b.params().store()).find("tensor '" + first + "' has data offsets"), std::string::npos);

  SafetensorsFile untyped = f;
  untyped.header[first].erase("dtype");
  untyped.write(bad);
  EXPECT_NE(load_error(bad, b.params().store()).find("tensor '" + first + "' needs dtype"), std::string::npos);

  // One NaN or Inf weight anywhere: refused, naming the tensor (a plan from it would be NaN).
  for (float v : {std::nanf(""), INFINITY}) {
    TddmModel c(cfg);
    c.initialize(7);
    const auto& e = c.params().store().entries().back();
    c.params().store().values()[size_t(e.offset + e.shape.numel() - 1)] = v;
    save_safetensors(bad, c.params().store(), {});
    const std::string err = load_error(bad, b.params().store());
    EXPECT_NE(err.find("tensor '" + e.name + "' holds"), std::string::npos) << err;
    EXPECT_NE(err.find("weights must be finite"), std::string::npos) << err;
  }
  std::filesystem::remove_all(dir);
}
