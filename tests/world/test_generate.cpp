// Generation end to end: all 14 types generate and show their type, the same seed gives the same
// scenario whatever the thread count, routes run along connected roadblocks, the expert and the
// agents keep to lanes, and expert logs pass the simulator's checks (no contact, on the drivable
// area, comfortable).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <set>

#include "data/scenario_io.h"
#include "data/scenario_types.h"
#include "data/scene_dataset.h"
#include "sim/metrics.h"
#include "util/error.h"
#include "world/generate.h"

using namespace tddm;
using namespace tddm::world;

namespace {

constexpr uint64_t kSeed = 2024;

// One scenario per type, generated once for every test here.
const std::vector<GeneratedScenario>& one_per_type() {
  static const std::vector<GeneratedScenario> all = [] {
    std::vector<GeneratedScenario> out;
    for (int t = 0; t < int(data::kScenarioTypes.size()); ++t)
      out.push_back(generate_scenario(scenario_seed(kSeed, t), t, scenario_id(kSeed, t)));
    return out;
  }();
  return all;
}

bool same_ego(const data::Scenario& a, const data::Scenario& b) {
  if (a.ego.size() != b.ego.size()) return false;
  for (size_t f = 0; f < a.ego.size(); ++f)
    if (a.ego[f].x != b.ego[f].x || a.ego[f].y != b.ego[f].y || a.ego[f].heading != b.ego[f].heading ||
        a.ego[f].vx != b.ego[f].vx || a.ego[f].ax != b.ego[f].ax || a.ego[f].steering != b.ego[f].steering)
      return false;
  return true;
}

std::string temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("tddm-world-" + name + "-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir.string();
}

}  // namespace

TEST(Generate, EveryTypeGeneratesAndIsTagged) {
  const auto& all = one_per_type();
  ASSERT_EQ(all.size(), 14u);
  for (size_t t = 0; t < all.size(); ++t) {
    const GeneratedScenario& g = all[t];
    ASSERT_TRUE(g.ok) << data::kScenarioTypes[t] << ": " << (g.stats.reasons.empty() ? "" : g.stats.reasons.back());
    const data::Scenario& s = g.scenario;
    EXPECT_EQ(s.type, data::kScenarioTypes[t]);
    EXPECT_EQ(s.num_frames, 250);
    EXPECT_EQ(s.sim_start_frame, 20);
    EXPECT_EQ(s.sim_num_steps, 150);
    EXPECT_NO_THROW(data::validate(s));
    EXPECT_FALSE(s.route_roadblocks.empty());
    EXPECT_GT(g.stats.agents, 0) << s.type;
  }
}

TEST(Generate, SameSeedGivesTheSameScenario) {
  for (int t : {0, 5, 11}) {
    const GeneratedScenario a = generate_scenario(scenario_seed(kSeed, t), t, "a");
    const GeneratedScenario b = generate_scenario(scenario_seed(kSeed, t), t, "a");
    ASSERT_TRUE(a.ok && b.ok);
    EXPECT_TRUE(same_ego(a.scenario, b.scenario)) << data::kScenarioTypes[t];
    ASSERT_EQ(a.scenario.tracks.size(), b.scenario.tracks.size());
    for (size_t i = 0; i < a.scenario.tracks.size(); ++i)
      for (size_t f = 0; f < a.scenario.tracks[i].states.size(); f += 7)
        EXPECT_EQ(a.scenario.tracks[i].states[f].x, b.scenario.tracks[i].states[f].x);
    // A different seed gives a different world.
    const GeneratedScenario c = generate_scenario(scenario_seed(kSeed + 1, t), t, "a");
    ASSERT_TRUE(c.ok);
    EXPECT_FALSE(same_ego(a.scenario, c.scenario));
  }
}

TEST(Generate, DatasetDoesNotDependOnTheThreadCount) {
  GenerateOptions opt;
  opt.count = 5;
  opt.seed = 77;
  opt.types = parse_types({"stopping_with_lead", "changing_lane", "starting_left_turn"});
  opt.progress = false;
  std::vector<std::string> dirs;
  for (int jobs : {1, 2}) {
    opt.jobs = jobs;
    opt.out_dir = temp_dir("jobs" + std::to_string(jobs));
    const GenerateReport r = generate_dataset(opt);
    EXPECT_EQ(int64_t(r.stats.size()) + r.failed, 5);
    dirs.push_back(opt.out_dir);
  }
  data::ScenarioFile a(dirs[0] + "/scenarios.h5"), b(dirs[1] + "/scenarios.h5");
  EXPECT_EQ(a.world_version(), kWorldVersion);  // every generated file says which world made it
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.ids(), b.ids());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(same_ego(a.read(i), b.read(i))) << a.ids()[i];
  // Types follow the round-robin over --types; the scenes carry nuPlan's names, 30 per scenario.
  EXPECT_EQ(a.types()[0], "stopping_with_lead");
  EXPECT_EQ(a.types()[1], "changing_lane");
  data::SceneDataset sa(dirs[0] + "/scenes.h5"), sb(dirs[1] + "/scenes.h5");
  EXPECT_EQ(sa.size(), int64_t(a.size()) * 30);
  ASSERT_EQ(sa.size(), sb.size());
  for (const std::string& type : sa.scenario_types()) EXPECT_GE(data::scenario_type_index(type), 0) << type;
  const data::SceneSample x = sa.read(sa.size() - 1), y = sb.read(sb.size() - 1);
  EXPECT_EQ(x.lanes, y.lanes);
  EXPECT_EQ(x.ego_agent_future, y.ego_agent_future);
  for (const auto& d : dirs) std::filesystem::remove_all(d);
}

TEST(Generate, RoutesRunAlongConnectedRoadblocks) {
  for (const GeneratedScenario& g : one_per_type()) {
    const data::Scenario& s = g.scenario;
    for (size_t i = 0; i + 1 < s.route_roadblocks.size(); ++i) {
      bool linked = false;
      for (const data::Lane& l : s.map.lanes) {
        if (l.roadblock_id != s.route_roadblocks[i]) continue;
        for (int64_t succ : l.successors)
          if (s.map.find_lane(succ)->roadblock_id == s.route_roadblocks[i + 1]) linked = true;
      }
      EXPECT_TRUE(linked) << s.type << ": roadblock " << s.route_roadblocks[i] << " does not lead to " << s.route_roadblocks[i + 1];
    }
    // The ego drives along the route: its box centre lies on a route lane at every frame.
    std::set<int64_t> route(s.route_roadblocks.begin(), s.route_roadblocks.end());
    int off_route = 0;
    for (const data::EgoState& e : s.ego) {
      const data::Box b = data::ego_box(e, s.ego_geometry);
      bool on = false;
      for (int idx : s.map.lanes_containing(b.center)) on = on || route.count(s.map.lanes[idx].roadblock_id);
      off_route += !on;
    }
    EXPECT_EQ(off_route, 0) << s.type;
  }
}

TEST(Generate, ExpertAndAgentsKeepToLanes) {
  for (const GeneratedScenario& g : one_per_type()) {
    const data::Scenario& s = g.scenario;
    for (int64_t f = 0; f < s.num_frames; ++f)
      for (const data::Vec2 c : data::ego_box(s.ego[f], s.ego_geometry).corners())
        ASSERT_LT(s.map.distance_outside_drivable(c), 0.3) << s.type << " frame " << f;
    int states = 0, off_lane = 0;
    for (const data::Track& t : s.tracks) {
      if (t.type != data::AgentType::Vehicle && t.type != data::AgentType::Bicycle) continue;
      bool moves = false;
      for (const data::AgentState& a : t.states) moves = moves || (a.valid && std::hypot(a.vx, a.vy) > 0.1);
      if (!moves) continue;  // parked vehicles stand beside the lanes by design
      for (const data::AgentState& a : t.states) {
        if (!a.valid) continue;
        ++states;
        off_lane += s.map.lanes_containing({a.x, a.y}).empty();
      }
    }
    EXPECT_GT(states, 0) << s.type;
    EXPECT_EQ(off_lane, 0) << s.type << ": " << off_lane << " of " << states << " vehicle states off every lane";
  }
}

TEST(Generate, ExpertLogsPassTheSimulatorChecks) {
  for (const GeneratedScenario& g : one_per_type()) {
    const data::Scenario& s = g.scenario;
    const sim::ScenarioMetrics m = sim::score_log(s);
    EXPECT_TRUE(m.collisions.empty()) << s.type;
    for (int i = 0; i < 4; ++i) EXPECT_EQ(m.value[i], 1.0) << s.type << ": " << sim::kMetricNames[i];
    EXPECT_EQ(m.value[7], 1.0) << s.type << ": " << m.comfort_violation;
    EXPECT_EQ(expert_log_problem(s), "") << s.type;
  }
}

TEST(Generate, LaneObjectsStayShort) {
  for (const GeneratedScenario& g : one_per_type())
    for (const data::Lane& l : g.scenario.map.lanes) EXPECT_LE(data::polyline_length(l.centerline), 55.0) << g.scenario.type << " lane " << l.id;
}

TEST(Generate, UnknownTypeIsNamed) {
  try {
    parse_types({"stopping_with_lead", "flying"});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("'flying'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(parse_types({"all"}).size(), 14u);
}
