// PDM-Closed on hand-built situations: proposals, the offset paths, red lights, the emergency brake.
#include <gtest/gtest.h>

#include <omp.h>

#include <cmath>

#include "sim/baselines.h"
#include "sim/metrics.h"
#include "sim/pdm_closed.h"
#include "sim/registry.h"
#include "sim/simulator.h"
#include "tests/sim/hand_maps.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::sim;
using namespace tddm::testing;
using data::AgentType;

namespace {

data::WorldSnapshot snapshot_at_start(const data::Scenario& s) {
  auto agents = make_log_agents(s, s.sim_start_frame);
  std::vector<data::EgoState> history(s.ego.begin(), s.ego.begin() + s.sim_start_frame + 1);
  return make_snapshot(s, s.sim_start_frame, history, *agents);
}

}  // namespace

TEST(PdmClosed, FifteenProposalsOverFourSecondsReturningEight) {
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {}, {1});
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const Trajectory plan = pdm.plan(snapshot_at_start(s));
  ASSERT_EQ(pdm.proposals().size(), 15u);
  for (const auto& p : pdm.proposals()) {
    EXPECT_EQ(p.same_as, -1);  // every speed factor drives differently on an empty road
    EXPECT_EQ(p.simulated.size(), 41u);
    EXPECT_EQ(p.plan.poses.size(), 81u);
    EXPECT_EQ(p.plan.t.front(), 0.0);
  }
  // The offset paths start 1 m to either side of the centreline the ego drives on.
  EXPECT_NEAR(pdm.proposals()[5].plan.poses[0].y, -1.75 - 1.0, 1e-9);
  EXPECT_NEAR(pdm.proposals()[10].plan.poses[0].y, -1.75 + 1.0, 1e-9);
  // Empty road: the centreline at the full limit has the most progress and wins.
  EXPECT_NEAR(plan.poses[0].y, -1.75, 1e-9);
  EXPECT_NEAR(plan.t.back(), 8.0, 1e-9);
  double best = 0;
  for (const auto& p : pdm.proposals()) best = std::max(best, p.score);
  EXPECT_DOUBLE_EQ(pdm.proposals()[4].score, best);
  EXPECT_FALSE(pdm.braked());
}

// Proposals whose plans are bit for bit an earlier one's (here: standing just behind a stopped car,
// every speed factor stays put) are simulated and scored once and carry their twin's terms.
TEST(PdmClosed, IdenticalPlansShareOneRollOutAndScore) {
  auto parked = constant_track(1, AgentType::Vehicle, 16.5, -1.75, 0, 0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 0), {parked}, {1});
  PdmClosedPlanner pdm;
  pdm.reset(s);
  pdm.plan(snapshot_at_start(s));
  const auto& all = pdm.proposals();
  ASSERT_EQ(all.size(), 15u);
  int twins = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    const PdmProposal& p = all[i];
    if (p.same_as < 0) continue;
    ++twins;
    ASSERT_LT(p.same_as, int(i));
    const PdmProposal& twin = all[size_t(p.same_as)];
    EXPECT_EQ(twin.same_as, -1);
    EXPECT_EQ(p.path, twin.path);  // the offsets differ in their first pose
    EXPECT_EQ(p.plan.t, twin.plan.t);
    for (size_t k = 0; k < p.plan.poses.size(); ++k) EXPECT_EQ(p.plan.poses[k].x, twin.plan.poses[k].x);
    ASSERT_EQ(p.simulated.size(), twin.simulated.size());
    EXPECT_EQ(p.simulated.back().x, twin.simulated.back().x);
    EXPECT_EQ(p.score, twin.score);
    EXPECT_EQ(p.metric.multiplier(), twin.metric.multiplier());
    EXPECT_EQ(p.raw_progress, twin.raw_progress);
  }
  EXPECT_EQ(twins, 12);  // 3 paths x 5 speed factors: one roll-out per path
}

TEST(PdmClosed, StopsBehindAStoppedCarWithoutCollision) {
  auto parked = constant_track(1, AgentType::Vehicle, 100, -1.75, 0, 0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  PdmClosedPlanner pdm;
  auto run = simulate(s, pdm);
  auto m = evaluate_metrics(run.log);
  EXPECT_TRUE(m.collisions.empty());
  EXPECT_LT(run.log.ego.back().vx, 0.5);
  EXPECT_LT(run.log.ego.back().x + 4.049, 100 - 2.25);
}

TEST(PdmClosed, SwervesWithinItsLanePastAProtrudingCar) {
  // A car parked on the right edge sticks 0.8 m into the eastbound lane (its left side at y = -2.7).
  // On the centreline the ego's right side (y = -2.90) would hit it; the +1 m path (right side at
  // -1.90) passes. IDM stops behind it; PDM-Closed drives on without a collision.
  auto parked = constant_track(1, AgentType::Vehicle, 120, -3.5 + 0.8 - 1.0, 0, 0, 4.5, 2.0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  PdmClosedPlanner pdm;
  auto pdm_run = simulate(s, pdm);
  auto pdm_m = evaluate_metrics(pdm_run.log);
  IdmPlanner idm;
  auto idm_m = evaluate_metrics(simulate(s, idm).log);
  EXPECT_TRUE(pdm_m.collisions.empty());
  EXPECT_GT(pdm_run.log.ego.back().x, 150.0);  // well past the car at x = 120
  EXPECT_GT(pdm_m.score, idm_m.score);
  EXPECT_LT(idm_m.progress_ratio, 0.8);
}

// The proposals are simulated and scored in parallel blocks, each with its own map memo: a whole
// closed-loop run past the protruding car gives the same bits on one thread and on two.
TEST(PdmClosed, TheSameRunOnOneThreadAndOnTwo) {
  auto parked = constant_track(1, AgentType::Vehicle, 120, -3.5 + 0.8 - 1.0, 0, 0, 4.5, 2.0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  const int threads_before = omp_get_max_threads();
  auto run_on = [&](int threads) {
    omp_set_num_threads(threads);
    PdmClosedPlanner pdm;
    return simulate(s, pdm).log.ego;
  };
  const auto one = run_on(1), two = run_on(2);
  omp_set_num_threads(threads_before);
  ASSERT_EQ(one.size(), two.size());
  for (size_t k = 0; k < one.size(); ++k) {
    ASSERT_EQ(one[k].x, two[k].x) << "step " << k;
    ASSERT_EQ(one[k].y, two[k].y) << "step " << k;
    ASSERT_EQ(one[k].heading, two[k].heading) << "step " << k;
    ASSERT_EQ(one[k].vx, two[k].vx) << "step " << k;
  }
  EXPECT_GT(one.back().x, 150.0);  // it did swerve past the car: the run is not a trivial one
}

TEST(PdmClosed, StopsAtARedLight) {
  auto s = make_scenario(intersection(), drive_straight(-50, -1.75, 8), {}, {1, 100, 2});
  for (int64_t f = 0; f < s.num_frames; ++f) s.lights.states[size_t(f) * 2] = data::LightState::Red;
  PdmClosedPlanner pdm;
  auto run = simulate(s, pdm);
  const auto& last = run.log.ego.back();
  EXPECT_LT(last.x + 4.049, -10.0 + 0.5);
  EXPECT_LT(last.vx, 0.3);
}

TEST(PdmClosed, EmergencyBrakeWhenEveryProposalCollidesSoon) {
  // At 4 m/s, a car 1 m ahead of the ego's front crosses the lane slowly from the right: every path
  // meets it within a second, so the planner brakes along its heading instead.
  auto ego = drive_straight(10, -1.75, 4);
  const double front_x = ego[20].x + 4.049;
  auto crosser = constant_track(1, AgentType::Vehicle, front_x + 1.0 + 1.0, -1.75 - 2.0 - 0.1 * 20 * 1.0, M_PI / 2,
                                1.0, 4.5, 2.0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), ego, {crosser}, {1});
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const Trajectory plan = pdm.plan(snapshot_at_start(s));
  EXPECT_TRUE(pdm.braked());
  // Braking at 4.05 m/s^2 from 4 m/s stops within v^2 / 2a = 1.98 m, straight ahead.
  EXPECT_NEAR(plan.poses.back().x - ego[20].x, 4.0 * 4.0 / (2 * 4.05), 0.05);
  EXPECT_NEAR(plan.poses.back().y, -1.75, 1e-9);
}

TEST(PdmClosed, RegisteredWithOverrides) {
  auto p = make_planner("pdm-closed", {"", {"speed_factors=[0.5,1.0]", "lateral_offsets=[0.0]"}});
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {}, {1});
  p->reset(s);
  p->plan(snapshot_at_start(s));
  EXPECT_EQ(dynamic_cast<PdmClosedPlanner&>(*p).proposals().size(), 2u);
  EXPECT_THROW(make_planner("pdm-closed", {"", {"speed_factor=[1.0]"}}), Error);
  try {
    make_planner("pdm-closed", {"", {"comfort_history=-1"}});
    FAIL() << "a negative comfort_history was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("comfort_history"), std::string::npos) << e.what();
  }
}

TEST(PdmClosed, ForecastsAgentsWithinTheMapRadius) {
  // A car parked 70 m ahead of the ego's rear axle (x = 30 at the first simulated frame). Within the
  // default 200 m radius every rollout stops behind it; with map_radius = 30 it is not forecast and
  // the rollouts drive past it (10 -> 15 m/s over 8 s covers more than 80 m).
  auto parked = constant_track(1, AgentType::Vehicle, 100, -1.75, 0, 0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  ASSERT_NEAR(s.ego[size_t(s.sim_start_frame)].x, 30.0, 1e-9);
  PdmParams near;
  near.map_radius = 30.0;
  PdmClosedPlanner near_only(near);
  near_only.reset(s);
  EXPECT_GT(near_only.plan(snapshot_at_start(s)).poses.back().x, 100.0);
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const Trajectory plan = pdm.plan(snapshot_at_start(s));
  EXPECT_LT(plan.poses.back().x + 4.049, 100.0 - 2.25);
}
