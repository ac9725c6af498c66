// tddm-hybrid with the shipped model: every anchor becomes a proposal (times the widening copies),
// priors are the model's anchor probabilities, PDM's centre-line proposals join on request, the
// counters say who was chosen, and bad settings are one-line errors naming the key.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "data/scenario_types.h"
#include "infer/hybrid.h"
#include "sim/simulator.h"
#include "util/error.h"
#include "world/generate.h"

using namespace tddm;
namespace fs = std::filesystem;

namespace {

const std::string kModel = (fs::path(TDDM_SOURCE_DIR) / "models" / "tddm-world").string();

struct Scene {
  data::Scenario scenario;
  data::WorldSnapshot snapshot;
};

Scene check_scene() {
  const world::GeneratedScenario g = world::generate_scenario(13013, data::scenario_type_index("starting_right_turn"), "check");
  EXPECT_TRUE(g.ok);
  Scene s{g.scenario, {}};
  const int64_t frame = s.scenario.sim_start_frame;
  auto agents = sim::make_log_agents(s.scenario, frame);
  std::vector<data::EgoState> history(s.scenario.ego.begin() + std::max<int64_t>(0, frame - (data::kHistoryFrames - 1)),
                                      s.scenario.ego.begin() + frame + 1);
  s.snapshot = sim::make_snapshot(s.scenario, frame, history, *agents);
  return s;
}

}  // namespace

TEST(Hybrid, EveryAnchorIsAProposalWithItsProbability) {
  const Scene s = check_scene();
  infer::HybridPlanner hybrid(kModel, {"anchors=0", "lateral_offsets=[0.0]"});
  hybrid.reset(s.scenario);
  const auto pool = hybrid.proposals(s.snapshot);
  ASSERT_EQ(pool.size(), 20u);
  double sum = 0;
  for (const auto& p : pool) {
    ASSERT_EQ(p.plan.poses.size(), 80u);
    EXPECT_GE(p.prior, 0.0);
    sum += p.prior;
    // Each plan starts next to the ego (world frame).
  }
  // The most probable plan starts next to the ego (world frame; the ego drives at 10 m/s). Anchors far
  // from the scene can start far off: the scorer's tracker roll-out judges them.
  const auto top = std::max_element(pool.begin(), pool.end(), [](const auto& a, const auto& b) { return a.prior < b.prior; });
  EXPECT_GT(top->prior, 0.3);
  EXPECT_LT(std::hypot(top->plan.poses[0].x - s.snapshot.ego().x, top->plan.poses[0].y - s.snapshot.ego().y), 2.0);
  EXPECT_NEAR(sum, 1.0, 1e-9);
  // Widening: 2 offsets x 2 speeds per anchor, each copy with its anchor's prior.
  infer::HybridPlanner wide(kModel, {"anchors=0", "lateral_offsets=[0.0,1.0]", "speed_factors=[0.5,1.0]"});
  const auto widened = wide.proposals(s.snapshot);
  ASSERT_EQ(widened.size(), 80u);
  EXPECT_EQ(widened[0].prior, widened[3].prior);
  // Order per anchor: (offset 0, x0.5), (0, x1), (1 m, x0.5), (1 m, x1).
  EXPECT_EQ(widened[1].plan.poses[40].x, pool[0].plan.poses[40].x);
  const data::Pose &a = pool[0].plan.poses[40], &b = widened[3].plan.poses[40];
  EXPECT_NEAR(std::hypot(b.x - a.x, b.y - a.y), 1.0, 1e-9);
  // The defaults: the 5 most probable anchors, each at -1, 0 and +1 m; the most probable first.
  infer::HybridPlanner defaults(kModel);
  const auto five = defaults.proposals(s.snapshot);
  ASSERT_EQ(five.size(), 15u);
  EXPECT_EQ(five[0].prior, top->prior);
  for (size_t i = 3; i < five.size(); ++i) EXPECT_LE(five[i].prior, five[i - 3].prior);
}

TEST(Hybrid, PlansAndCountsWhoseProposalWasChosen) {
  const Scene s = check_scene();
  infer::HybridPlanner model_only(kModel);
  model_only.reset(s.scenario);
  const sim::Trajectory plan = model_only.plan(s.snapshot);
  sim::check_trajectory(plan, "tddm-hybrid");
  EXPECT_EQ(model_only.scorer().proposals().size(), 15u);
  auto c = model_only.counters();
  EXPECT_EQ(c["calls"], 1.0);
  EXPECT_EQ(c["model_chosen"] + c["braked"] + c["stopped"], 1.0);
  EXPECT_EQ(c["centreline_chosen"], 0.0);
  // uncomfortable_chosen counts the call exactly when the returned proposal failed its comfort check.
  const int chosen = model_only.scorer().chosen();
  const double failed = chosen >= 0 && model_only.scorer().proposals()[size_t(chosen)].metric.comfort == 0 ? 1.0 : 0.0;
  EXPECT_EQ(c["uncomfortable_chosen"], failed);

  infer::HybridPlanner with_pdm(kModel, {"centreline=true", "model_score_weight=2"});
  with_pdm.reset(s.scenario);
  with_pdm.plan(s.snapshot);
  EXPECT_EQ(with_pdm.scorer().proposals().size(), 30u);  // 15 centre-line + 15 model
  c = with_pdm.counters();
  EXPECT_EQ(c["model_chosen"] + c["centreline_chosen"] + c["braked"] + c["stopped"], 1.0);
  // IDM-timed copies: one per (widened) model plan and factor, after the model's own; without the
  // model's timing only the copies, every one on a model plan's path.
  infer::HybridPlanner timed(kModel, {"idm_speed_factors=[0.5,1.0]", "idm_target=\"limit\""});
  timed.reset(s.scenario);
  timed.plan(s.snapshot);
  ASSERT_EQ(timed.scorer().proposals().size(), 45u);
  EXPECT_EQ(timed.scorer().proposals()[14].timing, -1);
  EXPECT_EQ(timed.scorer().proposals()[15].timing, 0);
  EXPECT_EQ(timed.scorer().proposals()[44].timing, 1);
  EXPECT_EQ(timed.scorer().proposals()[44].source, 14);
  c = timed.counters();
  const int pick = timed.scorer().chosen();
  EXPECT_EQ(c["idm_timed_chosen"], pick >= 0 && timed.scorer().proposals()[size_t(pick)].timing >= 0 ? 1.0 : 0.0);
  infer::HybridPlanner paths_only(kModel, {"idm_speed_factors=[1.0]", "model_timing=false"});
  paths_only.reset(s.scenario);
  paths_only.plan(s.snapshot);
  ASSERT_EQ(paths_only.scorer().proposals().size(), 15u);
  for (const auto& p : paths_only.scorer().proposals()) EXPECT_EQ(p.timing, 0);
  EXPECT_EQ(paths_only.counters()["idm_timed_chosen"], paths_only.counters()["model_chosen"]);
  // Deterministic: the same call twice gives the same plan.
  infer::HybridPlanner again(kModel);
  again.reset(s.scenario);
  const sim::Trajectory plan2 = again.plan(s.snapshot);
  for (size_t k = 0; k < plan.poses.size(); ++k) ASSERT_EQ(plan.poses[k].x, plan2.poses[k].x);
}

// anchors = 1: the one proposal is plain TDDM's pruned, fused plan, and with no centre-line proposals
// beside it the hybrid returns it unchanged (unless it brakes).
TEST(Hybrid, WithOneProposalItReturnsIt) {
  const Scene s = check_scene();
  infer::HybridPlanner one(kModel, {"anchors=1", "lateral_offsets=[0.0]"});
  one.reset(s.scenario);
  const sim::Trajectory got = one.plan(s.snapshot);
  ASSERT_FALSE(one.scorer().braked());
  infer::TddmPlanner plain(kModel);
  plain.reset(s.scenario);
  const sim::Trajectory want = plain.plan(s.snapshot);
  ASSERT_EQ(got.poses.size(), want.poses.size());
  for (size_t k = 0; k < got.poses.size(); ++k) {
    ASSERT_EQ(got.poses[k].x, want.poses[k].x) << k;
    ASSERT_EQ(got.poses[k].y, want.poses[k].y) << k;
  }
  EXPECT_EQ(one.counters()["model_top_chosen"], 1.0);
}

TEST(Hybrid, BadSettingsNameTheKey) {
  auto message = [](const std::vector<std::string>& overrides) {
    try {
      infer::HybridPlanner p(kModel, overrides);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message({"centreline_x=true"}).find("centreline_x"), std::string::npos);
  EXPECT_NE(message({"speed_factors=[0.0]"}).find("speed_factors"), std::string::npos);
  EXPECT_NE(message({"inference.keep=3"}).find("anchors"), std::string::npos);
  EXPECT_NE(message({"anchors=-1"}).find("anchors"), std::string::npos);
  EXPECT_NE(message({"pdm.headway=\"x\""}).find("headway"), std::string::npos);
  EXPECT_NE(message({"idm_speed_factors=[1.0,-0.5]"}).find("idm_speed_factors"), std::string::npos);
  EXPECT_NE(message({"idm_target=\"lane\""}).find("idm_target"), std::string::npos);
  EXPECT_NE(message({"model_timing=false"}).find("idm_speed_factors"), std::string::npos);
  EXPECT_EQ(message({"inference.cfg_scale=1.5", "pdm.lateral_offsets=[0.0]"}), "");
  // The scorer's keys reach it.
  infer::HybridPlanner tuned(kModel, {"pdm.comfort_history=20", "anchors=3"});
  EXPECT_EQ(tuned.params().pdm.comfort_history, 20);
  EXPECT_EQ(tuned.params().anchors, 3);
}
