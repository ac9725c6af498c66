// The dense encoder path (nn/encoder_dense.cpp, what the ONNX export traces) against the compact path
// the engine runs: the same tokens, key mask and route for scenes with gaps between present slots,
// partial histories, missing speed limits, a scene without route and one without agents.
#include <gtest/gtest.h>

#include <cmath>

#include "nn/model.h"
#include "nn/scene_buffers.h"

using namespace tddm;
using namespace tddm::nn;

namespace {

// Four scenes: 0 as drawn; 1 with agent slot 2 emptied (a gap), agent 0's first 10 frames absent and a
// lane whose middle point has no heading; 2 without route lanes; 3 without agents or statics.
SceneBuffers varied_scene() {
  SceneBuffers s = random_scene(4, 20, 3, 40, 11);  // more agents and lanes than tiny reads
  auto zero = [](std::vector<float>& v, size_t from, size_t n) { std::fill(v.begin() + from, v.begin() + from + n, 0.0f); };
  const size_t agent = 21 * 11, lane = 20 * 12;
  zero(s.agents, (32 + 2) * agent, agent);
  zero(s.agents, 32 * agent, 10 * 11);
  float* mid = &s.lanes[((70 + 4) * 20 + 10) * 12];
  mid[2] = mid[3] = 0.0f;
  zero(s.route, 2 * 25 * lane, 25 * lane);
  zero(s.agents, 3 * 32 * agent, 32 * agent);
  zero(s.statics, 3 * 5 * 10, 5 * 10);
  return s;
}

void expect_same_encoding(const std::string& config_file, bool ego_token) {
  ModelConfig cfg = load_model_config(std::string(TDDM_SOURCE_DIR) + "/configs/model/" + config_file);
  cfg.encoder.ego_state_token = ego_token;
  TddmModel model(cfg);
  model.initialize(5);
  const SceneBuffers scene = varied_scene();
  ag::Tape<float> tape;
  ag::NoGradGuard<float> guard(tape);
  Context ctx{tape, model.params()};
  const Encoded compact = model.encode(ctx, scene.view());
  const Encoded dense = model.encode_dense(ctx, scene_vars(tape, scene.view()));
  ASSERT_EQ(compact.tokens.shape(), dense.tokens.shape());
  ASSERT_EQ(compact.key_mask.shape(), dense.key_mask.shape());
  for (int64_t i = 0; i < compact.key_mask.numel(); ++i) ASSERT_EQ(compact.key_mask[i], dense.key_mask[i]) << "key mask " << i;
  double worst = 0;
  for (int64_t i = 0; i < compact.tokens.value().numel(); ++i)
    worst = std::max(worst, double(std::abs(compact.tokens.value()[i] - dense.tokens.value()[i])));
  EXPECT_LT(worst, 2e-5) << config_file << ": tokens differ by " << worst;
  worst = 0;
  for (int64_t i = 0; i < compact.route.value().numel(); ++i)
    worst = std::max(worst, double(std::abs(compact.route.value()[i] - dense.route.value()[i])));
  EXPECT_LT(worst, 2e-5) << config_file << ": route differs by " << worst;
  const int64_t D = cfg.hidden;
  for (int64_t j = 0; j < D; ++j) EXPECT_EQ(dense.route.value()[2 * D + j], 0.0f) << "scene 2 has no route";
}

}  // namespace

TEST(EncoderDense, SameEncodingAsTheCompactPathSmall) { expect_same_encoding("small.json", false); }
TEST(EncoderDense, SameEncodingAsTheCompactPathWithTheEgoToken) { expect_same_encoding("small.json", true); }
TEST(EncoderDense, SameEncodingAsTheCompactPathPaper) { expect_same_encoding("paper.json", false); }
// tiny reads 16 of the 32 agent slots and 32 of the 70 lanes: the dense path slices the inputs.
TEST(EncoderDense, SameEncodingAsTheCompactPathWhenTheModelReadsFewerSlots) { expect_same_encoding("tiny.json", false); }
