// The model folders committed under models/ load and plan: each one's check.json names a generated
// scene (scenario seed, type, frame) and the plan the folder gave for it when it was committed, so a
// change that breaks loading or moves the plan (a new op, a refactor of the sampler, a changed
// feature builder) fails here instead of silently changing the shipped model's scores.
// To record check.json for a new folder: TDDM_RECORD_CHECK=1 test_shipped_model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "data/features.h"
#include "data/scenario_types.h"
#include "infer/planner.h"
#include "util/files.h"
#include "world/generate.h"

namespace fs = std::filesystem;
using namespace tddm;

namespace {

const fs::path kModels = fs::path(TDDM_SOURCE_DIR) / "models";

struct Check {
  uint64_t seed = 0;
  std::string type;
  int64_t frame = 0;
};

data::SceneSample scene_of(const Check& c) {
  const int type = data::scenario_type_index(c.type);
  EXPECT_GE(type, 0) << c.type;
  const world::GeneratedScenario g = world::generate_scenario(c.seed, type, "check");
  EXPECT_TRUE(g.ok);
  return data::scene_from_log(g.scenario, c.frame);
}

json plan_json(const std::vector<data::Pose>& plan) {
  json j = json::array();
  for (int t : {9, 19, 39, 79}) j.push_back({{"t", 0.1 * (t + 1)}, {"x", plan[t].x}, {"y", plan[t].y}, {"heading", plan[t].heading}});
  return j;
}

}  // namespace

TEST(ShippedModels, EveryFolderLoadsAndPlansItsCheckSceneAsCommitted) {
  // The README and the demo point at models/tddm-world: it must be there.
  ASSERT_TRUE(fs::exists(kModels / "tddm-world" / "config.json")) << "models/tddm-world is missing";
  int checked = 0;
  for (const auto& e : fs::directory_iterator(kModels)) {
    if (!fs::is_directory(e.path())) continue;
    const std::string dir = e.path().string();
    const fs::path check_path = e.path() / "check.json";
    const bool record = std::getenv("TDDM_RECORD_CHECK") != nullptr;
    ASSERT_TRUE(record || fs::exists(check_path)) << check_path << " missing (record it with TDDM_RECORD_CHECK=1)";
    json check = record && !fs::exists(check_path)
                     ? json{{"scenario_seed", 13013}, {"type", "starting_right_turn"}, {"frame", 40}}
                     : load_json_file(check_path.string());
    const Check c{check["scenario_seed"].get<uint64_t>(), check["type"].get<std::string>(), check["frame"].get<int64_t>()};
    infer::TddmPlanner planner(dir);
    const infer::PlanOutput out = planner.plan_sample(scene_of(c));
    ASSERT_EQ(out.plan.size(), 80u);
    for (const auto& p : out.plan) ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.heading));
    if (record) {
      check["plan"] = plan_json(out.plan);
      write_text_atomic(check_path.string(), check.dump(2) + "\n");
      continue;
    }
    const json got = plan_json(out.plan);
    for (size_t k = 0; k < got.size(); ++k) {
      const json& want = check["plan"][k];
      // Centimetres: other compilers and vector widths round differently, but a changed model,
      // sampler or feature builder moves the plan by far more.
      EXPECT_NEAR(got[k]["x"].get<double>(), want["x"].get<double>(), 0.02) << dir << " at t = " << want["t"];
      EXPECT_NEAR(got[k]["y"].get<double>(), want["y"].get<double>(), 0.02) << dir << " at t = " << want["t"];
      EXPECT_NEAR(got[k]["heading"].get<double>(), want["heading"].get<double>(), 2e-3) << dir << " at t = " << want["t"];
    }
    ++checked;
  }
  if (std::getenv("TDDM_RECORD_CHECK") == nullptr) {
    EXPECT_GE(checked, 1);
  }
}

// encoder.ego_state_min_speed is applied on the way into the model at inference, as in training:
// with it (5 m/s here), an ego rolling at 4 m/s plans exactly as one standing still; without it the
// shipped model (which reads its speed) plans differently.
TEST(ShippedModels, SlowEgoStateIsHiddenAtInferenceWhenTheModelSaysSo) {
  const fs::path src = kModels / "tddm-world";
  const fs::path dir = fs::temp_directory_path() / ("tddm_test_rules_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::copy(src, dir, fs::copy_options::recursive);
  json cfg = load_json_file((dir / "config.json").string());
  cfg["model"]["encoder"]["ego_state_min_speed"] = 5.0;
  write_text_atomic((dir / "config.json").string(), cfg.dump(2));

  data::SceneSample rolling = scene_of({13013, "starting_right_turn", 40}), standing = rolling;
  std::fill(rolling.ego_current_state.begin() + 4, rolling.ego_current_state.begin() + 10, 0.0f);
  std::fill(standing.ego_current_state.begin() + 4, standing.ego_current_state.begin() + 10, 0.0f);
  rolling.ego_current_state[4] = 4.0f, rolling.ego_current_state[6] = 0.3f;

  auto end_x = [](infer::TddmPlanner& p, const data::SceneSample& s) { return p.plan_sample(s).plan[79].x; };
  infer::TddmPlanner with_rule(dir.string()), without(src.string());
  EXPECT_EQ(end_x(with_rule, rolling), end_x(with_rule, standing));
  // Without the rule the speed moves the plan: by decimetres, far beyond rounding (0.84 m at 8 s for
  // model RPCL, 1 m or more for the models before it).
  EXPECT_GT(std::abs(end_x(without, rolling) - end_x(without, standing)), 0.5);
  fs::remove_all(dir);
}
