// Training configs (errors name the key), the ablation presets (each changes exactly what it says, as
// the model and its inputs see it) and the objective's pieces (labels, timesteps, noise, targets).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "data/batch.h"
#include "train/config.h"
#include "train/objective.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::train;

namespace {

const std::string kRoot = TDDM_SOURCE_DIR;

json minimal() { return {{"data", {{"train", {"x.h5"}}}}, {"steps", 10}}; }

void expect_error(const json& j, const std::string& needle) {
  try {
    train_config_from_json(j, "run.json");
    FAIL() << "expected an error mentioning " << needle;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// A batch of B samples whose normalized future is anchor `which[i]` plus a small offset.
data::SceneBatch batch_near(const std::vector<float>& anchors, const std::vector<int>& which) {
  data::SceneBatch b = data::empty_batch(int(which.size()));
  for (size_t i = 0; i < which.size(); ++i)
    for (int k = 0; k < 80 * 4; ++k) b.ego_future_traj[i * 320 + k] = anchors[size_t(which[i]) * 320 + k] + 0.01f;
  return b;
}

std::vector<float> ramp_anchors(int M) {
  std::vector<float> a;
  for (int m = 0; m < M; ++m)
    for (int p = 0; p < 80; ++p) a.insert(a.end(), {0.05f * p * (m + 1), 0.02f * p * (m - 1), 1.0f, 0.0f});
  return a;
}

// An objective over ramp anchors, with one sample in anchor 2's neighbourhood and its noised inputs.
struct OneSample {
  explicit OneSample(const TrainConfig& c)
      : M(c.model.decoder.anchors),
        N(c.model.decoder.segments),
        S(80 / N + 1),
        obj(c, ramp_anchors(M), {-0.5f, 0, 1, 0}),
        batch(batch_near(ramp_anchors(M), {2})) {
    Rng rng(1);
    in = obj.noise(batch, rng);
  }
  int M, N, S;
  Objective obj;
  data::SceneBatch batch;
  NoisedInputs in;
};

// The sample's loss for decoder outputs traj [1, M, N S, 4] and logits [1, M]; the total is read
// while its tape lives (the returned terms' Var is cleared: its tape is gone).
std::pair<LossTerms, double> loss_of_outputs(const OneSample& s, const std::vector<float>& traj,
                                             const std::vector<float>& logits) {
  ag::Tape<float> tape;
  nn::Registry reg;
  reg.finalize();
  nn::Context ctx{tape, reg};
  nn::DecoderOutput out{tape.constant_copy(traj.data(), ag::Shape{1, s.M, s.N * s.S, 4}),
                        tape.constant_copy(logits.data(), ag::Shape{1, s.M})};
  LossTerms t = s.obj.loss(ctx, out, s.batch, s.in);
  const double total = t.total.value()[0];
  t.total = {};
  return {t, total};
}

// The loss of a prediction equal to the ground truth of one sample (anchor 2's neighbourhood) on its
// labelled anchor, except value `channel` of output point `point` (in [N, L + 1] order), off by d.
LossTerms loss_with_one_value_off(const TrainConfig& c, int point, int channel, double d) {
  const OneSample s(c);
  std::vector<float> traj(size_t(s.M) * s.N * s.S * 4, 0.0f);
  const std::vector<float> target = s.obj.segment_targets(s.batch);
  const size_t labelled = size_t(s.in.label[0]) * s.N * s.S * 4;
  std::copy(target.begin(), target.end(), traj.begin() + labelled);
  traj[labelled + size_t(point) * 4 + size_t(channel)] += float(d);
  return loss_of_outputs(s, traj, std::vector<float>(size_t(s.M), 0.0f)).first;
}

}  // namespace

TEST(TrainConfig, ErrorsNameTheKey) {
  json j = minimal();
  j["optimizer"] = {{"lr", 1e-3}, {"wieght_decay", 0.1}};
  expect_error(j, "optimizer.wieght_decay");
  j = minimal();
  j["batch_size"] = "64";
  expect_error(j, "batch_size");
  j = minimal();
  j["model"] = {{"decoder", {{"segments", 3}}}};
  expect_error(j, "decoder.segments");
  j = minimal();
  j["model"] = {{"decoder", {{"segments", 4}, {"groups", 3}}}};
  expect_error(j, "decoder.groups");
  j = minimal();
  j["switches"] = {{"tokenization", 4}};  // the old spelling names its replacements
  expect_error(j, "model.decoder.segments");
  j = minimal();
  j["inference"] = {{"steps", 0}};
  expect_error(j, "key 'inference.steps' must be >= 1, got 0");
  j = minimal();
  j["inference"] = {{"cfg_sacle", 1.5}};
  expect_error(j, "inference.cfg_sacle");
  j = minimal();
  j["inference"] = {{"final", "last"}};
  expect_error(j, "inference.final");
  j = minimal();
  j["optimizer"] = {{"schedule", "linear"}};
  expect_error(j, "key 'optimizer.schedule' must be one of \"constant\", \"cosine\", got \"linear\"");
  j = minimal();
  j["data"] = json::object();
  expect_error(j, "data.generate.scenarios");
  j = minimal();
  j["diffusion"] = {{"t_max", 1.5}};
  expect_error(j, "diffusion.t_max");
  j = minimal();
  j["model"] = {{"decoder", {{"layout", "zigzag"}}}};
  expect_error(j, "decoder.layout");
  j = minimal();
  j["data"]["state_dropout"] = 1.5;
  expect_error(j, "data.state_dropout");
  j = minimal();
  j["model"] = {{"encoder", {{"ego_route_pose", true}}}};  // an input of the ego-state token
  expect_error(j, "key 'encoder.ego_route_pose' needs 'encoder.ego_state_token'");
  EXPECT_THROW(load_train_config("/nonexistent/run.json", {}), Error);
}

TEST(TrainConfig, OverridesReachIntoTheModelFile) {
  const TrainConfig c = load_train_config(kRoot + "/configs/train/small.json", {"model.hidden=64", "optimizer.lr=0.002"});
  EXPECT_EQ(c.model.hidden, 64);
  EXPECT_DOUBLE_EQ(c.optim.lr, 0.002);
  EXPECT_EQ(c.resolved["model"]["hidden"], 64);  // the saved config holds the model inline
}

// {"model": {"include": FILE, ...}} is that model file with the object's keys laid over it.
TEST(TrainConfig, ModelIncludeLaysKeysOverTheFile) {
  json j = minimal();
  j["model"] = {{"include", kRoot + "/configs/model/small.json"}, {"encoder", {{"ego_state_token", true}}}};
  const TrainConfig c = train_config_from_json(j, "run.json");
  EXPECT_EQ(c.model.hidden, 96);                     // from configs/model/small.json
  EXPECT_TRUE(c.model.encoder.ego_state_token);      // laid over it by the training config
  EXPECT_EQ(c.model.encoder.max_lanes, 48);          // the file's other encoder keys stay
  j["model"] = {{"include", 3}};
  expect_error(j, "model.include");
}

// Every sampler key is stored with a run (not only the three the old config knew), once.
TEST(TrainConfig, RunStoresEverySamplerKey) {
  json j = minimal();
  j["inference"] = {{"cfg_scale", 1.75}, {"far_term", "anchor"}, {"keep", 3}};
  j["diffusion"] = {{"t_max", 0.9}};
  const TrainConfig c = train_config_from_json(j, "run.json");
  EXPECT_DOUBLE_EQ(c.inference.cfg_scale, 1.75);
  EXPECT_EQ(c.inference.far_term, "anchor");
  EXPECT_EQ(c.inference.keep, 3);
  EXPECT_DOUBLE_EQ(c.inference.t_max, 0.9);  // left null: the objective's
  EXPECT_EQ(c.resolved["inference"], c.inference.to_json());
  EXPECT_EQ(c.resolved["inference"].size(), nn::SamplerOptions{}.to_json().size());
  // The resolved config reads back to the same run.
  EXPECT_EQ(train_config_from_json(c.resolved, "config.json").resolved, c.resolved);
}

// The model file decides the decoder: nothing overwrites it (the old switches did, silently).
TEST(TrainConfig, ModelFileDecidesTheDecoder) {
  json j = minimal();
  j["model"] = {{"decoder", {{"segments", 8}, {"groups", 2}}}};
  EXPECT_EQ(train_config_from_json(j, "run.json").model.decoder.segments, 8);
  j["model"] = {{"decoder", {{"segments", 1}}}};  // untokenized: one group, whatever groups says
  const TrainConfig one = train_config_from_json(j, "run.json");
  EXPECT_EQ(one.model.decoder.groups, 1);
  EXPECT_EQ(one.resolved["model"]["decoder"]["groups"], 1);
}

// Table 2's rows: each preset sets exactly its keys, and the model and the timesteps follow them.
TEST(Ablation, PresetsChangeExactlyTheirSwitches) {
  struct Row {
    int tokenization;
    bool td, independent, asymmetric;
  };
  const Row rows[] = {{1, false, false, false}, {4, false, false, false}, {4, true, false, false},
                      {4, false, true, false},  {4, true, true, false},   {4, true, true, true}};
  // The small config's presets, and the shared-encoder protocol's (experiments/results/ablations.md).
  for (const auto& [dir, base_file] : {std::pair<std::string, std::string>{"ablation", "train/small.json"},
                                       {"ablation/shared", "train/sweep_decoder.json"}}) {
    const TrainConfig base = load_train_config(kRoot + "/configs/" + base_file, {});
    for (int id = 1; id <= 6; ++id) {
      const Row& r = rows[id - 1];
      const TrainConfig c = load_train_config(kRoot + "/configs/" + dir + "/id" + std::to_string(id) + ".json", {});
      SCOPED_TRACE(dir + "/id" + std::to_string(id));
      EXPECT_EQ(c.model.decoder.segments, r.tokenization);
      EXPECT_EQ(c.model.decoder.groups, r.tokenization == 1 ? 1 : 2);
      EXPECT_EQ(c.model.decoder.td_adaln, r.td);
      EXPECT_EQ(c.objective.independent_noise, r.independent);
      EXPECT_EQ(c.inference.asymmetric_cfg, r.asymmetric);
      EXPECT_EQ(c.resolved["inference"]["asymmetric_cfg"], r.asymmetric);  // stored with the run
      // Everything else is the base config's.
      json a = c.resolved, b = base.resolved;
      for (json* x : {&a, &b}) {
        x->erase("out"), (*x)["diffusion"].erase("independent_noise"), (*x)["inference"].erase("asymmetric_cfg");
        (*x)["model"]["decoder"].erase("segments"), (*x)["model"]["decoder"].erase("groups"), (*x)["model"]["decoder"].erase("td_adaln");
      }
      EXPECT_EQ(a.dump(), b.dump());
      // The model's inputs: per-group timesteps are equal exactly when independent noise is off.
      const int M = c.model.decoder.anchors, G = c.model.decoder.groups;
      const auto anchors = ramp_anchors(M);
      Objective obj(c, anchors, {-0.5f, 0, 1, 0});
      Rng rng(1);
      const NoisedInputs in = obj.noise(batch_near(anchors, {0, 1, 2, 3}), rng);
      bool all_equal = true;
      for (int i = 0; i < 4 * M; ++i)
        for (int g = 1; g < G; ++g) all_equal = all_equal && in.t[i * G + g] == in.t[i * G];
      if (G > 1) EXPECT_EQ(all_equal, !r.independent);
    }
  }
}

TEST(Objective, LabelsTimestepsNoiseAndTargets) {
  TrainConfig c = train_config_from_json(minimal(), "run.json");
  const int M = c.model.decoder.anchors, G = c.model.decoder.groups, N = c.model.decoder.segments, L = 80 / N;
  const auto anchors = ramp_anchors(M);
  Objective obj(c, anchors, {-0.5f, 0, 1, 0});
  const data::SceneBatch b = batch_near(anchors, {3, 0, 7});
  EXPECT_EQ(obj.labels(b), (std::vector<int64_t>{3, 0, 7}));
  Rng rng(2), replay(2);
  const NoisedInputs in = obj.noise(b, rng);
  // Timesteps: in [t_min, t_max), the same for all anchors of a sample, per group.
  for (int i = 0; i < 3; ++i)
    for (int m = 0; m < M; ++m)
      for (int g = 0; g < G; ++g) {
        const float t = in.t[(i * M + m) * G + g];
        EXPECT_GE(t, 1e-3f);
        EXPECT_LT(t, 1.0f);
        EXPECT_EQ(t, in.t[(i * M) * G + g]);
      }
  // x_t = alpha anchor + sigma eps, with eps drawn after the timesteps from the same stream.
  nn::VpSchedule sched;
  for (int i = 0; i < 3 * G; ++i) replay.uniform();
  const int p = 70, g = (p / L) / (N / G);
  const double t = in.t[(0 * M + 0) * G + g];
  for (int k = 0; k < 0 * 320 + p * 4; ++k) replay.normal();  // skip to anchor 0, point p of sample 0
  const double expect = sched.alpha(t) * anchors[p * 4] + sched.sigma(t) * replay.normal();
  EXPECT_NEAR(in.noisy[p * 4], expect, 1e-5);
  // Segment targets: each segment's first point repeats the previous segment's last (the current pose first).
  const auto tg = obj.segment_targets(b);
  const int S = L + 1;
  EXPECT_FLOAT_EQ(tg[0], -0.5f);
  for (int n = 1; n < N; ++n)
    for (int k = 0; k < 4; ++k) EXPECT_EQ(tg[(n * S) * 4 + k], tg[((n - 1) * S + L) * 4 + k]);
  EXPECT_EQ(tg[(0 * S + 1) * 4], b.ego_future_traj[0]);
}

// The continuity term weighs a boundary value like one supervised value (gamma = 1): a prediction
// equal to the targets except the last point of group 0, off by d in x, costs d / (N (L + 1) 4) in
// the L1 term and the same in the continuity term. (Normalized per boundary, it weighed 84 times
// more and the two outputs at each boundary collapsed onto one input-independent value.)
TEST(Objective, ContinuityWeighsABoundaryValueLikeOneSupervisedValue) {
  const TrainConfig c = train_config_from_json(minimal(), "run.json");
  const int N = c.model.decoder.segments, G = c.model.decoder.groups, L = 80 / N, S = L + 1;
  ASSERT_EQ(G, 2);
  const double d = 0.3;
  const LossTerms t = loss_with_one_value_off(c, (N / G - 1) * S + L, 0, d);  // the last point of group 0, x
  EXPECT_NEAR(t.l1, d / (N * S * 4), 1e-7);
  EXPECT_NEAR(t.continuity, t.l1, 1e-7);
}

// loss.channel_weights: a prediction off by d in y only costs w_y d / (N (L + 1) 4), the other
// channels keep their unweighted cost, and all ones is the plain mean.
TEST(Objective, ChannelWeightsScaleOneChannelOnly) {
  json j = minimal();
  const auto loss_of = [&](std::array<double, 4> w, int channel, double d) {
    j["loss"]["channel_weights"] = std::vector<double>(w.begin(), w.end());
    const TrainConfig c = train_config_from_json(j, "run.json");
    const int N = c.model.decoder.segments, S = 80 / N + 1;
    return std::pair<double, double>(loss_with_one_value_off(c, 5, channel, d).l1, double(N * S * 4));  // point 5 of segment 0
  };
  const double d = 0.25;
  const auto [plain, count] = loss_of({1, 1, 1, 1}, 1, d);
  EXPECT_NEAR(plain, d / count, 1e-7);
  EXPECT_NEAR(loss_of({1, 4, 1, 1}, 1, d).first, 4 * d / count, 1e-7);
  EXPECT_NEAR(loss_of({1, 4, 1, 1}, 0, d).first, d / count, 1e-7);
  EXPECT_NEAR(loss_of({1, 4, 1, 1}, 2, d).first, d / count, 1e-7);
  // Bad values name the key.
  for (json bad : {json{1, 2, 3}, json{1, -1, 1, 1}, json{0, 0, 0, 0}}) {
    j["loss"]["channel_weights"] = bad;
    try {
      train_config_from_json(j, "run.json");
      ADD_FAILURE() << "accepted " << bad.dump();
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find("loss.channel_weights"), std::string::npos) << e.what();
    }
  }
}

TEST(TrainConfig, EveryCommittedRecipeLoads) {
  // A renamed or removed key must not leave a committed recipe that no longer parses.
  int loaded = 0;
  for (const auto& e : std::filesystem::directory_iterator(kRoot + "/configs/train")) {
    if (e.path().extension() != ".json") continue;
    EXPECT_NO_THROW(load_train_config(e.path().string(), {})) << e.path();
    ++loaded;
  }
  EXPECT_GE(loaded, 10);
  // The 120-minute recipe (issue 13) trains from scratch with a fixed step count.
  const TrainConfig world = load_train_config(kRoot + "/configs/train/world.json", {});
  EXPECT_TRUE(world.init.empty());
  EXPECT_EQ(world.steps, 12000);
}

// loss.kept_slot: a sample whose top-scored slot is not its labelled anchor also pays the L1 of that
// slot's plan against the expert (over the batch's value count); a correctly ranked sample, or the
// key at 0, adds nothing.
TEST(Objective, KeptSlotTermTrainsTheTopScoredSlotWhenItIsNotTheLabelledOne) {
  json j = minimal();
  struct Terms {
    double l1, kept_slot, others, total, expected;
  };
  const auto loss_of = [&](double weight, bool top_is_label) {
    j["loss"]["kept_slot"] = weight;
    const OneSample s(train_config_from_json(j, "run.json"));
    // Every slot's plan is 0.5 off the expert in x; the labelled slot's is exact.
    const std::vector<float> target = s.obj.segment_targets(s.batch);
    std::vector<float> traj;
    for (int m = 0; m < s.M; ++m)
      for (size_t v = 0; v < target.size(); ++v) traj.push_back(target[v] + (m == s.in.label[0] || v % 4 ? 0.0f : 0.5f));
    const int top = top_is_label ? int(s.in.label[0]) : int((s.in.label[0] + 1) % s.M);
    std::vector<float> logits(size_t(s.M), 0.0f);
    logits[size_t(top)] = 3.0f;
    const auto [t, total] = loss_of_outputs(s, traj, logits);
    return Terms{t.l1, t.kept_slot, t.continuity + t.bce, total, 0.5 * s.N * s.S / double(s.N * s.S * 4)};
  };
  const Terms wrong = loss_of(2.0, false);  // expected: x off by 0.5 at every point, over all values
  EXPECT_NEAR(wrong.l1, 0.0, 1e-7);
  EXPECT_NEAR(wrong.kept_slot, wrong.expected, 1e-6);
  EXPECT_NEAR(wrong.total, wrong.others + 2.0 * wrong.expected, 1e-5);
  EXPECT_EQ(loss_of(2.0, true).kept_slot, 0.0);
  EXPECT_EQ(loss_of(0.0, false).kept_slot, 0.0);
  j["loss"]["kept_slot"] = -1;
  expect_error(j, "loss.kept_slot");
}
