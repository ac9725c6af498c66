// infer::evaluate_open_loop (what `tddm evaluate` prints and the model cards cite): the same table
// for any job count, samples 0, every, 2 every, ... and the expert's own future scoring zero.
#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

#include "data/features.h"
#include "data/scene_dataset.h"
#include "data/scenario_types.h"
#include "infer/open_loop.h"
#include "world/generate.h"

namespace fs = std::filesystem;
using namespace tddm;

namespace {

const std::string kModel = std::string(TDDM_SOURCE_DIR) + "/models/tddm-world";

// Seven samples of two generated scenarios, written as a scenes file.
std::string write_scenes(const fs::path& dir) {
  fs::create_directories(dir);
  const std::string path = (dir / "scenes.h5").string();
  data::SceneDatasetWriter w(path);
  for (const char* type : {"following_lane_with_lead", "starting_left_turn"}) {
    const world::GeneratedScenario g = world::generate_scenario(world::scenario_seed(99, 1), data::scenario_type_index(type), type);
    EXPECT_TRUE(g.ok) << type;
    for (int64_t frame : {20, 30, 40, 50}) {
      if (std::string(type) == "starting_left_turn" && frame == 50) continue;
      w.add(data::scene_from_log(g.scenario, frame));
    }
  }
  w.close();
  return path;
}

}  // namespace

TEST(OpenLoop, SameTableForAnyJobCountAndEveryKthSample) {
  const fs::path dir = fs::temp_directory_path() / ("tddm_test_open_loop_" + std::to_string(::getpid()));
  const std::string scenes = write_scenes(dir);
  infer::OpenLoopOptions opt;
  opt.every = 2;
  opt.jobs = 1;
  const infer::OpenLoopRun one = infer::evaluate_open_loop(kModel, scenes, opt);
  opt.jobs = 2;
  const infer::OpenLoopRun two = infer::evaluate_open_loop(kModel, scenes, opt);
  // Bit for bit at one job count; across job counts the plans agree to micrometres (one job's planner
  // runs its ops on every core, whose sums round differently in the last bits) and the reference rows exactly.
  EXPECT_EQ(two.table.to_json().dump(), infer::evaluate_open_loop(kModel, scenes, opt).table.to_json().dump());
  EXPECT_NEAR(one.table.rows.at("tddm").at("all").ade8, two.table.rows.at("tddm").at("all").ade8, 1e-4);
  EXPECT_EQ(one.table.to_json()["constant-velocity"].dump(), two.table.to_json()["constant-velocity"].dump());
  EXPECT_EQ(one.table.to_json()["expert-nearest-anchor"].dump(), two.table.to_json()["expert-nearest-anchor"].dump());
  ASSERT_EQ(one.evaluated, 4);  // samples 0, 2, 4, 6 of 7
  ASSERT_EQ(one.samples.size(), 4u);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(one.samples[i].index, int64_t(2 * i));
  const auto& rows = one.table.rows;
  EXPECT_EQ(rows.at("tddm").at("all").count, 4);
  EXPECT_EQ(rows.at("tddm").at("following_lane_with_lead").count, 2);
  EXPECT_EQ(rows.at("tddm").at("starting_left_turn").count, 2);
  // max_samples cuts the file before the stride: samples 0 and 2 of the first 3.
  opt.max_samples = 3;
  EXPECT_EQ(infer::evaluate_open_loop(kModel, scenes, opt).evaluated, 2);
  // Per scenario instead of per type: one column per scenario id.
  opt.max_samples = 0, opt.by_scenario = true;
  const infer::OpenLoopRun by_id = infer::evaluate_open_loop(kModel, scenes, opt);
  EXPECT_EQ(by_id.table.rows.at("tddm").count("following_lane_with_lead"), 1u);  // the scenario ids are the type names here
  EXPECT_EQ(by_id.table.rows.at("tddm").at("all").ade8, two.table.rows.at("tddm").at("all").ade8);
  fs::remove_all(dir);
}

TEST(OpenLoop, TheExpertsOwnFutureScoresZeroAndConstantVelocityDoesNot) {
  const world::GeneratedScenario g = world::generate_scenario(world::scenario_seed(99, 2), data::scenario_type_index("starting_left_turn"), "t");
  ASSERT_TRUE(g.ok);
  const data::SceneSample s = data::scene_from_log(g.scenario, 30);
  const infer::OpenLoopMetrics e = infer::score_plan(infer::expert_future(s), s);
  EXPECT_EQ(e.count, 1);
  EXPECT_NEAR(e.ade8, 0.0, 1e-6);
  EXPECT_NEAR(e.fde8, 0.0, 1e-6);
  EXPECT_EQ(e.miss, 0.0);
  const infer::OpenLoopMetrics cv = infer::score_plan(infer::constant_velocity_plan(s), s);
  EXPECT_GT(cv.fde8, 2.0);  // a left turn is not a straight line
  EXPECT_EQ(cv.miss, 1.0);
}

TEST(OpenLoop, AnUnreadableScenesFileNamesItself) {
  try {
    infer::evaluate_open_loop(kModel, "/nonexistent/scenes.h5", {});
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scenes.h5"), std::string::npos) << e.what();
  }
}
