// The C interface (include/tddm/tddm.h, libtddm): it plans what the engine plans, bit for bit, and
// bad input comes back as a status with the CLI's one-line message.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "data/scene_dataset.h"
#include "infer/planner.h"
#include "tddm/tddm.h"
#include "world/generate.h"
#include "data/features.h"
#include "data/scenario_types.h"

namespace fs = std::filesystem;
using namespace tddm;

namespace {
const std::string kModel = (fs::path(TDDM_SOURCE_DIR) / "models" / "tddm-world").string();
}

TEST(CApi, PlansWhatTheEnginePlansBitForBit) {
  const world::GeneratedScenario g = world::generate_scenario(13013, data::scenario_type_index("changing_lane"), "capi");
  ASSERT_TRUE(g.ok);
  const data::SceneSample sample = data::scene_from_log(g.scenario, 40);
  infer::TddmPlanner engine(kModel);
  const infer::PlanOutput want = engine.plan_sample(sample);

  tddm_planner* planner = nullptr;
  ASSERT_EQ(tddm_planner_create(kModel.c_str(), nullptr, 0, &planner), TDDM_OK) << tddm_last_error();
  tddm_scene* scene = nullptr;
  ASSERT_EQ(tddm_scene_create(&scene), TDDM_OK);
  for (const data::SceneKey& k : data::scene_keys()) {
    std::vector<float> v(data::elements(k));
    if (k.is_bool)
      for (size_t i = 0; i < v.size(); ++i) v[i] = float((sample.*k.sample_bools)[i]);
    else
      v = sample.*k.sample_floats;
    ASSERT_EQ(tddm_scene_key_elements(k.name), v.size());
    ASSERT_EQ(tddm_scene_set(scene, k.name, v.data(), v.size()), TDDM_OK) << tddm_last_error();
  }
  tddm_plan plan;
  ASSERT_EQ(tddm_plan_scene(planner, scene, &plan), TDDM_OK) << tddm_last_error();
  for (int t = 0; t < TDDM_PLAN_POINTS; ++t) {
    EXPECT_EQ(plan.poses[t][0], want.plan[t].x) << t;
    EXPECT_EQ(plan.poses[t][1], want.plan[t].y) << t;
    EXPECT_EQ(plan.poses[t][2], want.plan[t].heading) << t;
  }
  EXPECT_EQ(plan.paths, int(want.kept_anchor.size()));
  EXPECT_EQ(plan.kept_anchor[0], want.kept_anchor[0]);
  EXPECT_DOUBLE_EQ(plan.kept_probability, want.proposal_probability[0]);
  tddm_scene_destroy(scene);
  tddm_planner_destroy(planner);
}

TEST(CApi, OverridesReachTheSampler) {
  const char* overrides[] = {"inference.steps=3"};
  tddm_planner* planner = nullptr;
  ASSERT_EQ(tddm_planner_create(kModel.c_str(), overrides, 1, &planner), TDDM_OK) << tddm_last_error();
  tddm_planner_destroy(planner);
  const char* bad[] = {"inference.stpes=3"};
  EXPECT_EQ(tddm_planner_create(kModel.c_str(), bad, 1, &planner), TDDM_ERROR);
  EXPECT_NE(std::string(tddm_last_error()).find("unknown key 'stpes'"), std::string::npos) << tddm_last_error();
}

TEST(CApi, BadInputIsAStatusWithTheMessage) {
  tddm_planner* planner = nullptr;
  EXPECT_EQ(tddm_planner_create("/no/such/model", nullptr, 0, &planner), TDDM_ERROR);
  EXPECT_NE(std::string(tddm_last_error()).find("/no/such/model"), std::string::npos) << tddm_last_error();
  EXPECT_EQ(tddm_planner_create(nullptr, nullptr, 0, &planner), TDDM_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tddm_last_error()).find("model_dir is NULL"), std::string::npos);

  tddm_scene* scene = nullptr;
  ASSERT_EQ(tddm_scene_create(&scene), TDDM_OK);
  std::vector<float> lanes(70 * 20 * 12, 0.0f);
  EXPECT_EQ(tddm_scene_set(scene, "lanes", lanes.data(), 10), TDDM_ERROR);
  EXPECT_NE(std::string(tddm_last_error()).find("'lanes' has 16800 values, got 10"), std::string::npos) << tddm_last_error();
  EXPECT_EQ(tddm_scene_set(scene, "lane", lanes.data(), lanes.size()), TDDM_ERROR);
  EXPECT_NE(std::string(tddm_last_error()).find("unknown key 'lane'"), std::string::npos);
  lanes[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(tddm_scene_set(scene, "lanes", lanes.data(), lanes.size()), TDDM_ERROR);
  EXPECT_NE(std::string(tddm_last_error()).find("not finite"), std::string::npos);
  EXPECT_EQ(tddm_scene_key_elements("nope"), 0u);
  EXPECT_EQ(tddm_set_threads(0), TDDM_ERROR);

  tddm_scenes* scenes = nullptr;
  EXPECT_EQ(tddm_scenes_open("/no/such/scenes.h5", &scenes), TDDM_ERROR);
  EXPECT_NE(std::string(tddm_last_error()).find("/no/such/scenes.h5"), std::string::npos);
  EXPECT_EQ(tddm_plan_scene(nullptr, scene, nullptr), TDDM_INVALID_ARGUMENT);
  tddm_scene_destroy(scene);
  EXPECT_EQ(tddm_set_threads(1), TDDM_OK);
  EXPECT_STREQ(tddm_last_error(), "");  // a call that succeeds clears the message
}
