// The shipped model's recipe: configs/train/world_path.json is the nine hand-run configs of RPCL's path
// (models/tddm-world/MODEL_CARD.md) as one staged file, and 'end_step' cuts a schedule exactly where
// `--stop-after` cut stage 1 by hand.
#include <filesystem>

#include "infer/model_folder.h"
#include "tests/train/train_fixture.h"
#include "train/export.h"
#include "train/init.h"
#include "train/stages.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::test;

namespace {

const std::string kRoot = TDDM_SOURCE_DIR;

// The keys a stage may set apart from the hand run it stands for: where it runs and on how many
// threads (the bits do not depend on either), how often it logs, the wall-clock limit the hand runs
// never reached, and its start, which the stage chain gives (each stage from the one before's export).
json comparable(json j) {
  for (const char* key : {"out", "init", "threads", "time_limit_s", "log", "stages"}) j.erase(key);
  return j;
}

json resolved_stage(const train::TrainConfig& staged, size_t k) {
  return train::stage_config(staged, "runs/world-path", k).resolved;
}

std::vector<float> folder_weights(const std::string& folder) {
  return infer::load_model_folder(folder).model->params().store().values();
}

}  // namespace

TEST(Recipe, WorldPathStagesAreTheShippedModelsHandRunStages) {
  const train::TrainConfig staged = train::load_train_config(kRoot + "/configs/train/world_path.json", {});
  const std::vector<std::string> by_hand = {"world_dp_stats", "world_turns", "world_state", "world_speed",
                                            "world_slow_hidden", "world_route_pose", "world_route_pose_lateral",
                                            "world_rp_lanes"};
  ASSERT_EQ(staged.stages.size(), by_hand.size());
  int64_t steps = 0;
  for (size_t k = 1; k <= by_hand.size(); ++k) {
    json ours = comparable(resolved_stage(staged, k));
    json theirs = comparable(train::load_train_config(kRoot + "/configs/train/" + by_hand[k - 1] + ".json", {}).resolved);
    if (k == 1) {
      // Stage 1 generated its scenes by hand through data.generate; the recipe names the same files
      // (`tddm generate` writes them, models/tddm-world/MODEL_CARD.md), and was cut by --stop-after.
      EXPECT_EQ(ours["data"]["train"], json({"cache/world/world-200-5000/scenes.h5"}));
      EXPECT_EQ(ours["data"]["val"], json({"cache/world/world-201-140/scenes.h5"}));
      EXPECT_EQ(ours["end_step"], 5628);
      for (const char* key : {"train", "val", "generate", "cache"}) ours["data"].erase(key), theirs["data"].erase(key);
      ours.erase("end_step"), theirs.erase("end_step");
    }
    EXPECT_EQ(train::first_difference(ours, theirs, ""), "") << "stage " << k << " against " << by_hand[k - 1];
    steps += k == 1 ? 5628 : ours["steps"].get<int64_t>();
  }
  EXPECT_EQ(steps, 23878);  // the model card's total
}

TEST(Recipe, EndStepCutsTheScheduleWhereStopAfterDoes) {
  json cut = tiny_run(12);
  cut["data"]["stats"] = TrainData::get().stats;
  cut["data"]["anchors"] = TrainData::get().anchors;
  const std::string by_hand = fresh_dir("cut_by_hand"), by_key = fresh_dir("cut_by_key");
  const train::TrainResult a = train::train_run(train::train_config_from_json(cut, "by_hand"), by_hand, false, 7);
  EXPECT_TRUE(a.interrupted);
  cut["end_step"] = 7;
  const train::TrainResult b = train::train_run(train::train_config_from_json(cut, "by_key"), by_key, false);
  EXPECT_FALSE(b.interrupted);
  EXPECT_EQ(a.steps, 7);
  EXPECT_EQ(b.steps, 7);
  const std::string ma = fresh_dir("cut_by_hand_model"), mb = fresh_dir("cut_by_key_model");
  train::export_model_folder(by_hand, ma);
  train::export_model_folder(by_key, mb);
  EXPECT_EQ(folder_weights(ma), folder_weights(mb));  // the same learning rates, step for step

  cut["end_step"] = 13;  // beyond the schedule's 12 steps
  try {
    train::train_config_from_json(cut, "late.json");
    FAIL() << "end_step beyond steps accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("late.json: key 'end_step'"), std::string::npos) << e.what();
  }
}

TEST(Recipe, PlannedSamplesCountEveryStageToItsEnd) {
  const train::TrainConfig path = train::load_train_config(kRoot + "/configs/train/world_path.json", {});
  EXPECT_EQ(train::planned_samples(path), 23878 * 64);  // 1.53 M samples: the model card's figure
  json epochs = tiny_run(12);
  epochs.erase("steps");
  epochs["epochs"] = 2.0;
  EXPECT_EQ(train::planned_samples(train::train_config_from_json(epochs, "epochs.json")), 0);
  json staged = tiny_run(12);
  staged["batch_size"] = 4;
  staged["end_step"] = 5;
  staged["stages"] = {json::object(), {{"steps", 8}, {"end_step", 0}}};
  EXPECT_EQ(train::planned_samples(train::train_config_from_json(staged, "staged.json")), (5 + 8) * 4);
}
