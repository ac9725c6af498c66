#include <gtest/gtest.h>

#include <cmath>

#include "data/augment.h"
#include "data/batch.h"
#include "data/stats.h"

using namespace tddm;
using namespace tddm::data;

namespace {

// The share of n fresh copies of `before` that `apply` (copy -> whether it acted) acts on.
template <class F>
double share_applied(const SceneSample& before, int n, F apply) {
  int applied = 0;
  for (int i = 0; i < n; ++i) {
    SceneSample t = before;
    applied += apply(t);
  }
  return applied / double(n);
}

// An ego at vx (m/s) with acceleration ax whose logged future is x = vx t + ax t^2 / 2 on y = 0.
SceneSample straight_sample(float vx, float ax) {
  SceneSample s = SceneSample::zeros();
  s.ego_current_state = {0, 0, 1, 0, vx, 0, ax, 0, 0, 0};
  for (int k = 0; k < kFuture; ++k) {
    const float t = 0.1f * float(k + 1);
    s.ego_agent_future[3 * k] = vx * t + 0.5f * ax * t * t;
  }
  return s;
}

}  // namespace

TEST(Augment, ReexpressMovesEveryRowButPadding) {
  SceneSample s = SceneSample::zeros();
  float* lane = s.lanes.data();
  lane[0] = 10, lane[1] = 0, lane[2] = 1, lane[5] = 2, lane[7] = -2, lane[8] = 1;
  float* agent = s.neighbor_agents_past.data();
  agent[0] = 4, agent[1] = 1, agent[2] = 1, agent[4] = 3, agent[6] = 2, agent[7] = 5, agent[8] = 1;
  s.ego_agent_future[0] = 5, s.ego_agent_future[1] = 1, s.ego_agent_future[2] = 0.1f;
  // New origin (0, 1) facing +y: old (x, y) -> (y - 1, -x); directions (dx, dy) -> (dy, -dx).
  reexpress(s, 0, 1, M_PI / 2);
  const std::vector<float> want_lane = {-1, -10, 0, -1, 2, 0, -2, 0, 1, 0, 0, 0};
  for (int c = 0; c < kLaneCols; ++c) EXPECT_NEAR(lane[c], want_lane[c], 1e-5) << c;
  const std::vector<float> want_agent = {0, -4, 0, -1, 0, -3, 2, 5, 1, 0, 0};
  for (int c = 0; c < kAgentCols; ++c) EXPECT_NEAR(agent[c], want_agent[c], 1e-5) << c;
  EXPECT_NEAR(s.ego_agent_future[0], 0, 1e-5);
  EXPECT_NEAR(s.ego_agent_future[1], -5, 1e-5);
  EXPECT_NEAR(s.ego_agent_future[2], 0.1 - M_PI / 2, 1e-5);
  for (size_t i = kLaneCols; i < s.lanes.size(); ++i) ASSERT_EQ(s.lanes[i], 0.0f);
  for (size_t i = kAgentCols; i < s.neighbor_agents_past.size(); ++i) ASSERT_EQ(s.neighbor_agents_past[i], 0.0f);
  for (float v : s.neighbor_agents_future) ASSERT_EQ(v, 0.0f);
  for (float v : s.static_objects) ASSERT_EQ(v, 0.0f);
  // The standing ego's zero future rows are real poses, so they move too.
  EXPECT_NEAR(s.ego_agent_future[3], -1, 1e-5);
}

TEST(Augment, SlowOrDisabledLeavesTheSampleAlone) {
  AugmentOptions opt;
  opt.enabled = true;
  opt.probability = 1;
  Rng a(7), b(7);
  SceneSample slow = straight_sample(1.5f, 0), fast = straight_sample(8, 0);
  const SceneSample before = slow;
  EXPECT_FALSE(perturb_state(slow, opt, a));
  EXPECT_EQ(slow.ego_agent_future, before.ego_agent_future);
  EXPECT_EQ(slow.ego_current_state, before.ego_current_state);
  EXPECT_TRUE(perturb_state(fast, opt, b));
  EXPECT_EQ(a.next_u64(), b.next_u64());  // the same number of draws either way
  opt.enabled = false;
  SceneSample off = straight_sample(8, 0);
  EXPECT_FALSE(perturb_state(off, opt, a));
}

TEST(Augment, StateDropoutZeroesTheKinematicsOnly) {
  AugmentOptions opt;
  SceneSample s = straight_sample(8, 0);
  s.ego_current_state[6] = 0.5f, s.ego_current_state[9] = 0.1f;
  const SceneSample before = s;
  // Off: the sample and the random stream are left alone.
  Rng a(5), b(5);
  EXPECT_FALSE(drop_ego_state(s, opt, a));
  EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_EQ(s.ego_current_state, before.ego_current_state);
  // Always: vx ... yaw rate become 0, the pose columns and everything else stay.
  opt.state_dropout = 1;
  EXPECT_TRUE(drop_ego_state(s, opt, a));
  for (int c = 0; c < 4; ++c) EXPECT_EQ(s.ego_current_state[c], before.ego_current_state[c]) << c;
  for (int c = 4; c < 10; ++c) EXPECT_EQ(s.ego_current_state[c], 0.0f) << c;
  EXPECT_EQ(s.ego_agent_future, before.ego_agent_future);
  // In between: about that share of the samples.
  opt.state_dropout = 0.3;
  EXPECT_NEAR(share_applied(before, 2000, [&](SceneSample& t) { return drop_ego_state(t, opt, a); }), 0.3, 0.04);
}

TEST(Augment, SlowEgoStateIsHiddenLikeDropoutAndFastIsKept) {
  SceneSample slow = straight_sample(1.2f, 0.4f), fast = straight_sample(2.5f, 0.4f), sideways = straight_sample(0, 0);
  sideways.ego_current_state[5] = 2.5f;  // the speed is the norm of (vx, vy), not vx alone
  const SceneSample slow_before = slow, fast_before = fast;
  EXPECT_FALSE(hide_slow_ego_state(slow, 0.0));  // 0: the rule is off
  EXPECT_EQ(slow.ego_current_state, slow_before.ego_current_state);
  EXPECT_TRUE(hide_slow_ego_state(slow, 2.0));
  for (int c = 0; c < 4; ++c) EXPECT_EQ(slow.ego_current_state[c], slow_before.ego_current_state[c]) << c;
  for (int c = 4; c < 10; ++c) EXPECT_EQ(slow.ego_current_state[c], 0.0f) << c;
  EXPECT_EQ(slow.ego_agent_future, slow_before.ego_agent_future);  // the label stays the expert's
  EXPECT_FALSE(hide_slow_ego_state(fast, 2.0));
  EXPECT_EQ(fast.ego_current_state, fast_before.ego_current_state);
  EXPECT_FALSE(hide_slow_ego_state(sideways, 2.0));
}

TEST(Augment, QuinticReproducesPolynomialMotionExactly) {
  // With zero noise the refined first 2 s must equal the logged ones: the quintic through a
  // constant-acceleration path (central differences are exact for quadratics) is that path.
  AugmentOptions opt;
  opt.enabled = true;
  opt.probability = 1;
  opt.half_width = {0, 0, 0, 0, 0, 0, 0};
  Rng rng(3);
  SceneSample s = straight_sample(6, 1.5f);
  const SceneSample before = s;
  ASSERT_TRUE(perturb_state(s, opt, rng));
  for (size_t i = 0; i < s.ego_agent_future.size(); ++i) EXPECT_NEAR(s.ego_agent_future[i], before.ego_agent_future[i], 2e-4) << i;
}

TEST(Augment, PerturbedStateAndFrame) {
  AugmentOptions opt;
  opt.enabled = true;
  opt.probability = 1;
  Rng rng(11), replay(11);
  SceneSample s = straight_sample(10, 0);
  const SceneSample before = s;
  ASSERT_TRUE(perturb_state(s, opt, rng));
  // Replay the draws: u, then the 7 noises.
  replay.uniform();
  double n[7];
  for (int i = 0; i < 7; ++i) n[i] = replay.uniform(-opt.half_width[i], opt.half_width[i]);
  EXPECT_EQ(s.ego_current_state[0], 0.0f);
  EXPECT_EQ(s.ego_current_state[2], 1.0f);
  EXPECT_NEAR(s.ego_current_state[4], std::max(0.0, 10 + n[3]), 1e-5);
  EXPECT_NEAR(s.ego_current_state[5], n[4], 1e-5);
  EXPECT_NEAR(s.ego_current_state[7], n[6], 1e-5);
  EXPECT_EQ(n[0], 0.0);  // x is never perturbed (half-width 0)
  // From 2.1 s on the future is the log re-expressed in the new frame.
  SceneSample moved = before;
  reexpress(moved, n[0], n[1], n[2]);
  for (size_t i = 3 * 20; i < s.ego_agent_future.size(); ++i) EXPECT_EQ(s.ego_agent_future[i], moved.ego_agent_future[i]);
  // The first point leaves the new origin with the perturbed velocity.
  EXPECT_NEAR(s.ego_agent_future[0], 0.1 * s.ego_current_state[4], 0.02);
  EXPECT_NEAR(s.ego_agent_future[1], 0.1 * s.ego_current_state[5], 0.02);
  // ... and the path stays smooth: steps of about v dt, no jump into the logged part.
  for (int k = 1; k < 25; ++k) {
    const double step = std::hypot(s.ego_agent_future[3 * k] - s.ego_agent_future[3 * k - 3],
                                   s.ego_agent_future[3 * k + 1] - s.ego_agent_future[3 * k - 2]);
    EXPECT_NEAR(step, 1.0, 0.2) << k;
  }
}

namespace {

// An ego at 10 m/s on a quarter circle of radius 40 m (left turn): pose k at arc 10 t.
SceneSample arc_sample() {
  SceneSample s = SceneSample::zeros();
  s.ego_current_state = {0, 0, 1, 0, 10, 0, 0, 2.5f, 0.07f, 0.25f};
  for (int k = 0; k < kFuture; ++k) {
    const double a = 10.0 * 0.1 * (k + 1) / 40.0;  // angle along the circle
    s.ego_agent_future[3 * k] = float(40 * std::sin(a));
    s.ego_agent_future[3 * k + 1] = float(40 * (1 - std::cos(a)));
    s.ego_agent_future[3 * k + 2] = float(std::remainder(a, 2 * M_PI));
  }
  return s;
}

double arc_of(const float* p) { return 40 * std::atan2(p[0], 40 - p[1]); }

}  // namespace

TEST(Augment, RetimeKeepsThePathStartsSlowerAndNeverLeads) {
  SceneSample s = arc_sample();
  const SceneSample before = s;
  retime_speed_by(s, 0.4, 1.5);  // 10 -> 4 m/s; the 6 m/s gap closes over 4 s
  EXPECT_NEAR(s.ego_current_state[4], 4.0, 1e-5);
  EXPECT_NEAR(s.ego_current_state[6], 1.5, 1e-5);                // the gap's closing rate
  EXPECT_NEAR(s.ego_current_state[7], 2.5 * 0.16, 1e-5);         // v^2 / R at the new speed
  EXPECT_NEAR(s.ego_current_state[8], before.ego_current_state[8], 1e-7);  // same curvature
  double prev = 0;
  for (int k = 0; k < kFuture; ++k) {
    const float* p = &s.ego_agent_future[3 * k];
    EXPECT_NEAR(std::hypot(p[0], 40 - p[1]), 40.0, 0.05) << k;   // on the expert's path
    const double arc = arc_of(p), t = 0.1 * (k + 1);
    EXPECT_LE(arc, 10 * t + 1e-3) << k;                            // never ahead of the expert
    EXPECT_GE(arc, prev - 1e-6) << k;                              // never backwards
    EXPECT_NEAR(p[2], arc / 40.0, 0.01) << k;                      // heading along the path
    prev = arc;
  }
  // Speeds: 4 m/s at the start, 4 + 1.5 t while the gap closes, the expert's 10 m/s after 4 s.
  EXPECT_NEAR(arc_of(&s.ego_agent_future[0]), 0.1 * 4.075, 0.01);
  EXPECT_NEAR(arc_of(&s.ego_agent_future[3 * 39]), 4 * 4 + 0.75 * 16, 0.05);
  EXPECT_NEAR(arc_of(&s.ego_agent_future[3 * 79]) - arc_of(&s.ego_agent_future[3 * 39]), 40.0, 0.05);
  // Factor 1 changes nothing.
  SceneSample same = before;
  retime_speed_by(same, 1.0, 1.5);
  for (size_t i = 0; i < same.ego_agent_future.size(); ++i) EXPECT_NEAR(same.ego_agent_future[i], before.ego_agent_future[i], 1e-4);
}

TEST(Augment, RetimeFasterStartsAheadBrakesAtDecelAndContinuesPastThePath) {
  SceneSample s = arc_sample();
  const SceneSample before = s;
  ASSERT_TRUE(retime_speed_by(s, 1.3, 1.5, 3.0));  // 10 -> 13 m/s; the 3 m/s gap closes over 1 s at 3 m/s^2
  EXPECT_NEAR(s.ego_current_state[4], 13.0, 1e-5);
  EXPECT_NEAR(s.ego_current_state[6], -3.0, 1e-5);  // braking at the closing rate
  for (int k = 0; k < 70; ++k) {
    const float* p = &s.ego_agent_future[3 * k];
    const double t = 0.1 * (k + 1), lead = t < 1 ? 3 * t - 1.5 * t * t : 1.5;
    EXPECT_NEAR(std::hypot(p[0], 40 - p[1]), 40.0, 0.05) << k;  // on the expert's path
    EXPECT_NEAR(arc_of(p), 10 * t + lead, 0.05) << k;            // ahead by the integral of the gap
  }
  // The expert's path ends at arc 80; the last pose lies 1.5 m further along its final heading.
  const float* last = &before.ego_agent_future[3 * 79];
  const float* now = &s.ego_agent_future[3 * 79];
  EXPECT_NEAR(now[0] - last[0], 1.5 * std::cos(last[2]), 0.02);
  EXPECT_NEAR(now[1] - last[1], 1.5 * std::sin(last[2]), 0.02);
  EXPECT_NEAR(now[2], last[2], 1e-6);
  // An expert that brakes to a stop within the closing time and a second keeps its timing.
  SceneSample stopping = before;
  for (int k = 15; k < kFuture; ++k)
    for (int c = 0; c < 3; ++c) stopping.ego_agent_future[3 * k + c] = stopping.ego_agent_future[3 * 14 + c];
  const SceneSample kept = stopping;
  EXPECT_FALSE(retime_speed_by(stopping, 1.3, 1.5, 3.0));
  EXPECT_EQ(stopping.ego_agent_future, kept.ego_agent_future);
  EXPECT_EQ(stopping.ego_current_state, kept.ego_current_state);
}

TEST(Augment, RetimeAndLimitDropoutDrawOnlyWhenOn) {
  AugmentOptions opt;
  SceneSample s = arc_sample();
  s.lanes_speed_limit[3] = 12, s.lanes_has_speed_limit[3] = 1;
  s.route_lanes_speed_limit[0] = 12, s.route_lanes_has_speed_limit[0] = 1;
  const SceneSample before = s;
  Rng a(9), b(9);
  EXPECT_FALSE(retime_speed(s, opt, a));
  EXPECT_FALSE(drop_speed_limits(s, opt, a));
  EXPECT_EQ(a.next_u64(), b.next_u64());
  EXPECT_EQ(s.ego_agent_future, before.ego_agent_future);
  opt.limit_dropout = 1;
  EXPECT_TRUE(drop_speed_limits(s, opt, a));
  EXPECT_EQ(s.lanes_speed_limit[3], 0.0f);
  EXPECT_EQ(s.lanes_has_speed_limit[3], 0);
  EXPECT_EQ(s.route_lanes_speed_limit[0], 0.0f);
  EXPECT_EQ(s.route_lanes_has_speed_limit[0], 0);
  EXPECT_EQ(s.lanes, before.lanes);
  EXPECT_EQ(s.ego_current_state, before.ego_current_state);
  // Re-timing applies to about its share of the moving samples, never to a slow ego.
  opt.speed_retime = 0.5;
  const double retimed = share_applied(before, 2000, [&](SceneSample& t) {
    const bool did = retime_speed(t, opt, a);
    EXPECT_LE(t.ego_current_state[4], 10.0f);
    return did;
  });
  EXPECT_NEAR(retimed, 0.5, 0.04);
  SceneSample slow = before;
  slow.ego_current_state[4] = 1.0f;
  opt.speed_retime = 1;
  EXPECT_FALSE(retime_speed(slow, opt, a));
  opt.retime_min_speed = 0.5;  // its own threshold, not augment_min_speed's
  EXPECT_TRUE(retime_speed(slow, opt, a));
  EXPECT_LE(slow.ego_current_state[4], 1.0f);
}

namespace {

// A route lane whose centreline runs from (x0, y0) in direction heading, 20 points 2 m apart.
void put_route_lane(SceneSample& s, int slot, double x0, double y0, double heading) {
  for (int p = 0; p < 20; ++p) {
    float* f = &s.route_lanes[(size_t(slot) * 20 + p) * kLaneCols];
    f[0] = float(x0 + 2 * p * std::cos(heading)), f[1] = float(y0 + 2 * p * std::sin(heading));
    if (p < 19) f[2] = float(2 * std::cos(heading)), f[3] = float(2 * std::sin(heading));
  }
}

}  // namespace

TEST(Augment, RoutePoseIsTheSignedOffsetFromTheNearestRouteLane) {
  SceneSample s = SceneSample::zeros();
  EXPECT_FALSE(route_pose(s).found);  // no route lanes
  put_route_lane(s, 0, -10, -1.5, 0);  // along +x, 1.5 m to the ego's right: the ego is left of it
  RoutePose p = route_pose(s);
  ASSERT_TRUE(p.found);
  EXPECT_NEAR(p.offset, 1.5, 1e-5);
  EXPECT_NEAR(p.heading, 0, 1e-6);
  // A nearer lane through (0, 0.5) at 0.2 rad: the ego lies 0.5 cos(0.2) m to its right.
  put_route_lane(s, 1, -10 * std::cos(0.2), 0.5 - 10 * std::sin(0.2), 0.2);
  p = route_pose(s);
  EXPECT_NEAR(p.heading, 0.2, 1e-5);
  EXPECT_NEAR(p.offset, -0.5 * std::cos(0.2), 1e-4);
  SceneSample far = SceneSample::zeros();
  put_route_lane(far, 0, -10, kRoutePoseMaxDistance + 0.5, 0);
  EXPECT_FALSE(route_pose(far).found);
}

TEST(Augment, RoutePoseRuleWritesTheTokensPoseInMetresAfterNormalization) {
  SceneSample s = straight_sample(1.0f, 0.0f);
  put_route_lane(s, 0, -10, -0.75, 0.1);
  const RoutePose pose = route_pose(s);
  InputRules rules;
  rules.ego_state_min_speed = 2.0;  // hides the kinematics of this 1 m/s ego, not its pose
  rules.ego_route_pose = true;
  SceneBatch with = empty_batch(1), without = empty_batch(1);
  SceneSample a = s, b = s;
  put_sample(with, 0, a, NormStats::diffusion_planner(), 0, false, rules);
  rules.ego_route_pose = false;
  put_sample(without, 0, b, NormStats::diffusion_planner(), 0, false, rules);
  EXPECT_FLOAT_EQ(with.ego_current_state[1], float(pose.offset));  // one metre per unit, not / 20 m
  EXPECT_FLOAT_EQ(with.ego_current_state[2], float(std::cos(0.1)));
  EXPECT_FLOAT_EQ(with.ego_current_state[3], float(std::sin(0.1)));
  EXPECT_FLOAT_EQ(with.ego_current_state[4], 0.0f);  // hidden below 2 m/s all the same
  EXPECT_FLOAT_EQ(without.ego_current_state[1], 0.0f);
  EXPECT_FLOAT_EQ(without.ego_current_state[2], 1.0f);
  EXPECT_EQ(with.ego_current_state[0], without.ego_current_state[0]);
  // Far off the route the offset is clamped.
  SceneSample off = straight_sample(5.0f, 0.0f);
  put_route_lane(off, 0, -10, -6.0, 0);
  SceneBatch c = empty_batch(1);
  rules.ego_route_pose = true;
  put_sample(c, 0, off, NormStats::diffusion_planner(), 0, false, rules);
  EXPECT_FLOAT_EQ(c.ego_current_state[1], float(kRoutePoseMaxOffset));
}
