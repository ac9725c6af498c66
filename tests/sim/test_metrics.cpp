// Each CLS metric on hand-built situations, with the expected values worked out in the comments.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "sim/map_query.h"
#include "sim/metrics.h"
#include "sim/savgol.h"
#include "tests/sim/hand_maps.h"

using namespace tddm;
using namespace tddm::sim;
using namespace tddm::testing;
using data::AgentType;

namespace {

// Pacifica: rear axle to front 4.049, to rear 1.127, to centre 1.461; half width 1.1485.
constexpr double kFront = 4.049, kRear = 1.127, kCenter = 1.461, kHalfWidth = 1.1485;

std::vector<data::EgoState> window(const std::vector<data::EgoState>& full) {
  return {full.begin() + 20, full.begin() + 171};
}

ScenarioMetrics score_expert(const data::Scenario& s) { return score_log(s); }

// The weighted part with every weighted metric 1 except those given.
double weighted(double progress, double ttc, double speed, double comfort) {
  return (5 * progress + 5 * ttc + 4 * speed + 2 * comfort) / 16.0;
}

// A straight log at height y whose speed follows accel(t) from v0, integrated finely.
std::vector<data::EgoState> profile_log(double y, double v0, const std::function<double(double)>& accel) {
  std::vector<data::EgoState> out;
  double x = 10, v = v0;
  const int sub = 100;
  for (int64_t f = 0; f < kFrames; ++f) {
    data::EgoState e;
    e.x = x, e.y = y, e.vx = v, e.ax = accel(0.1 * f);
    out.push_back(e);
    for (int i = 0; i < sub; ++i) {
      const double t = 0.1 * f + 0.1 * i / sub, a = accel(t);
      x += v * 0.1 / sub + 0.5 * a * std::pow(0.1 / sub, 2);
      v += a * 0.1 / sub;
    }
  }
  return out;
}

}  // namespace

TEST(Metrics, ExpertAloneScoresOne) {
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {}, {1});
  auto m = score_expert(s);
  for (size_t i = 0; i < 8; ++i) EXPECT_EQ(m[i], 1.0) << kMetricNames[i];
  EXPECT_DOUBLE_EQ(m.score, 1.0);
  EXPECT_NEAR(m.expert_progress, 150.0, 1e-6);  // 15 s at 10 m/s
  EXPECT_NEAR(m.ego_progress, 150.0, 1e-6);
  EXPECT_TRUE(m.collisions.empty());
}

TEST(Metrics, CombinationIsProductTimesWeightedMean) {
  EXPECT_DOUBLE_EQ(combine_metrics({1, 1, 1, 1, 0.5, 1, 0.25, 0}), (2.5 + 5 + 1 + 0) / 16.0);
  EXPECT_DOUBLE_EQ(combine_metrics({1, 0.5, 0.5, 1, 1, 1, 1, 1}), 0.25);
  EXPECT_DOUBLE_EQ(combine_metrics({1, 1, 1, 0, 1, 1, 1, 1}), 0.0);
}

TEST(Metrics, RearEndByEgoIsAtFault) {
  // Ego front = 14.049 + 10 t, lead rear = 57.75 + 4 t: contact at t = 7.2835 s, frame 73 = step 53.
  auto lead = constant_track(1, AgentType::Vehicle, 60, -1.75, 0, 4);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {lead}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);
  EXPECT_EQ(m.collisions[0].step, 53);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::ActiveFront);
  EXPECT_TRUE(m.collisions[0].at_fault);
  EXPECT_EQ(m[0], 0.0);
  EXPECT_EQ(m[5], 0.0);  // TTC fails with an at-fault collision
  EXPECT_EQ(m.score, 0.0);
}

TEST(Metrics, HitFromBehindIsNotAtFault) {
  // Ego rear = 48.873 + 5 t, follower front = 22.25 + 12 t: contact at t = 3.80 s (frame 39, step 19).
  auto follower = constant_track(1, AgentType::Vehicle, 20, -1.75, 0, 12);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(50, -1.75, 5), {follower}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);  // one contact per track, however long it lasts
  EXPECT_EQ(m.collisions[0].step, 19);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::ActiveRear);
  EXPECT_FALSE(m.collisions[0].at_fault);
  EXPECT_DOUBLE_EQ(m.score, 1.0);
}

TEST(Metrics, StoppedEgoIsNeverAtFault) {
  // The ego waits at x = 50; a car from behind runs into it at t = 3.33 s. The expert did not move
  // either: progress 0 against 0 reads max(0, 2) / max(0, 2) = 1.
  auto follower = constant_track(1, AgentType::Vehicle, 20, -1.75, 0, 8);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(50, -1.75, 0), {follower}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::StoppedEgo);
  EXPECT_FALSE(m.collisions[0].at_fault);
  EXPECT_DOUBLE_EQ(m[4], 1.0);
  EXPECT_DOUBLE_EQ(m.score, 1.0);
}

TEST(Metrics, LaneChangeSideSwipeIsAtFault) {
  // Two eastbound lanes (y = -1.75 and -5.25). The ego changes left from lane 11 into lane 10 between
  // t = 5 and 9 s while a 4 m car drives alongside in lane 10, its centre level with the ego's. The
  // first contact is the ego's left side (its front edge lies 2.588 m ahead of its centre, beyond the
  // car's 2 m half length) while the ego straddles both lanes: a lateral collision at fault.
  std::vector<data::EgoState> ego;
  for (int64_t f = 0; f < kFrames; ++f) {
    const double t = 0.1 * f, u = std::clamp((t - 5.0) / 4.0, 0.0, 1.0);
    const double dy = 3.5 * (6 * u - 6 * u * u) / 4.0;  // d/dt of 3.5 * smoothstep
    data::EgoState e;
    e.x = 10 + 10 * t, e.y = -5.25 + 3.5 * (3 * u * u - 2 * u * u * u);
    e.heading = std::atan2(dy, 10.0), e.vx = std::hypot(10.0, dy);
    ego.push_back(e);
  }
  auto car = constant_track(1, AgentType::Vehicle, 10 + kCenter, -1.75, 0, 10, 4.0, 2.0);
  auto s = make_scenario(straight_road(2, 0, 400, 15), ego, {car}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::ActiveLateral);
  EXPECT_TRUE(m.collisions[0].at_fault);
  EXPECT_EQ(m.score, 0.0);
}

TEST(Metrics, SwipedByAnotherCarWhileInLaneIsNotAtFault) {
  // The mirror case: the ego keeps lane 11; the car merges from lane 10 into it. Lateral contact with
  // the ego fully inside its lane: not at fault. The car beside the ego is not "ahead" (bearing about
  // 67 degrees) and the ego is in its lane, so TTC ignores it: score 1.
  data::Track car = constant_track(1, AgentType::Vehicle, 10 + kCenter, -1.75, 0, 10, 4.5, 2.0);
  for (int64_t f = 0; f < kFrames; ++f) {
    const double t = 0.1 * f, u = std::clamp((t - 5.0) / 4.0, 0.0, 1.0);
    const double dy = -3.5 * (6 * u - 6 * u * u) / 4.0;
    car.states[f].y = -1.75 - 3.5 * (3 * u * u - 2 * u * u * u);
    car.states[f].heading = std::atan2(dy, 10.0);
    car.states[f].vy = dy;
  }
  auto s = make_scenario(straight_road(2, 0, 400, 15), drive_straight(10, -5.25, 10), {car}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::ActiveLateral);
  EXPECT_FALSE(m.collisions[0].at_fault);
  EXPECT_DOUBLE_EQ(m.score, 1.0);
}

TEST(Metrics, ObjectsCountTwiceBeforeZero) {
  // A traffic cone in the lane: a stopped track, so at fault; objects allow one hit: 1 - 1/2 = 0.5,
  // and TTC is 0 after an at-fault collision: 0.5 x (5 + 0 + 4 + 2) / 16 = 0.34375.
  auto cone = constant_track(1, AgentType::TrafficCone, 60, -1.75, 0, 0, 0.5, 0.5);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {cone}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::StoppedTrack);
  EXPECT_DOUBLE_EQ(m[0], 0.5);
  EXPECT_DOUBLE_EQ(m.score, 0.34375);
  // A second cone: 1 - 2/2 = 0.
  auto cone2 = constant_track(2, AgentType::TrafficCone, 90, -1.75, 0, 0, 0.5, 0.5);
  auto s2 = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {cone, cone2}, {1});
  EXPECT_EQ(score_expert(s2).score, 0.0);
}

TEST(Metrics, PedestrianHitIsZero) {
  // A pedestrian crossing at x = 80 reaches the lane centre (y = -1.75) at t = 6.6 s, when the
  // ego's front edge (14.049 + 10 t) arrives: a front collision with a VRU, threshold 0.
  auto walker = constant_track(1, AgentType::Pedestrian, 80, -1.75 - 1.4 * 6.6, M_PI / 2, 1.4, 0.6, 0.6);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {walker}, {1});
  auto m = score_expert(s);
  ASSERT_EQ(m.collisions.size(), 1u);
  EXPECT_EQ(m.collisions[0].kind, CollisionKind::ActiveFront);
  EXPECT_EQ(agent_class(m.collisions[0].type), AgentClass::Vru);
  EXPECT_EQ(m.score, 0.0);
}

TEST(Metrics, CollisionScorePerClass) {
  auto event = [](AgentType t, bool fault) {
    CollisionEvent e;
    e.type = t, e.at_fault = fault;
    return e;
  };
  MetricParams p;
  EXPECT_EQ(collision_score({event(AgentType::Vehicle, false), event(AgentType::Pedestrian, false)}, p), 1.0);
  EXPECT_EQ(collision_score({event(AgentType::Bicycle, true)}, p), 0.0);
  EXPECT_EQ(collision_score({event(AgentType::Barrier, true)}, p), 0.5);
  EXPECT_EQ(collision_score({event(AgentType::Barrier, true), event(AgentType::CzoneSign, true)}, p), 0.0);
}

TEST(Metrics, OneSecondWrongWayExcursion) {
  // At 5 m/s the ego's centre sits in the westbound lane for exactly 10 frames (1 s): each step reads
  // -0.5 m along that lane, so the worst 1 s window is -5 m: 2 <= 5 < 6 gives 0.5; the rest is 1.
  auto full = drive_straight(10, -1.75, 5);
  for (int f = 80; f < 90; ++f) full[f].y = 1.75;
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 5), {}, {1});
  auto m = evaluate_metrics(nonreactive_log(s, window(full)));
  EXPECT_NEAR(m.worst_reverse_progress, 5.0, 1e-6);
  EXPECT_EQ(m[2], 0.5);
  EXPECT_DOUBLE_EQ(m.score, 0.5);
  // At 7 m/s the same second is 7 m against the lane: 0.
  auto fast = drive_straight(10, -1.75, 7);
  for (int f = 80; f < 90; ++f) fast[f].y = 1.75;
  auto s7 = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 7), {}, {1});
  EXPECT_EQ(evaluate_metrics(nonreactive_log(s7, window(fast)))[2], 0.0);
}

TEST(Metrics, DirectionThresholds) {
  MetricParams p;
  EXPECT_EQ(direction_score(1.99, p), 1.0);
  EXPECT_EQ(direction_score(2.0, p), 0.5);
  EXPECT_EQ(direction_score(5.99, p), 0.5);
  EXPECT_EQ(direction_score(6.0, p), 0.0);
  // Windows of 3: the worst three consecutive steps sum to -2.5.
  EXPECT_DOUBLE_EQ(worst_reverse_progress({0, 1, -1, -1, -0.5, 2, -3}, 3), 2.5);
}

TEST(Metrics, Overspeed) {
  // Limit 10 m/s, ego and expert at 11 m/s throughout: 1 - 1 / 2.23 for speed; the rest is 1.
  auto s = make_scenario(straight_road(1, 1, 400, 10), drive_straight(10, -1.75, 11), {}, {1});
  auto m = score_expert(s);
  EXPECT_NEAR(m[6], 1.0 - 1.0 / 2.23, 1e-9);
  EXPECT_NEAR(m.score, weighted(1, 1, 1.0 - 1.0 / 2.23, 1), 1e-9);
  // 2 m/s over the limit in 75 of the 151 states: 1 - 2 x 7.5 / (2.23 x 15.1).
  auto ego = drive_straight(10, -1.75, 10);
  for (int f = 20; f < 95; ++f) ego[f].vx = 12;
  auto m2 = evaluate_metrics(nonreactive_log(s, window(ego)));
  EXPECT_NEAR(m2[6], 1.0 - 15.0 / (2.23 * 15.1), 1e-9);
}

TEST(Metrics, HarshBrakeIsUncomfortable) {
  // -5 m/s^2 for 1 s at t = 8 s: below the -4.05 bound after smoothing. The log is the expert's, so
  // progress is 1: score (5 + 5 + 4 + 0) / 16.
  auto brake = [](double t) { return (t >= 8.0 && t < 9.0) ? -5.0 : 0.0; };
  auto s = make_scenario(straight_road(1, 1, 400, 15), profile_log(-1.75, 10, brake), {}, {1});
  auto m = score_expert(s);
  EXPECT_EQ(m.comfort_violation, "lon_acceleration");
  EXPECT_DOUBLE_EQ(m.score, 14.0 / 16.0);
}

// PDM-Closed scores a proposal after the ego's past states: samples before `first` feed the filters
// but are not checked themselves.
TEST(Metrics, ComfortChecksOnlyFromTheFirstSampleOn) {
  std::vector<data::EgoState> ego(40);
  for (size_t k = 0; k < ego.size(); ++k) ego[k].vx = 10, ego[k].ax = k < 10 ? -6.0 : 0.0;  // a hard brake, then steady
  const MetricParams p;
  EXPECT_EQ(comfort_violation(ego, 0.1, p), "lon_acceleration");
  EXPECT_EQ(comfort_violation(ego, 0.1, p, 20), "");
  for (size_t k = 30; k < ego.size(); ++k) ego[k].ax = -6.0;  // braking again after `first` counts
  EXPECT_EQ(comfort_violation(ego, 0.1, p, 20), "lon_acceleration");
}

TEST(Metrics, GentleBrakeIsComfortable) {
  // -1.5 m/s^2 for 2 s with 0.5 s ramps (jerk 3 m/s^3 < 4.13).
  auto brake = [](double t) {
    if (t < 8.0 || t > 11.0) return 0.0;
    if (t < 8.5) return -3.0 * (t - 8.0);
    if (t > 10.5) return -3.0 * (11.0 - t);
    return -1.5;
  };
  auto s = make_scenario(straight_road(1, 1, 400, 15), profile_log(-1.75, 10, brake), {}, {1});
  auto m = score_expert(s);
  EXPECT_EQ(m.comfort_violation, "");
  EXPECT_DOUBLE_EQ(m.score, 1.0);
}

TEST(Metrics, DrivableAreaToleratesLessThanThirtyCentimetres) {
  // The road's drivable area ends at y = -3.5. Right corners 0.5 m outside: 0; 0.2 m outside: 1.
  for (double out : {0.5, 0.2}) {
    const double y = -3.5 - out + kHalfWidth;
    auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, y, 10), {}, {1});
    auto m = score_expert(s);
    EXPECT_NEAR(m.max_outside_drivable, out, 1e-9);
    EXPECT_EQ(m[1], out >= 0.3 ? 0.0 : 1.0);
    EXPECT_DOUBLE_EQ(m.score, out >= 0.3 ? 0.0 : 1.0);
  }
}

TEST(Metrics, StandingStillWhileTheExpertDrivesIsNoProgress) {
  // Expert 150 m, ego 0: ratio max(0, 2) / 150 < 0.2, so ego_is_making_progress = 0.
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {}, {1});
  auto m = evaluate_metrics(nonreactive_log(s, window(drive_straight(30, -1.75, 0))));
  EXPECT_NEAR(m[4], 2.0 / 150.0, 1e-6);
  EXPECT_EQ(m[3], 0.0);
  EXPECT_EQ(m.score, 0.0);
  // Backwards by more than 2 m: 0 progress. Half the expert's distance: 0.5.
  EXPECT_EQ(progress_ratio(-2.5, 150, MetricParams{}), 0.0);
  EXPECT_DOUBLE_EQ(progress_ratio(75, 150, MetricParams{}), 0.5);
  EXPECT_DOUBLE_EQ(progress_ratio(1, 1.5, MetricParams{}), 1.0);
}

TEST(Metrics, TimeToCollisionAgainstALeader) {
  // Ego centre at x = 1.461 at 10 m/s, leader centre 10 m further, 4.5 m long: bumper gap
  // 10 - 2.588 - 2.25 = 5.162 m. Leader at 4 m/s closes 6 m/s: first overlap at 0.9 s (< 0.95).
  // Leader at 5 m/s closes 5 m/s: first overlap at 1.1 s.
  data::EgoState ego;
  ego.x = 0, ego.y = -1.75, ego.vx = 10;
  data::VehicleGeometry g;
  EgoMapInfo in_lane;
  in_lane.in_single_lane = true;
  MetricParams p;
  auto leader = [](double speed) {
    AgentFrame a;
    a.id = 1;
    a.state = {kCenter + 10, -1.75, 0, speed, 0, 4.5, 2.0, true};
    return a;
  };
  EXPECT_NEAR(time_to_collision(ego, g, in_lane, {leader(4)}, {}, p), 0.9, 1e-9);
  EXPECT_NEAR(time_to_collision(ego, g, in_lane, {leader(5)}, {}, p), 1.1, 1e-9);
  EXPECT_EQ(time_to_collision(ego, g, in_lane, {leader(10)}, {}, p), 1e9);
  // Agents already touching the ego are left to the collision metric.
  EXPECT_EQ(time_to_collision(ego, g, in_lane, {leader(4)}, {1}, p), 1e9);
  // A stopped ego has no TTC.
  data::EgoState stopped = ego;
  stopped.vx = 0.001;
  EXPECT_EQ(time_to_collision(stopped, g, in_lane, {leader(0)}, {}, p), 1e9);
}

TEST(Metrics, TimeToCollisionLooksSidewaysOnlyOutsideTheLane) {
  // A car beside the ego (centre 4 m to its left, level with its centre) closing sideways at 5 m/s:
  // gap 4 - 1.1485 - 2.25 = 0.6015 m, first overlap at 0.2 s; bearing about 70 degrees.
  data::EgoState ego;
  ego.x = 0, ego.y = 0, ego.vx = 10;
  data::VehicleGeometry g;
  AgentFrame side;
  side.id = 2;
  side.state = {kCenter, 4.0, -M_PI / 2, 10, -5, 4.5, 2.0, true};
  MetricParams p;
  EgoMapInfo in_lane;
  in_lane.in_single_lane = true;
  EXPECT_EQ(time_to_collision(ego, g, in_lane, {side}, {}, p), 1e9);
  EgoMapInfo changing;
  changing.in_single_lane = false;
  EXPECT_NEAR(time_to_collision(ego, g, changing, {side}, {}, p), 0.2, 1e-9);
  EgoMapInfo crossing;
  crossing.in_single_lane = true, crossing.in_intersection = true;
  EXPECT_NEAR(time_to_collision(ego, g, crossing, {side}, {}, p), 0.2, 1e-9);
  // Behind (bearing 180 degrees) never counts, even outside the lane.
  AgentFrame behind;
  behind.id = 3;
  behind.state = {-8, 0, 0, 20, 0, 4.5, 2.0, true};
  EXPECT_EQ(time_to_collision(ego, g, changing, {behind}, {}, p), 1e9);
}

TEST(Metrics, LeftTurnThroughTheIntersection) {
  // Lane 1 -> connector 102 (radius 11.75) -> lane 3 at 3 m/s: the connector overlaps the straight
  // connector 101 near its start, which must not read as wrong-way driving.
  data::Map map = intersection();
  data::Polyline path;
  for (double x = -50; x < -10; x += 1) path.push_back({x, -1.75});
  for (int i = 0; i <= 90; ++i) {
    const double th = 0.5 * M_PI * i / 90.0;
    path.push_back({-10 + 11.75 * std::sin(th), 10 - 11.75 * std::cos(th)});
  }
  for (double y = 11; y <= 60; y += 1) path.push_back({1.75, y});
  auto ego = drive_along(path, [](double t) { return 3.0 * t; }, [](double) { return 3.0; }, [](double) { return 0.0; });
  auto s = make_scenario(map, ego, {}, {1, 102, 3});
  auto m = score_expert(s);
  EXPECT_EQ(m[1], 1.0);
  EXPECT_LT(m.worst_reverse_progress, 0.5);
  EXPECT_EQ(m[2], 1.0);
  EXPECT_DOUBLE_EQ(m.score, 1.0) << m.comfort_violation;
  // On the connector: in an intersection; on the approach lane: not.
  data::EgoState on_arc;
  on_arc.x = -10 + 11.75 * std::sin(0.6) - kCenter * std::cos(0.6);
  on_arc.y = 10 - 11.75 * std::cos(0.6) - kCenter * std::sin(0.6);
  on_arc.heading = 0.6;
  EXPECT_TRUE(ego_map_info(s.map, on_arc, s.ego_geometry).in_intersection);
  data::EgoState on_approach;
  on_approach.x = -40, on_approach.y = -1.75;
  auto info = ego_map_info(s.map, on_approach, s.ego_geometry);
  EXPECT_FALSE(info.in_intersection);
  EXPECT_TRUE(info.in_single_lane);
  EXPECT_DOUBLE_EQ(info.speed_limit, 15.0);
}

// PDM-Closed's memo answers what the exact query answers at each 0.1 m cell's centre, for the same
// cell asked again, and across the table's growth (every point of a 4 m x 8 m patch of the
// intersection, about 3200 cells: the table starts at 1024 slots).
TEST(LatticeMapQuery, AnswersTheExactQueryAtCellCentresAcrossGrowth) {
  data::Map map = intersection();
  map.build_index();
  const MapQuery exact(map);
  const LatticeMapQuery memo(map);
  auto same = [](const PointFacts& a, const PointFacts& b) {
    return a.outside == b.outside && std::equal(a.lanes.begin(), a.lanes.end(), b.lanes.begin(), b.lanes.end());
  };
  int in_lanes = 0, outside = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 80; ++j) {
        const data::Vec2 centre{(double(i - 120) + 0.5) * 0.1, (double(j - 60) + 0.5) * 0.1};  // as the memo computes it
        const data::Vec2 inside_cell{centre.x + 0.03, centre.y - 0.04};
        const PointFacts want = exact.facts(centre);
        ASSERT_TRUE(same(memo.facts(inside_cell), want)) << centre.x << ", " << centre.y;
        EXPECT_EQ(memo.lanes_containing(centre).n, want.lanes.n);
        EXPECT_EQ(memo.outside_drivable(centre), want.outside);
        in_lanes += !want.lanes.empty(), outside += want.outside > 0;
      }
  EXPECT_EQ(memo.size(), 40u * 80u);
  EXPECT_GT(in_lanes, 0);  // the patch holds lanes and off-road cells both
  EXPECT_GT(outside, 0);
}

TEST(SavitzkyGolay, ExactOnPolynomialsIncludingTheEnds) {
  std::vector<double> quad, cubic;
  for (int i = 0; i < 40; ++i) {
    const double t = 0.1 * i;
    quad.push_back(1 + 2 * t - 3 * t * t);
    cubic.push_back(t * t * t - t);
  }
  auto smooth = savgol(quad, 8, 2, 0, 0.1);
  auto d1 = savgol(quad, 15, 2, 1, 0.1);
  auto d2 = savgol(cubic, 5, 3, 2, 0.1);
  for (int i = 0; i < 40; ++i) {
    const double t = 0.1 * i;
    EXPECT_NEAR(smooth[i], quad[i], 1e-9);
    EXPECT_NEAR(d1[i], 2 - 6 * t, 1e-8);
    EXPECT_NEAR(d2[i], 6 * t, 1e-6);
  }
  // A short series uses its own length as the window.
  auto short_d1 = savgol({0.0, 0.1, 0.2}, 15, 2, 1, 0.1);
  for (double v : short_d1) EXPECT_NEAR(v, 1.0, 1e-9);
}
