// The closed loop: planners, tracker, log-replay and IDM agents on hand-built roads.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <unistd.h>

#include "data/grid_scenario.h"
#include "sim/baselines.h"
#include "sim/evaluate.h"
#include "sim/metrics.h"
#include "sim/registry.h"
#include "sim/render_worst.h"
#include "sim/simulator.h"
#include "tests/sim/hand_maps.h"
#include "util/error.h"
#include "util/files.h"

using namespace tddm;
using namespace tddm::sim;
using namespace tddm::testing;
using data::AgentType;

namespace {

constexpr double kCenter = 1.461;

SimOptions mode(SimMode m) {
  SimOptions o;
  o.mode = m;
  return o;
}

// The left turn of the intersection: lane 1 -> connector 102 -> lane 3, from x = -55 + s0 at t = 0.
std::vector<data::EgoState> left_turn_log(double speed, double s0 = 0.0) {
  data::Polyline path;
  for (double x = -55; x < -10; x += 1) path.push_back({x, -1.75});
  for (int i = 0; i <= 90; ++i) {
    const double th = 0.5 * M_PI * i / 90.0;
    path.push_back({-10 + 11.75 * std::sin(th), 10 - 11.75 * std::cos(th)});
  }
  for (double y = 11; y <= 200; y += 1) path.push_back({1.75, y});
  return drive_along(path, [=](double t) { return s0 + speed * t; }, [=](double) { return speed; },
                     [](double) { return 0.0; });
}

const data::AgentState& final_state(const SimLog& log, int64_t id) {
  for (const auto& a : log.agents.back())
    if (a.id == id) return a.state;
  throw std::runtime_error("agent not in the final frame");
}

}  // namespace

TEST(Simulator, LogReplayTracksTheExpert) {
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {}, {1});
  LogReplayPlanner planner;
  SimRun run = simulate(s, planner, mode(SimMode::NonReactive));
  ASSERT_EQ(run.log.ego.size(), 151u);
  double worst = 0;
  for (size_t k = 0; k < run.log.ego.size(); ++k) {
    const auto& e = run.log.ego[k];
    const auto& x = s.ego[20 + k];
    worst = std::max(worst, std::hypot(e.x - x.x, e.y - x.y));
  }
  EXPECT_LT(worst, 0.05);
  EXPECT_DOUBLE_EQ(evaluate_metrics(run.log).score, 1.0);
}

TEST(Simulator, LogReplayFollowsTheLeftTurn) {
  // 6 m/s into a radius of 11.75 m with no transition curve: the LQR tracker lags by up to about
  // 0.7 m at the curvature step (nuPlan's tracker does too), but stays on the drivable area.
  auto s = make_scenario(intersection(), left_turn_log(6.0), {}, {1, 102, 3});
  LogReplayPlanner planner;
  SimRun run = simulate(s, planner, mode(SimMode::NonReactive));
  double worst = 0;
  for (size_t k = 0; k < run.log.ego.size(); ++k)
    worst = std::max(worst, std::hypot(run.log.ego[k].x - s.ego[20 + k].x, run.log.ego[k].y - s.ego[20 + k].y));
  EXPECT_LT(worst, 1.0);
  auto m = evaluate_metrics(run.log);
  EXPECT_EQ(m[1], 1.0);
  EXPECT_EQ(m[2], 1.0);
}

TEST(Simulator, ConstantVelocityMissesTheTurn) {
  // The expert turns left at 6 m/s; constant velocity keeps straight east across the junction from
  // x = -23 and leaves the mapped road (drivable area ends at x = 60) before the 15 s are over.
  auto s = make_scenario(intersection(), left_turn_log(6.0, 20.0), {}, {1, 102, 3});
  ConstantVelocityPlanner cv;
  auto m = evaluate_metrics(simulate(s, cv, mode(SimMode::NonReactive)).log);
  EXPECT_EQ(m[1], 0.0);
  EXPECT_EQ(m.score, 0.0);
}

TEST(Simulator, IdmStopsBehindAStoppedCar) {
  auto parked = constant_track(1, AgentType::Vehicle, 100, -1.75, 0, 0);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {parked}, {1});
  IdmPlanner idm;
  auto run = simulate(s, idm, mode(SimMode::NonReactive));
  auto m = evaluate_metrics(run.log);
  EXPECT_TRUE(m.collisions.empty());
  const auto& last = run.log.ego.back();
  const double gap = (100 - 2.25) - (last.x + 4.049);
  // IDM plans to stop 1 m behind; the tracker's lag near standstill eats about half of that.
  EXPECT_GT(gap, 0.2);
  EXPECT_LT(gap, 4.0);
  EXPECT_LT(last.vx, 0.3);
}

TEST(Simulator, IdmStopsAtARedLight) {
  auto s = make_scenario(intersection(), drive_straight(-50, -1.75, 8), {}, {1, 100, 2});
  for (size_t k = 0; k < s.lights.light_ids.size(); ++k)
    if (s.lights.light_ids[k] == 7)
      for (int64_t f = 0; f < s.num_frames; ++f) s.lights.states[size_t(f) * 2 + k] = data::LightState::Red;
  IdmPlanner idm;
  auto run = simulate(s, idm, mode(SimMode::NonReactive));
  const auto& last = run.log.ego.back();
  EXPECT_LT(last.x + 4.049, -10.0 + 0.5);  // front before the connector's entry
  EXPECT_GT(last.x + 4.049, -10.0 - 4.0);
  EXPECT_LT(last.vx, 0.3);
}

TEST(Simulator, IdmTurnsLeftAlongTheRoute) {
  // IDM does not slow for curves: with a 6 m/s target it takes the turn like the expert.
  auto s = make_scenario(intersection(), left_turn_log(6.0), {}, {1, 102, 3});
  IdmPlannerParams p;
  p.idm.target_speed = 6.0;
  IdmPlanner idm(p);
  auto run = simulate(s, idm, mode(SimMode::NonReactive));
  const auto& last = run.log.ego.back();
  EXPECT_NEAR(last.x, 1.75, 0.5);
  EXPECT_GT(last.y, 10.0);
  auto m = evaluate_metrics(run.log);
  EXPECT_EQ(m[1], 1.0);
  EXPECT_EQ(m[2], 1.0);
}

TEST(Simulator, ReactiveFollowerBrakesForTheEgo) {
  // The expert waits at x = 50. Non-reactive, the logged follower runs into it; reactive, the
  // follower (IDM, target 15 m/s) stops behind it.
  auto follower = constant_track(1, AgentType::Vehicle, 20, -1.75, 0, 8);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(50, -1.75, 0), {follower}, {1});
  LogReplayPlanner planner;
  auto nr = evaluate_metrics(simulate(s, planner, mode(SimMode::NonReactive)).log);
  EXPECT_EQ(nr.collisions.size(), 1u);
  auto run = simulate(s, planner, mode(SimMode::Reactive));
  auto r = evaluate_metrics(run.log);
  EXPECT_TRUE(r.collisions.empty());
  const auto& f = final_state(run.log, 1);
  const double gap = (50 - 1.127) - (f.x + 2.25);
  EXPECT_GT(gap, 0.5);
  EXPECT_LT(std::hypot(f.vx, f.vy), 0.3);
}

TEST(Simulator, ReactiveAgentsDriveAtTheLimitAndStopAtRed) {
  // A parked car on lane 2 (east exit) starts and approaches the 15 m/s limit (free-road IDM from
  // standstill: 1 - (v / 15)^4 m/s^2 gives about 12.9 m/s after 15 s); a car approaching the
  // red light 8 on lane 4 stops before connector 103 (entry y = 10).
  auto parked = constant_track(1, AgentType::Vehicle, 30, -1.75, 0, 0);
  auto southbound = constant_track(2, AgentType::Vehicle, -1.75, 50, -M_PI / 2, 6);
  auto walker = constant_track(3, AgentType::Pedestrian, -30, -6, 0, 1.2, 0.6, 0.6);
  auto s = make_scenario(intersection(), drive_straight(-50, -1.75, 0), {parked, southbound, walker}, {1, 100, 2});
  for (int64_t f = 0; f < s.num_frames; ++f) s.lights.states[size_t(f) * 2 + 1] = data::LightState::Red;
  LogReplayPlanner planner;
  auto run = simulate(s, planner, mode(SimMode::Reactive));
  const auto& car = final_state(run.log, 1);
  EXPECT_GT(car.vx, 12.0);
  EXPECT_LT(car.vx, 15.0);
  EXPECT_NEAR(car.y, -1.75, 0.05);
  const auto& south = final_state(run.log, 2);
  EXPECT_GT(south.y - 2.25, 10.0 - 0.5);
  EXPECT_LT(std::hypot(south.vx, south.vy), 0.3);
  // Pedestrians replay the log.
  const auto& w = final_state(run.log, 3);
  EXPECT_NEAR(w.x, s.tracks[2].states[170].x, 1e-12);
}

TEST(Simulator, ReactiveAgentTakesTheTurnItsLogTakes) {
  // A car on lane 1 whose log turns left onto lane 3: its IDM path picks connector 102, not the
  // straight 101. The ego waits far behind.
  data::Track turner;
  turner.id = 5;
  turner.type = AgentType::Vehicle;
  for (const auto& e : left_turn_log(6.0)) {
    data::AgentState a;
    a.x = e.x + kCenter * std::cos(e.heading), a.y = e.y + kCenter * std::sin(e.heading), a.heading = e.heading;
    a.vx = 6 * std::cos(e.heading), a.vy = 6 * std::sin(e.heading), a.length = 4.5, a.width = 2.0, a.valid = true;
    turner.states.push_back(a);
  }
  auto s = make_scenario(intersection(), drive_straight(-59, -1.75, 0), {turner}, {1, 100, 2});
  LogReplayPlanner planner;
  auto run = simulate(s, planner, mode(SimMode::Reactive));
  const auto& car = final_state(run.log, 5);
  EXPECT_NEAR(car.x, 1.75, 0.1);
  EXPECT_GT(car.y, 10.0);
}

TEST(Simulator, SnapshotsCarryTwoSecondsOfHistory) {
  auto lead = constant_track(1, AgentType::Vehicle, 60, -1.75, 0, 4);
  auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 10), {lead}, {1});
  struct Probe : Planner {
    std::vector<data::WorldSnapshot> seen;
    std::string name() const override { return "probe"; }
    Trajectory plan(const data::WorldSnapshot& snap) override {
      seen.push_back(snap);
      return ConstantVelocityPlanner().plan(snap);
    }
  } probe;
  simulate(s, probe, mode(SimMode::Reactive));
  ASSERT_EQ(probe.seen.size(), 150u);
  const auto& first = probe.seen.front();
  EXPECT_EQ(first.frame, 20);
  ASSERT_EQ(first.ego_history.size(), size_t(data::kHistoryFrames));
  EXPECT_DOUBLE_EQ(first.ego_history.front().x, s.ego[0].x);  // the pre-roll from the log
  EXPECT_DOUBLE_EQ(first.ego().x, s.ego[20].x);
  ASSERT_EQ(first.agents.size(), 1u);
  EXPECT_EQ(first.agents[0].states.size(), size_t(data::kHistoryFrames));
  EXPECT_DOUBLE_EQ(first.agents[0].now().x, s.tracks[0].states[20].x);
  EXPECT_EQ(first.lights.size(), 2u);
  const auto& later = probe.seen[60];
  EXPECT_EQ(later.frame, 80);
  EXPECT_TRUE(later.agents[0].states.front().valid);
}

TEST(Simulator, DeterministicAndRejectsBadPlans) {
  auto grid = data::make_grid_scenario({});
  IdmPlanner a, b;
  auto r1 = simulate(grid, a, mode(SimMode::Reactive));
  auto r2 = simulate(grid, b, mode(SimMode::Reactive));
  ASSERT_EQ(r1.log.ego.size(), r2.log.ego.size());
  for (size_t k = 0; k < r1.log.ego.size(); ++k) EXPECT_EQ(r1.log.ego[k].x, r2.log.ego[k].x);
  struct Broken : Planner {
    std::string name() const override { return "broken"; }
    Trajectory plan(const data::WorldSnapshot&) override { return {{0.1}, {{NAN, 0, 0}}}; }
  } broken;
  EXPECT_THROW(simulate(grid, broken), Error);
}

TEST(Registry, BuiltinsAndOverrides) {
  auto names = planner_names();
  for (const char* n : {"log-replay", "constant-velocity", "idm"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  EXPECT_EQ(make_planner("idm", {"", {"headway=2.0"}})->name(), "idm");
  EXPECT_THROW(make_planner("idm", {"", {"headwya=2.0"}}), Error);
  EXPECT_THROW(make_planner("log-replay", {"", {"x=1"}}), Error);
  EXPECT_THROW(make_planner("nope", {}), Error);
  register_planner("custom", [](const PlannerArgs&) { return std::make_unique<ConstantVelocityPlanner>(); });
  EXPECT_EQ(make_planner("custom", {})->name(), "constant-velocity");
}

TEST(Evaluate, ResultsDoNotDependOnTheJobCountAndSummariesAddUp) {
  std::vector<data::Scenario> grids;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    data::GridScenarioSpec spec;
    spec.seed = seed;
    spec.dynamic_agents = 15;
    grids.push_back(data::make_grid_scenario(spec));
  }
  std::vector<const data::Scenario*> ptrs;
  for (const auto& g : grids) ptrs.push_back(&g);
  EvaluationOptions one, two;
  one.progress = two.progress = false;
  one.sim.mode = two.sim.mode = SimMode::Reactive;
  one.jobs = 1, two.jobs = 2;
  const auto a = evaluate_planner(ptrs, "idm", {}, one);
  const auto b = evaluate_planner(ptrs, "idm", {}, two);
  ASSERT_EQ(a.size(), 6u);
  double total = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].id, grids[i].id);
    EXPECT_EQ(a[i].metrics.score, b[i].metrics.score);
    EXPECT_EQ(a[i].metrics.ego_progress, b[i].metrics.ego_progress);
    total += a[i].metrics.score;
  }
  const Summary s = summarize(a);
  EXPECT_NEAR(s.score, 100.0 * total / 6.0, 1e-9);
  int counted = 0;
  for (const auto& t : s.types) counted += t.count;
  EXPECT_EQ(counted, 6);
  const auto j = summary_to_json(s, "idm", SimMode::Reactive);
  EXPECT_EQ(j["mode"], "r");
  EXPECT_NEAR(j["score"].get<double>(), s.score, 1e-12);
  EXPECT_TRUE(j["metrics"].contains("time_to_collision_within_bound"));
  EXPECT_EQ(j["types"].size(), s.types.size());
  // The worst result comes first.
  const auto worst = worst_results(a, 2);
  EXPECT_LE(a[worst[0]].metrics.score, a[worst[1]].metrics.score);
}

// sim::render_worst (tddm simulate --renders): the worst scenarios, worst first, re-simulated and
// drawn with their ego states; the CSV is the run's log, one row per step.
TEST(RenderWorst, WritesTheWorstScenariosPicturesAndEgoStates) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("tddm_test_render_worst_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string path = (dir / "s.h5").string();
  {
    data::ScenarioWriter w(path);
    for (int k = 0; k < 3; ++k) {
      auto s = make_scenario(straight_road(1, 1, 400, 15), drive_straight(10, -1.75, 6 + 2 * k), {}, {1});
      s.id = "straight-" + std::to_string(k);
      w.add(s);
    }
    // A left turn: constant velocity drives straight on and scores worst.
    auto t = make_scenario(intersection(), left_turn_log(6.0), {}, {1, 102, 3});
    t.id = "left-turn";
    w.add(t);
    w.close();
  }
  const data::ScenarioFile file(path);
  EvaluationOptions options;
  options.progress = false;
  const auto results = evaluate_planner(file, {0, 1, 2, 3}, "constant-velocity", {}, options);
  const auto worst = worst_results(results, 2);
  const auto svgs = render_worst(file, results, "constant-velocity", {}, options, "cv nr", (dir / "renders").string(), 2);
  ASSERT_EQ(svgs.size(), 2u);
  for (int r = 0; r < 2; ++r) {
    const std::string stem = (dir / "renders" / ((r == 0 ? "01-" : "02-") + results[worst[r]].id)).string();
    EXPECT_EQ(svgs[r], stem + ".svg");
    EXPECT_TRUE(fs::exists(stem + ".svg"));
    const std::string csv = read_text(stem + ".csv");
    const auto lines = std::count(csv.begin(), csv.end(), '\n');
    EXPECT_EQ(lines, 152) << "header + 151 simulated steps";  // frames 20 ... 170
    EXPECT_EQ(csv.rfind("step,t,x,y,heading", 0), 0u);
  }
  EXPECT_EQ(results[worst[0]].id, "left-turn");
  EXPECT_TRUE(render_worst(file, results, "constant-velocity", {}, options, "cv", (dir / "none").string(), 0).empty());
  fs::remove_all(dir);
}

TEST(ScenarioResultJson, RoundTripsEveryFieldBitForBit) {
  // Sharded evaluation under MPI exchanges results as these lines: the summary must not move.
  ScenarioResult r;
  r.index = 17, r.id = "s-17", r.type = "starting_left_turn";
  r.sim_seconds = 0.1 + 0.2, r.planner_seconds = 1.0 / 3.0;
  r.planner_counters = {{"model_proposals", 3}, {"calls", 150}};
  ScenarioMetrics& m = r.metrics;
  for (size_t i = 0; i < m.value.size(); ++i) m[i] = 1.0 / double(i + 3);
  m.score = 0.7234567891234567;
  m.collisions.push_back({42, 9, AgentType::Pedestrian, CollisionKind::ActiveLateral, true});
  m.collisions.push_back({60, 3, AgentType::Vehicle, CollisionKind::StoppedTrack, false});
  m.at_fault_collisions = 1, m.max_outside_drivable = 0.3333333333333333, m.max_outside_step = 12;
  m.worst_reverse_progress = 1e-17, m.ego_progress = 95.123456789, m.expert_progress = 101.5, m.progress_ratio = 0.93717;
  m.min_ttc = 0.8999999999999999, m.min_ttc_step = 44, m.overspeed_integral = 2.5e-3, m.comfort_violation = "jerk";
  const ScenarioResult back = result_from_json(nlohmann::json::parse(result_to_json(r).dump()));
  EXPECT_EQ(back.index, r.index);
  EXPECT_EQ(back.id, r.id);
  EXPECT_EQ(back.type, r.type);
  EXPECT_EQ(back.sim_seconds, r.sim_seconds);
  EXPECT_EQ(back.planner_seconds, r.planner_seconds);
  EXPECT_EQ(back.planner_counters, r.planner_counters);
  EXPECT_EQ(back.metrics.value, m.value);
  EXPECT_EQ(back.metrics.score, m.score);
  ASSERT_EQ(back.metrics.collisions.size(), 2u);
  EXPECT_EQ(back.metrics.collisions[0].type, AgentType::Pedestrian);
  EXPECT_EQ(back.metrics.collisions[0].kind, CollisionKind::ActiveLateral);
  EXPECT_TRUE(back.metrics.collisions[0].at_fault);
  EXPECT_EQ(back.metrics.collisions[1].track_id, 3);
  EXPECT_EQ(back.metrics.progress_ratio, m.progress_ratio);
  EXPECT_EQ(back.metrics.min_ttc, m.min_ttc);
  EXPECT_EQ(back.metrics.worst_reverse_progress, m.worst_reverse_progress);
  EXPECT_EQ(result_to_json(back).dump(), result_to_json(r).dump());
  ScenarioResult no_ttc = r;
  no_ttc.metrics.min_ttc = 1e9;  // "none within horizon" is written as null and read back as 1e9
  EXPECT_EQ(result_from_json(result_to_json(no_ttc)).metrics.min_ttc, 1e9);
}
