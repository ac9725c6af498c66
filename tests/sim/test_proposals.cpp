// Proposals from another planner in PDM-Closed's selection (what tddm-hybrid builds on): widening a
// plan, one external proposal is returned as it is, centre-line proposals alone plan exactly as
// pdm-closed, ties go to the higher prior and then to the lower index, the prior and the consistency
// with the previous choice as weighted terms, and the multipliers keep a favoured but unsafe proposal out.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/baselines.h"
#include "sim/pdm_closed.h"
#include "sim/proposals.h"
#include "sim/simulator.h"
#include "tests/sim/hand_maps.h"

using namespace tddm;
using namespace tddm::sim;
using namespace tddm::testing;

namespace {

data::WorldSnapshot snapshot_at_start(const data::Scenario& s) {
  auto agents = make_log_agents(s, s.sim_start_frame);
  std::vector<data::EgoState> history(s.ego.begin(), s.ego.begin() + s.sim_start_frame + 1);
  return make_snapshot(s, s.sim_start_frame, history, *agents);
}

// 8 s at 10 Hz from the ego along the x axis at `speed`, drifting `drift` m/s to the left.
Trajectory straight_plan(const data::EgoState& ego, double speed, double drift = 0.0) {
  Trajectory plan;
  for (int k = 1; k <= 80; ++k) {
    const double t = 0.1 * k;
    plan.t.push_back(t);
    plan.poses.push_back({ego.x + speed * t, ego.y + drift * t, std::atan2(drift, speed)});
  }
  return plan;
}

data::Scenario open_road() { return make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {}, {1}); }

}  // namespace

TEST(WidenProposal, ShiftsSidewaysAndScalesTheArcLength) {
  const data::EgoState ego{0, 0, 0, 10};
  const Trajectory plan = straight_plan(ego, 10);
  const Trajectory same = widen_proposal(plan, ego.pose(), 0.0, 1.0);
  EXPECT_EQ(same.poses.back().x, plan.poses.back().x);
  const Trajectory left = widen_proposal(plan, ego.pose(), 1.0, 1.0);
  for (size_t k = 0; k < plan.poses.size(); ++k) {
    EXPECT_NEAR(left.poses[k].y, 1.0, 1e-12);
    EXPECT_NEAR(left.poses[k].x, plan.poses[k].x, 1e-12);
  }
  const Trajectory slow = widen_proposal(plan, ego.pose(), 0.0, 0.5);
  EXPECT_NEAR(slow.poses.back().x, 40.0, 1e-9);  // half of 80 m
  EXPECT_NEAR(slow.poses[9].x, 5.0, 1e-9);
  const Trajectory fast = widen_proposal(plan, ego.pose(), 0.0, 1.5);
  EXPECT_NEAR(fast.poses.back().x, 120.0, 1e-9);  // on straight past the plan's end
  EXPECT_EQ(fast.t, plan.t);
  // On a turn the scaled plan stays on the path: a quarter circle of radius 20 m.
  Trajectory arc;
  for (int k = 1; k <= 80; ++k) {
    const double a = M_PI / 2 * k / 80.0;
    arc.t.push_back(0.1 * k);
    arc.poses.push_back({20 * std::sin(a), 20 * (1 - std::cos(a)), a});
  }
  const Trajectory half = widen_proposal(arc, ego.pose(), 0.0, 0.5);
  EXPECT_NEAR(std::hypot(half.poses.back().x, half.poses.back().y - 20), 20.0, 0.01);
  EXPECT_NEAR(half.poses.back().heading, M_PI / 4, 0.02);
}

TEST(PlanWith, OneExternalProposalIsReturnedAsItIs) {
  const auto s = open_road();
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const auto snap = snapshot_at_start(s);
  const Trajectory mine = straight_plan(snap.ego(), 8);
  const Trajectory got = pdm.plan_with(snap, {{mine, 0.4}}, {/*centreline=*/false, 0.0});
  ASSERT_EQ(pdm.proposals().size(), 1u);
  EXPECT_EQ(pdm.chosen(), 0);
  EXPECT_EQ(pdm.proposals()[0].source, 0);
  ASSERT_EQ(got.poses.size(), mine.poses.size());
  for (size_t k = 0; k < got.poses.size(); ++k) EXPECT_EQ(got.poses[k].x, mine.poses[k].x);
}

TEST(PlanWith, CentrelineProposalsAlonePlanExactlyAsPdmClosed) {
  // A parked car ahead, so that the choice changes over the run.
  auto parked = constant_track(1, data::AgentType::Vehicle, 100, -1.75, 0, 0);
  const auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  struct ViaPlanWith : Planner {
    PdmClosedPlanner pdm;
    std::string name() const override { return "via-plan-with"; }
    void reset(const data::Scenario& s) override { pdm.reset(s); }
    Trajectory plan(const data::WorldSnapshot& snap) override { return pdm.plan_with(snap, {}, {true, 5.0}); }
  } via;
  PdmClosedPlanner plain;
  const SimRun a = simulate(s, plain), b = simulate(s, via);
  ASSERT_EQ(a.log.ego.size(), b.log.ego.size());
  for (size_t k = 0; k < a.log.ego.size(); ++k) {
    ASSERT_EQ(a.log.ego[k].x, b.log.ego[k].x) << k;
    ASSERT_EQ(a.log.ego[k].y, b.log.ego[k].y) << k;
  }
}

TEST(PlanWith, TiesGoToTheHigherPriorThenToTheLowerIndex) {
  const auto s = open_road();
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const auto snap = snapshot_at_start(s);
  const Trajectory mine = straight_plan(snap.ego(), 8);
  pdm.plan_with(snap, {{mine, 0.3}, {mine, 0.7}, {mine, 0.7}}, {false, 0.0});
  ASSERT_EQ(pdm.proposals().size(), 3u);
  EXPECT_EQ(pdm.proposals()[0].score, pdm.proposals()[1].score);
  EXPECT_EQ(pdm.chosen(), 1);
  pdm.plan_with(snap, {{mine, 0.5}, {mine, 0.5}}, {false, 0.0});
  EXPECT_EQ(pdm.chosen(), 0);
  // Beside the centre-line proposals: they come first (source -1), the external ones after.
  pdm.plan_with(snap, {{mine, 0.5}}, {true, 0.0});
  ASSERT_EQ(pdm.proposals().size(), 16u);
  EXPECT_EQ(pdm.proposals()[14].source, -1);
  EXPECT_EQ(pdm.proposals()[15].source, 0);
  EXPECT_EQ(pdm.proposals()[15].prior, 0.5);
}

TEST(PlanWith, ThePriorAsAWeightedTermInsideTheMultipliers) {
  const auto s = open_road();
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const auto snap = snapshot_at_start(s);
  const Trajectory slow = straight_plan(snap.ego(), 5), fast = straight_plan(snap.ego(), 10);
  // Without the term the faster proposal wins on progress; with a heavy term the favoured slow one.
  pdm.plan_with(snap, {{slow, 0.9}, {fast, 0.1}}, {false, 0.0});
  EXPECT_EQ(pdm.chosen(), 1);
  pdm.plan_with(snap, {{slow, 0.9}, {fast, 0.1}}, {false, 50.0});
  EXPECT_EQ(pdm.chosen(), 0);
  const auto& p = pdm.proposals();
  const double expected = (5 * p[0].metric.progress + 5 * p[0].metric.ttc + 2 * p[0].metric.comfort + 50.0) / 62.0;
  EXPECT_NEAR(p[0].score, expected, 1e-12);
  // A favoured proposal that leaves the road (4 m/s to the left: off the two-lane road in 2 s) scores 0.
  const Trajectory off_road = straight_plan(snap.ego(), 10, 4.0);
  pdm.plan_with(snap, {{off_road, 1.0}, {fast, 0.01}}, {false, 50.0});
  EXPECT_EQ(pdm.proposals()[0].score, 0.0);
  EXPECT_EQ(pdm.chosen(), 1);
}

// 8 s at 10 Hz from the ego along the x axis from `speed`, accelerating at `accel`.
Trajectory accelerating_plan(const data::EgoState& ego, double speed, double accel) {
  Trajectory plan;
  for (int k = 1; k <= 80; ++k) {
    const double t = 0.1 * k;
    plan.t.push_back(t);
    plan.poses.push_back({ego.x + speed * t + 0.5 * accel * t * t, ego.y, 0.0});
  }
  return plan;
}

TEST(PlanWith, ComfortWeightTradesProgressForComfort) {
  const auto s = open_road();
  const auto snap = snapshot_at_start(s);
  const double v = snap.ego().vx;
  const Trajectory steady = straight_plan(snap.ego(), v), hard = accelerating_plan(snap.ego(), v, 5.0);
  PdmParams heavy;
  heavy.comfort_weight = 10;
  PdmClosedPlanner light_pdm, heavy_pdm(heavy);
  for (PdmClosedPlanner* pdm : {&light_pdm, &heavy_pdm}) {
    pdm->reset(s);
    pdm->plan_with(snap, {{hard, 0.5}, {steady, 0.5}}, {false, 0.0});
    EXPECT_EQ(pdm->proposals()[0].metric.comfort, 0.0);  // 5 m/s^2 fails the comfort check ...
    EXPECT_EQ(pdm->proposals()[1].metric.comfort, 1.0);
  }
  EXPECT_EQ(light_pdm.chosen(), 0);  // ... but wins on progress at PDM-Closed's weight 2
  EXPECT_EQ(heavy_pdm.chosen(), 1);
  const auto& p = heavy_pdm.proposals();
  EXPECT_NEAR(p[1].score, (5 * p[1].metric.progress + 5 * p[1].metric.ttc + 10.0) / 20.0, 1e-12);
}

TEST(PlanWith, ConsistencyWithThePreviousChoiceAsAWeightedTerm) {
  const auto s = open_road();
  const auto snap = snapshot_at_start(s);
  const Trajectory slow = straight_plan(snap.ego(), 5), fast = straight_plan(snap.ego(), 10);
  PdmParams params;
  params.consistency_weight = 50;
  PdmClosedPlanner with(params), without;
  for (PdmClosedPlanner* pdm : {&with, &without}) {
    pdm->reset(s);
    // The first call has nothing to agree with: every proposal scores 1 on consistency.
    pdm->plan_with(snap, {{slow, 0.5}}, {false, 0.0});
    EXPECT_EQ(pdm->proposals()[0].consistency, 1.0);
    pdm->plan_with(snap, {{fast, 0.5}, {slow, 0.5}}, {false, 0.0});
  }
  // After choosing the slow plan, the slow one agrees with it better than the fast one ...
  const auto& p = with.proposals();
  EXPECT_GT(p[1].consistency, 0.5);
  EXPECT_LT(p[0].consistency, p[1].consistency);
  const double expected = (5 * p[1].metric.progress + 5 * p[1].metric.ttc + 2 * p[1].metric.comfort + 50 * p[1].consistency) / 62.0;
  EXPECT_NEAR(p[1].score, expected, 1e-12);
  // ... so a heavy consistency weight keeps it, where PDM-Closed's own rule takes the faster one.
  EXPECT_EQ(with.chosen(), 1);
  EXPECT_EQ(without.chosen(), 0);
  // reset() forgets the previous choice.
  with.reset(s);
  with.plan_with(snap, {{fast, 0.5}, {slow, 0.5}}, {false, 0.0});
  EXPECT_EQ(with.proposals()[0].consistency, 1.0);
  EXPECT_EQ(with.chosen(), 0);
}

TEST(LimitAcceleration, RetimesOnlyWhatTheLimitsForbid) {
  const data::EgoState ego{0, 0, 0, 10};
  // Within the limits: the plan comes back as it is (constant speed; braking at 2.5 m/s^2).
  const Trajectory steady = straight_plan(ego, 10);
  EXPECT_EQ(limit_acceleration(steady, ego.pose(), 10, 1.5, 4.0).poses.back().x, steady.poses.back().x);
  Trajectory braking;
  for (int k = 1; k <= 80; ++k) {
    const double t = std::min(0.1 * k, 4.0);
    braking.t.push_back(0.1 * k);
    braking.poses.push_back({10 * t - 1.25 * t * t, 0, 0});
  }
  EXPECT_EQ(limit_acceleration(braking, ego.pose(), 10, 1.5, 4.0).poses[20].x, braking.poses[20].x);
  // From standstill, a plan that is 20 m ahead after 0.1 s: speed rises by 0.2 m/s per 0.1 s step.
  const data::EgoState stopped{0, 0, 0, 0};
  Trajectory jump = straight_plan(stopped, 20);
  for (auto& p : jump.poses) p.x += 20;
  const Trajectory limited = limit_acceleration(jump, stopped.pose(), 0.0, 2.0, 4.0);
  EXPECT_NEAR(limited.poses[9].x, 0.1 * 0.2 * 55, 1e-9);  // sum of 0.2 k over k = 1..10, times 0.1 s
  EXPECT_NEAR(limited.poses[9].y, 0.0, 1e-12);
  EXPECT_EQ(limited.t, jump.t);
  // A plan that stops harder than decel_max overshoots its stop point by what the limit costs.
  const Trajectory hard = limit_acceleration(braking, ego.pose(), 10, 1.5, 2.0);
  EXPECT_GT(hard.poses.back().x, braking.poses.back().x + 1.0);
}

TEST(RetimeAlong, DrivesThePlansPathWithTheGivenArcLengths) {
  const data::EgoState ego{0, 0, 0, 10};
  // A quarter circle of radius 20 m (31.4 m long), driven 1 m per 0.1 s, then on straight past its end.
  Trajectory arc;
  for (int k = 1; k <= 80; ++k) {
    const double a = M_PI / 2 * k / 80.0;
    arc.t.push_back(0.1 * k);
    arc.poses.push_back({20 * std::sin(a), 20 * (1 - std::cos(a)), a});
  }
  std::vector<double> t, s;
  for (int k = 0; k <= 80; ++k) t.push_back(0.1 * k), s.push_back(std::min(1.0 * k, 10.0 * M_PI + 5.0));
  const Trajectory out = retime_along(arc, ego.pose(), t, s);
  ASSERT_EQ(out.poses.size(), 80u);
  EXPECT_EQ(out.t.front(), 0.1);
  // 10 m along the arc: angle 0.5 rad on the circle (chords shorten it by less than 1e-3).
  EXPECT_NEAR(out.poses[9].x, 20 * std::sin(0.5), 1e-2);
  EXPECT_NEAR(out.poses[9].heading, 0.5, 1e-2);
  // Past the path's end: straight on along its last heading (+y), 5 m beyond the arc's end.
  EXPECT_NEAR(out.poses.back().x, 20.0, 1e-2);
  EXPECT_NEAR(out.poses.back().y, 25.0, 2e-2);
  EXPECT_NEAR(path_length(arc, ego.pose()), 10 * M_PI, 2e-3);
  EXPECT_THROW(retime_along(arc, ego.pose(), {0.0}, {0.0, 1.0}), std::exception);
}

TEST(PlanWith, IdmTimedCopiesKeepTheModelsPathAndStopBehindALeader) {
  // A car parked 35 m ahead in the ego's lane (the ego starts at x 30); the external plan drives
  // through it at 10 m/s within the scorer's 4 s.
  auto parked = constant_track(1, data::AgentType::Vehicle, 65, -1.75, 0, 0);
  const auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  PdmClosedPlanner pdm;
  pdm.reset(s);
  const auto snap = snapshot_at_start(s);
  const Trajectory through = straight_plan(snap.ego(), 10);
  ProposalMix mix{false, 0.0, {0.5, 1.0}, true};
  pdm.plan_with(snap, {{through, 0.8}}, mix);
  const auto p = pdm.proposals();  // a copy: the calls below replace the planner's proposals
  ASSERT_EQ(p.size(), 3u);  // the plan itself, then its two IDM-timed copies
  EXPECT_EQ(p[0].timing, -1);
  for (int f = 0; f < 2; ++f) {
    EXPECT_EQ(p[size_t(f) + 1].source, 0);
    EXPECT_EQ(p[size_t(f) + 1].timing, f);
    EXPECT_EQ(p[size_t(f) + 1].prior, 0.8);
    // On the plan's own path (the ego's lane) ...
    for (const auto& pose : p[size_t(f) + 1].plan.poses) EXPECT_NEAR(pose.y, snap.ego().y, 1e-9);
    // ... stopped behind the parked car's rear (x 62.75).
    const double front = p[size_t(f) + 1].plan.poses.back().x + snap.ego_geometry.rear_axle_to_center + 0.5 * snap.ego_geometry.length;
    EXPECT_LT(front, 65.0 - 0.5 * parked.states[0].length);
    EXPECT_EQ(p[size_t(f) + 1].metric.collision, 1.0);
  }
  EXPECT_EQ(p[0].metric.ttc * p[0].metric.collision, 0.0);  // the plan itself runs into the car
  EXPECT_GE(pdm.chosen(), 1);
  // The lane's limit as the target instead of the plan's 10 m/s: aimed at 15 m/s, more progress early.
  pdm.reset(s);
  pdm.plan_with(snap, {{through, 0.8}}, {false, 0.0, {1.0}, false});
  EXPECT_GT(pdm.proposals()[1].plan.poses[19].x, p[2].plan.poses[19].x);
  // No factors: no copies (what plan_with did before the key).
  pdm.plan_with(snap, {{through, 0.8}}, {false, 0.0});
  EXPECT_EQ(pdm.proposals().size(), 1u);
}
