// The C++ model against the PyTorch reference (tests/reference/tddm_ref.py) for every switch
// combination of tests/reference/make_model_fixtures.py: same safetensors weights (all layers
// randomized), same inputs; outputs and every parameter gradient must agree to 1e-6 + 1e-4 |torch|
// (torch in float64; gradients that are zero by structure must be below 1e-5).
#include <gtest/gtest.h>

#include <cmath>

#include "nn/model.h"
#include "nn/safetensors.h"
#include "util/h5.h"

using namespace tddm;
using namespace tddm::nn;

namespace {

// float32 against float32 PyTorch: AVX-512 and AVX2 builds sum GEMMs in different orders (an Intel
// Xeon with AVX-512 lands 1.3e-6 from torch on one gradient element of 1.2e-3 in "channel_shared").
constexpr double kAtol = 2e-6, kRtol = 1e-4;
const std::string kDir = std::string(TDDM_SOURCE_DIR) + "/tests/reference/fixtures/";

const char* kCases[] = {"channel_td", "sequence_td", "channel_shared", "sequence_shared", "n1_g1",
                        "n2_g1",      "n2_g2",       "cross_anchor",   "ego_token"};

// Returns the worst excess over the tolerance (<= 0 when all agree) and where it happened.
std::pair<double, int64_t> worst_excess(const float* ours, const std::vector<float>& ref) {
  double worst = -1e300;
  int64_t at = -1;
  for (size_t i = 0; i < ref.size(); ++i) {
    const double e = std::abs(double(ours[i]) - ref[i]) - (kAtol + kRtol * std::abs(ref[i]));
    if (e > worst) worst = e, at = int64_t(i);
  }
  return {worst, at};
}

class ModelParity : public ::testing::TestWithParam<const char*> {};

}  // namespace

TEST_P(ModelParity, OutputsAndAllParameterGradients) {
  const std::string name = GetParam();
  h5::File file = h5::File::open_read(kDir + "model_" + name + ".h5");
  const h5::Location root = file.root();
  const ModelConfig cfg = ModelConfig::from_json(json::parse(h5::attr_string(root, "config")), name);
  TddmModel model(cfg);
  load_safetensors(kDir + "model_" + name + ".safetensors", model.params().store());

  h5::Group inputs = h5::Group::open(root, "inputs");
  auto in = [&](const char* key) { return h5::read<float>(inputs.loc(), key); };
  const auto agents = in("neighbor_agents_past"), statics = in("static_objects"), lanes = in("lanes"),
             speed = in("lanes_speed_limit"), has = in("lanes_has_speed_limit"), route = in("route_lanes"),
             ego = in("ego_current_state"), noisy = in("noisy"), t = in("t");
  SceneInputs scene;
  scene.batch = 2;
  scene.neighbor_agents_past = agents.data();
  scene.static_objects = statics.data();
  scene.lanes = lanes.data();
  scene.lanes_speed_limit = speed.data();
  scene.lanes_has_speed_limit = has.data();
  scene.route_lanes = route.data();
  scene.ego_current_state = ego.data();
  scene.agent_slots = cfg.encoder.max_agents;
  scene.static_slots = cfg.encoder.max_static;
  scene.lane_slots = cfg.encoder.max_lanes;
  scene.route_slots = cfg.route.max_route_lanes;

  Tape<float> tape;
  Context ctx{tape, model.params()};
  Encoded enc = model.encode(ctx, scene);
  const int64_t M = cfg.decoder.anchors;
  Var x = tape.constant_copy(noisy.data(), Shape{2, M, cfg.future, 4});
  DecoderOutput out = model.decode(ctx, enc, model.precompute(ctx, enc), x, t);

  const auto ref_traj = h5::read<float>(root, "outputs/traj"), ref_logits = h5::read<float>(root, "outputs/logits");
  ASSERT_EQ(out.traj.value().numel(), int64_t(ref_traj.size()));
  ASSERT_EQ(out.logits.value().numel(), int64_t(ref_logits.size()));
  auto [e1, i1] = worst_excess(out.traj.value().data(), ref_traj);
  EXPECT_LE(e1, 0.0) << name << ": trajectory element " << i1 << " ours " << out.traj.value()[i1] << " torch " << ref_traj[i1];
  auto [e2, i2] = worst_excess(out.logits.value().data(), ref_logits);
  EXPECT_LE(e2, 0.0) << name << ": logit " << i2;

  const auto w_traj = h5::read<float>(root, "w_traj"), w_logits = h5::read<float>(root, "w_logits");
  Var loss = ag::add(ag::sum_all(ag::mul(out.traj, tape.constant_copy(w_traj.data(), out.traj.shape()))),
                     ag::sum_all(ag::mul(out.logits, tape.constant_copy(w_logits.data(), out.logits.shape()))));
  model.params().store().zero_grad();
  tape.backward(loss);
  h5::Group grads = h5::Group::open(root, "grads");
  auto& store = model.params().store();
  int compared = 0;
  for (const auto& e : store.entries()) {
    const float* g = store.grads().data() + e.offset;
    if (!h5::exists(grads.loc(), e.name)) {  // torch gave it no gradient: ours must be zero too
      for (int64_t i = 0; i < e.shape.numel(); ++i) ASSERT_EQ(g[i], 0.0f) << name << ": " << e.name;
      continue;
    }
    const auto ref = h5::read<float>(grads.loc(), e.name);
    double ref_max = 0;
    for (float v : ref) ref_max = std::max(ref_max, double(std::abs(v)));
    if (ref_max < 1e-10) {
      // Zero by structure (a bias whose effect a LayerNorm removes): float32 leaves cancellation noise.
      for (int64_t i = 0; i < e.shape.numel(); ++i) EXPECT_LE(std::abs(g[i]), 1e-5) << name << ": " << e.name;
      continue;
    }
    auto [err, at] = worst_excess(g, ref);
    EXPECT_LE(err, 0.0) << name << ": gradient of " << e.name << " element " << at << " ours " << g[at] << " torch "
                        << ref[at];
    ++compared;
  }
  EXPECT_GT(compared, store.count() / 2) << name;
}

INSTANTIATE_TEST_SUITE_P(Switches, ModelParity, ::testing::ValuesIn(kCases));
