#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>

#include "data/scene_dataset.h"
#include "data/stats.h"
#include "tests/error_of.h"
#include "util/error.h"
#include "util/files.h"

using namespace tddm;
using namespace tddm::data;

using tddm::test::error_of;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("tddm_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

}  // namespace

TEST(Stats, DiffusionPlannerPreset) {
  NormStats s = NormStats::diffusion_planner();
  EXPECT_EQ(s.keys.at("lanes").mean[0], 10.0f);
  EXPECT_EQ(s.keys.at("lanes").std[7], 20.0f);
  EXPECT_EQ(s.keys.at("lanes").std[8], 1.0f);
  EXPECT_EQ(s.keys.at("neighbor_agents_past").std[10], 1.0f);
  EXPECT_EQ(s.keys.at("ego_current_state").std[4], 20.0f);
  EXPECT_EQ(s.keys.at("ego_current_state").std[8], 1.0f);
  EXPECT_EQ(s.keys.at("static_objects").std[5], 20.0f);
  EXPECT_EQ(s.keys.at("static_objects").std[6], 1.0f);
  EXPECT_EQ(s.keys.at("route_lanes_speed_limit").std[0], 20.0f);
  EXPECT_EQ(s.trajectory.mean, (std::vector<float>{10, 0, 0, 0}));
  EXPECT_EQ(s.trajectory.std, (std::vector<float>{20, 20, 1, 1}));
}

TEST(Stats, NormalizeKeepsPaddingZero) {
  NormStats st = NormStats::diffusion_planner();
  SceneSample s = SceneSample::zeros();
  // Lane 0, point 0: x 30, y 4, dx 1, left (0, 2), green light.
  float* p = s.lanes.data();
  p[0] = 30, p[1] = 4, p[2] = 1, p[5] = 2, p[8] = 1;
  s.lanes_speed_limit[0] = 10;
  st.normalize(s);
  EXPECT_FLOAT_EQ(p[0], 1.0f);    // (30 - 10) / 20
  EXPECT_FLOAT_EQ(p[1], 0.2f);    // 4 / 20
  EXPECT_FLOAT_EQ(p[2], 0.05f);
  EXPECT_FLOAT_EQ(p[5], 0.1f);
  EXPECT_FLOAT_EQ(p[8], 1.0f);
  EXPECT_FLOAT_EQ(s.lanes_speed_limit[0], 0.5f);
  for (size_t i = kLaneCols; i < s.lanes.size(); ++i) ASSERT_EQ(s.lanes[i], 0.0f) << i;  // padding: not -0.5
  EXPECT_EQ(s.lanes_speed_limit[1], 0.0f);
  for (float v : s.neighbor_agents_past) ASSERT_EQ(v, 0.0f);
}

TEST(Stats, TrajectoryRuleRoundTrips) {
  NormStats st = NormStats::identity();
  st.trajectory = {{4, 0, 0, 0}, {8, 8, 1, 1}};
  const float xyh[6] = {12, -4, 0.5f, 4, 0, -3.0f};
  float n[8], back[6];
  st.normalize_trajectory(xyh, 2, n);
  EXPECT_FLOAT_EQ(n[0], 1.0f);
  EXPECT_FLOAT_EQ(n[1], -0.5f);
  EXPECT_FLOAT_EQ(n[2], std::cos(0.5f));
  EXPECT_FLOAT_EQ(n[3], std::sin(0.5f));
  EXPECT_FLOAT_EQ(n[4], 0.0f);
  st.denormalize_trajectory(n, 2, back);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(back[i], xyh[i], 1e-5) << i;
}

TEST(Stats, JsonRoundTripAndBadFiles) {
  const std::string path = temp_path("stats.json");
  NormStats s = NormStats::diffusion_planner();
  s.keys["lanes"].std[3] = 7.5f;
  s.save(path);
  NormStats r = NormStats::load(path);
  EXPECT_EQ(r.keys.at("lanes").std[3], 7.5f);
  EXPECT_EQ(r.source, "diffusion_planner");
  json j = s.to_json();
  auto bad = [&](const std::function<void(json&)>& edit) {
    json k = j;
    edit(k);
    write_text_atomic(path, k.dump());
    return error_of([&] { NormStats::load(path); });
  };
  std::string err = bad([](json& k) { k["keys"]["lanes"]["std"][2] = 0; });
  EXPECT_NE(err.find(path), std::string::npos) << err;
  EXPECT_NE(err.find("keys.lanes'.std"), std::string::npos) << err;
  err = bad([](json& k) { k["keys"]["lanes"]["mean"].erase(0); });
  EXPECT_NE(err.find("list of 12 numbers"), std::string::npos) << err;
  err = bad([](json& k) { k["keys"].erase("static_objects"); });
  EXPECT_NE(err.find("'keys.static_objects' missing"), std::string::npos) << err;
  err = bad([](json& k) { k["extra"] = 1; });
  EXPECT_NE(err.find("unknown key 'extra'"), std::string::npos) << err;
  err = bad([](json& k) { k["keys"]["lanez"] = k["keys"]["lanes"]; });
  EXPECT_NE(err.find("'keys.lanez' is not a normalized key"), std::string::npos) << err;
  EXPECT_NE(err.find(path), std::string::npos) << err;  // found by fuzz_model_folder: it named no file
  err = bad([](json& k) { k["num_samples"] = "many"; });  // a wrong JSON type: named, not nlohmann's bare text
  EXPECT_NE(err.find(path), std::string::npos) << err;
  { std::ofstream(path) << "{not json"; }
  EXPECT_NE(error_of([&] { NormStats::load(path); }).find("not valid JSON"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(Stats, ComputedOverContinuousColumnsIgnoringPadding) {
  const std::string path = temp_path("stats_data.h5");
  {
    SceneWriteOptions o;
    o.chunk_samples = 2;  // 3 samples in 2 chunks
    SceneDatasetWriter w(path, o);
    for (int i = 0; i < 3; ++i) {
      SceneSample s = SceneSample::zeros();
      s.scenario_id = "s", s.scenario_type = "t", s.frame_index = i;
      s.ego_current_state = {0, 0, 1, 0, float(2 * i), 0, 0, 0, 0, 0};  // vx 0, 2, 4
      if (i < 2) s.lanes_speed_limit[0] = 10.0f + 10.0f * i;  // 10, 20; sample 2 has none
      // One agent row per sample at x = 1, 2, 3 (the rest is padding); heading 0; a vehicle.
      float* a = s.neighbor_agents_past.data();
      a[0] = float(i + 1), a[2] = 1, a[6] = 2, a[7] = 4, a[8] = 1;
      for (int t = 0; t < kFuture; ++t) s.ego_agent_future[3 * t] = float(1 + 2 * i);  // x = 1, 3, 5
      w.add(s);
    }
    w.close();
  }
  NormStats st = compute_stats({path});
  EXPECT_EQ(st.num_samples, 3);
  EXPECT_NEAR(st.keys["lanes_speed_limit"].mean[0], 15, 1e-5);
  EXPECT_NEAR(st.keys["lanes_speed_limit"].std[0], 5, 1e-5);
  EXPECT_NEAR(st.keys["ego_current_state"].mean[4], 2, 1e-5);
  EXPECT_NEAR(st.keys["ego_current_state"].std[4], std::sqrt(8.0 / 3), 1e-5);
  EXPECT_EQ(st.keys["ego_current_state"].std[0], 1.0f);  // x is 0 in every sample: constant -> 1
  EXPECT_EQ(st.keys["ego_current_state"].mean[2], 0.0f);  // cos: not continuous, kept at 0 / 1
  EXPECT_NEAR(st.keys["neighbor_agents_past"].mean[0], 2, 1e-5);
  EXPECT_NEAR(st.keys["neighbor_agents_past"].std[0], std::sqrt(2.0 / 3), 1e-5);
  EXPECT_NEAR(st.keys["neighbor_agents_past"].mean[7], 4, 1e-5);
  EXPECT_EQ(st.keys["neighbor_agents_past"].std[7], 1.0f);  // constant length
  EXPECT_EQ(st.keys["neighbor_agents_past"].mean[8], 0.0f);  // one-hot
  EXPECT_EQ(st.keys["lanes"].mean[0], 0.0f);  // only padding: defaults
  EXPECT_NEAR(st.trajectory.mean[0], 3, 1e-5);
  EXPECT_NEAR(st.trajectory.std[0], std::sqrt(8.0 / 3), 1e-5);
  EXPECT_EQ(st.trajectory.mean[1], 0.0f);
  EXPECT_EQ(st.trajectory.std[1], st.trajectory.std[0]);
  EXPECT_EQ(st.trajectory.std[2], 1.0f);
  NormStats first_two = compute_stats({path}, 2);
  EXPECT_EQ(first_two.num_samples, 2);
  EXPECT_NEAR(first_two.trajectory.mean[0], 2, 1e-5);
  std::filesystem::remove(path);
}
