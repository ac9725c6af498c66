// nuplan-devkit's metric fixtures (tests/data/nuplan_fixtures/): every fixture is one test. Those
// whose metric can be computed without nuPlan's map are compared as the devkit's own test compares
// them (each statistic within atol 1e-2, time series at 2 decimals); the others are listed in
// kNotReproduced with the reason, and their test checks that reason (the metric reads the map, the
// map decides the result, or the fixture's expectation does not come from its scene).
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <functional>

#include "sim/metrics.h"
#include "sim/nuplan_fixture.h"
#include "tests/error_of.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::sim;

namespace {

const std::string kDir = TDDM_SOURCE_DIR "/tests/data/nuplan_fixtures/json";

enum class Why { ReadsMap, MapDecides, NotFromScene };

struct NotReproduced {
  const char* fixture;  // <metric>/<case>
  Why why;
  const char* reason;
};

// Every fixture that is not reproduced, by design.
const NotReproduced kNotReproduced[] = {
    {"drivable_area_compliance/drivable_area_violation", Why::ReadsMap, "drivable-area layer and the lanes of the ego's corners"},
    {"drivable_area_compliance/no_drivable_area_violation", Why::ReadsMap, "drivable-area layer and the lanes of the ego's corners"},
    {"drivable_area_compliance/small_drivable_area_violation", Why::ReadsMap, "drivable-area layer and the lanes of the ego's corners"},
    {"driving_direction_compliance/ego_does_not_drive_backward", Why::ReadsMap, "progress along the baselines of the ego's lanes"},
    {"driving_direction_compliance/ego_drives_backward", Why::ReadsMap, "progress along the baselines of the ego's lanes"},
    {"driving_direction_compliance/ego_slightly_drives_backward", Why::ReadsMap, "progress along the baselines of the ego's lanes"},
    {"ego_is_making_progress/ego_is_making_progress", Why::ReadsMap, "progress along the expert route's lane baselines"},
    {"ego_lane_change/ego_lane_change", Why::ReadsMap, "the lanes holding the ego's corners"},
    {"ego_progress_along_expert_route/ego_drives_backward", Why::ReadsMap, "the expert route's lane baselines"},
    {"ego_progress_along_expert_route/ego_no_progress_along_expert_route", Why::ReadsMap, "the expert route's lane baselines"},
    {"ego_progress_along_expert_route/ego_no_route", Why::ReadsMap, "the expert route's lane baselines"},
    {"ego_progress_along_expert_route/ego_progress_along_expert_route", Why::ReadsMap, "the expert route's lane baselines"},
    {"speed_limit_compliance/no_speed_limit_violation", Why::ReadsMap, "the speed limits of the ego's lanes"},
    {"speed_limit_compliance/speed_limit_violation", Why::ReadsMap, "the speed limits of the ego's lanes"},
    {"no_ego_at_fault_collision/active_lateral_collision", Why::MapDecides,
     "a lateral collision is at fault only if the ego is between lanes, which the map's lanes decide"},
    {"no_ego_at_fault_collision/multiple_collisions", Why::MapDecides,
     "one of its three collisions is lateral (at fault only if the ego is between lanes)"},
    {"ego_is_comfortable/ego_is_comfortable", Why::NotFromScene,
     "the devkit test never computes the six bound metrics it combines, so each keeps its initial "
     "within_bound_status False and the expected false is that, not the scene's; the scene is comfortable"},
};

const NotReproduced* not_reproduced(const std::string& name) {
  for (const auto& n : kNotReproduced)
    if (name == n.fixture) return &n;
  return nullptr;
}

std::vector<std::string> fixture_names() {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(kDir))
    if (e.path().extension() == ".json")
      out.push_back(std::filesystem::relative(e.path(), kDir).replace_extension("").generic_string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string path_of(const std::string& name) { return kDir + "/" + name + ".json"; }

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += "\n  " + l;
  return out;
}

class Fixture : public ::testing::TestWithParam<std::string> {};

TEST_P(Fixture, MatchesTheDevkitOrIsListed) {
  const nuplan::Fixture f = nuplan::read_fixture(path_of(GetParam()));
  const NotReproduced* listed = not_reproduced(GetParam());
  if (!listed) {
    const auto results = nuplan::compute(f);
    const auto mismatches = nuplan::compare(f, results);
    EXPECT_TRUE(mismatches.empty()) << GetParam() << ":" << joined(mismatches) << "\n  computed " << nuplan::results_to_json(f, results);
    return;
  }
  switch (listed->why) {
    case Why::ReadsMap:
      EXPECT_NE(test::error_of([&] { nuplan::compute(f); }).find("reads nuPlan's map"), std::string::npos);
      break;
    case Why::MapDecides: {
      EXPECT_NE(test::error_of([&] { nuplan::compute(f); }).find("depends on nuPlan's map"), std::string::npos);
      // Classification is the map's business only for lateral contacts: as the devkit test asserts,
      // an ego between lanes makes every collision here at fault, one in a lane all but the lateral.
      const auto between = nuplan::compute(f, {true, false}), in_lane = nuplan::compute(f, {false, false});
      EXPECT_GT(between[0].statistics[1].value, in_lane[0].statistics[1].value);
      break;
    }
    case Why::NotFromScene: {
      // Computed from the scene it is comfortable, and our simulator's comfort check agrees.
      const auto results = nuplan::compute(f);
      EXPECT_EQ(results[0].statistics[0].value, 1.0);
      EXPECT_EQ(comfort_violation(f.ego, 1.0, MetricParams{}), "");
      EXPECT_FALSE(nuplan::compare(f, results).empty());  // if the fixture changes, revisit the listing
      break;
    }
  }
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

INSTANTIATE_TEST_SUITE_P(NuplanDevkit, Fixture, ::testing::ValuesIn(fixture_names()), test_name);

TEST(NuplanFixtures, ListingMatchesTheFiles) {
  const auto names = fixture_names();
  EXPECT_EQ(names.size(), 44u);  // all of the devkit's metric fixtures at the pinned commit
  for (const auto& n : kNotReproduced)
    EXPECT_NE(std::find(names.begin(), names.end(), n.fixture), names.end()) << n.fixture << " is listed but has no file";
  size_t reproduced = 0;
  for (const auto& n : names) reproduced += not_reproduced(n) ? 0 : 1;
  EXPECT_EQ(reproduced, 27u);
  // Each folder is a metric of the table, and only the listed map readers are marked as such.
  for (const auto& n : names) {
    const std::string folder = n.substr(0, n.find('/'));
    const nuplan::MetricInfo& info = nuplan::metric_info(folder, n);
    const NotReproduced* listed = not_reproduced(n);
    EXPECT_EQ(!info.needs_map.empty(), listed && listed->why == Why::ReadsMap) << n;
  }
}

// Our simulator's comfort check (comfort_violation) against the devkit's bound metrics: with only the
// fixture's bound active, it passes exactly where the fixture's BOOLEAN does.
TEST(NuplanFixtures, OurComfortCheckAgreesWithTheBoundMetrics) {
  struct Case {
    const char* fixture;
    std::function<void(MetricParams&)> bound;
  };
  const double inf = 1e300;
  auto open = [inf] {
    MetricParams p;
    p.min_lon_accel = -inf, p.max_lon_accel = inf, p.max_lat_accel = inf, p.max_jerk = inf, p.max_lon_jerk = inf;
    p.max_yaw_rate = inf, p.max_yaw_accel = inf;
    return p;
  };
  const Case cases[] = {
      {"ego_jerk/ego_jerk", [](MetricParams& p) { p.max_jerk = 7.0; }},
      {"ego_lat_acceleration/ego_lat_acceleration", [](MetricParams& p) { p.max_lat_accel = 10.0; }},
      {"ego_lon_acceleration/ego_lon_acceleration", [](MetricParams& p) { p.min_lon_accel = 0.0, p.max_lon_accel = 10.0; }},
      {"ego_lon_jerk/ego_lon_jerk", [](MetricParams& p) { p.max_lon_jerk = 8.0; }},
      {"ego_yaw_rate/ego_yaw_rate", [](MetricParams& p) { p.max_yaw_rate = 5.0; }},
      {"ego_yaw_acceleration/ego_yaw_acceleration", [](MetricParams& p) { p.max_yaw_accel = 3.0; }},
  };
  for (const Case& c : cases) {
    const nuplan::Fixture f = nuplan::read_fixture(path_of(c.fixture));
    MetricParams p = open();
    c.bound(p);
    const bool expected = f.expected[0]["statistics"].back()[1].get<bool>();
    EXPECT_EQ(comfort_violation(f.ego, 1.0, p).empty(), expected) << c.fixture;
  }
}

TEST(NuplanFixtures, OutputHasTheFixtureLayout) {
  const nuplan::Fixture f = nuplan::read_fixture(path_of("time_to_collision_within_bound/ego_stopped"));
  EXPECT_EQ(nuplan::results_to_json(f, nuplan::compute(f)),
            R"({"statistics": [["MIN", Infinity], ["BOOLEAN", true]], "time_series": {"time_stamps": [1000000], "values": [Infinity]}})");
  const nuplan::Fixture list = nuplan::read_fixture(path_of("planner_miss_rate_within_bound/high_miss_rate"));
  EXPECT_EQ(nuplan::results_to_json(list, nuplan::compute(list)),
            R"([{"statistics": [["RATIO", 1.0], ["RATIO", 1.0], ["RATIO", 1.0], ["BOOLEAN", false]]}])");
}

// numpy 1.23's 'closest_observation': index 0.9 n - 1.5, at a whole odd index the upper neighbour.
TEST(NuplanFixtures, P90IsNumpysClosestObservation) {
  EXPECT_EQ(nuplan::p90_closest_observation({5, 1, 4, 2, 3}), 5);  // index 3.0 -> 4
  EXPECT_EQ(nuplan::p90_closest_observation({0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11}), 10);  // 9.3 -> 10
  EXPECT_EQ(nuplan::p90_closest_observation({7}), 7);
}

// scipy's even window: the fit through samples i - 3 ... i + 4 evaluated at i + 0.5, exact for a
// quadratic; the first and last 4 samples come from the end windows at the samples themselves.
TEST(NuplanFixtures, EvenWindowIsHalfASampleOffCentre) {
  std::vector<double> x;
  for (int i = 0; i < 12; ++i) x.push_back(double(i * i));
  const auto y = nuplan::scipy_savgol(x, 8, 2, 0, 1.0);
  for (int i = 0; i < 12; ++i) {
    const double at = (i >= 4 && i < 8) ? i + 0.5 : i;
    EXPECT_NEAR(y[size_t(i)], at * at, 1e-9) << i;
  }
}

// ---- bad fixtures: one line naming the file and the key ----

std::string write_fixture(const std::string& name, const std::string& text) {
  const std::string dir = ::testing::TempDir() + "/nuplan_fixture_test/ego_mean_speed";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name + ".json";
  std::ofstream(path) << text;
  return path;
}

const char* kEgo = R"("ego": {"pose": [0, 0, 0], "velocity": [1, 0], "acceleration": [0, 0], "time_us": 0})";

TEST(NuplanFixtures, BadFixtureNamesFileAndKey) {
  struct Case {
    std::string name, text, key;
  };
  const Case cases[] = {
      {"no_expected", cat("{", kEgo, R"(, "world": {}})"), "key 'expected' is missing"},
      {"bad_pose", R"({"ego": {"pose": [0, "a", 0], "velocity": [1, 0], "acceleration": [0, 0], "time_us": 0}, "world": {}, "expected": {"statistics": []}})",
       "key 'ego.pose[1]' must be a number"},
      {"short_velocity", R"({"ego": {"pose": [0, 0, 0], "velocity": [1], "acceleration": [0, 0], "time_us": 0}, "world": {}, "expected": {"statistics": []}})",
       "key 'ego.velocity' must hold 2 values"},
      {"no_speed", cat("{", kEgo, R"(, "world": {"vehicles": [{"id": 1, "box": {"pose": [0, 0, 0]}}]}, "expected": {"statistics": []}})"),
       "key 'world.vehicles[0].speed' is missing"},
      {"bad_time", R"({"ego": {"pose": [0, 0, 0], "velocity": [1, 0], "acceleration": [0, 0], "time_us": "x"}, "world": {}, "expected": {"statistics": []}})",
       "key 'ego.time_us' must be an integer"},
      {"bad_statistic", cat("{", kEgo, R"(, "world": {}, "expected": {"statistics": [[1, 2]]}})"), "key 'expected.statistics[0][0]'"},
      {"unpaired", cat("{", kEgo, R"(, "world": {}, "ego_future_states": [], "world_future_states": [{}], "expected": {"statistics": []}})"),
       "key 'world_future_states' holds 1 states"},
      {"not_json", "{\"ego\": ", "not valid JSON"},
  };
  for (const Case& c : cases) {
    const std::string path = write_fixture(c.name, c.text);
    const std::string error = test::error_of([&] { nuplan::read_fixture(path); });
    EXPECT_EQ(error.rfind(path + ": ", 0), 0u) << c.name << ": " << error;
    EXPECT_NE(error.find(c.key), std::string::npos) << c.name << ": " << error;
    EXPECT_EQ(error.find('\n'), std::string::npos) << c.name;
  }
  // A fixture of a metric that reads its parameters: a missing one is named too.
  const nuplan::Fixture f = nuplan::read_fixture(path_of("time_to_collision_within_bound/ego_stopped"), "time_to_collision_within_bound");
  nuplan::Fixture no_params = f;
  no_params.metric_parameters.erase("time_horizon");
  EXPECT_NE(test::error_of([&] { nuplan::compute(no_params); }).find("key 'metric_parameters.time_horizon' is missing"), std::string::npos);
  nuplan::Fixture unknown = f;
  unknown.metric = "no_such_metric";
  EXPECT_NE(test::error_of([&] { nuplan::compute(unknown); }).find("unknown devkit metric 'no_such_metric'"), std::string::npos);
}

}  // namespace
