// Staged runs (train/stages.h): one config with "stages" gives the bits of its stages run by hand
// (train, export, train --init), resumes across stage boundaries exactly, names a bad stage key, and
// lets a stage grow the model only as fine-tuning does.
#include <filesystem>
#include <fstream>

#include "infer/model_folder.h"
#include "tests/train/train_fixture.h"
#include "train/export.h"
#include "train/stages.h"
#include "util/error.h"
#include "util/files.h"

using namespace tddm;
using namespace tddm::test;

namespace {

// The tiny run over the fixture's statistics and anchors (a staged run prepares its own files).
json tiny_fixed(int64_t steps) {
  json j = tiny_run(steps);
  j["data"]["stats"] = TrainData::get().stats;
  j["data"]["anchors"] = TrainData::get().anchors;
  return j;
}

// Stage 1: the base as it is (12 steps); stage 2: a warm restart at a lower rate on another seed.
const json kSecondStage = {{"optimizer", {{"lr", 8e-4}, {"warmup_steps", 2}}}, {"steps", 8}, {"seed", 9}};

json two_stage() {
  json j = tiny_fixed(12);
  j["stages"] = {json::object(), kSecondStage};
  return j;
}

std::vector<float> folder_weights(const std::string& folder) {
  return infer::load_model_folder(folder).model->params().store().values();
}

std::string metrics_without_speed(const std::string& path) {
  std::ifstream in(path);
  std::string line, out;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    json l = json::parse(line);
    l.erase("samples_per_s");
    out += l.dump() + "\n";
  }
  return out;
}

std::string error_of(const json& j) {
  try {
    train::train_config_from_json(j, "staged.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Stages, OneConfigGivesTheBitsOfItsStagesRunByHand) {
  const std::string staged = fresh_dir("staged");
  const train::TrainResult r = train::train_run(train::train_config_from_json(two_stage(), "staged"), staged, false);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(r.steps, 12 + 8);
  const std::string exported = fresh_dir("staged_export");
  EXPECT_EQ(train::export_model_folder(staged, exported), 8);  // the last stage's model

  // By hand: train stage 1, export it, fine-tune from the folder with the second stage's keys.
  const std::string first = fresh_dir("hand_1"), first_model = fresh_dir("hand_1_model"), second = fresh_dir("hand_2");
  train::train_run(train::train_config_from_json(tiny_fixed(12), "hand 1"), first, false);
  train::export_model_folder(first, first_model);
  json j = tiny_fixed(12);
  merge_into(j, kSecondStage);
  j["init"] = first_model;
  train::train_run(train::train_config_from_json(j, "hand 2"), second, false);
  const std::string second_model = fresh_dir("hand_2_model");
  train::export_model_folder(second, second_model);

  EXPECT_EQ(folder_weights(staged + "/stage-1/model"), folder_weights(first_model));
  EXPECT_EQ(folder_weights(exported), folder_weights(second_model));
  EXPECT_EQ(metrics_without_speed(staged + "/stage-2/metrics.jsonl"), metrics_without_speed(second + "/metrics.jsonl"));
  // The stage really restarted: its weights moved away from stage 1's, and its schedule is its own.
  EXPECT_NE(folder_weights(exported), folder_weights(first_model));
  EXPECT_EQ(load_json_file(staged + "/stage-2/config.json").at("optimizer").at("lr").get<double>(), 8e-4);
}

// Killed mid stage 1, then mid stage 2 (the second session crosses the boundary), then finished: the
// same weights and metrics as the uninterrupted run.
TEST(Stages, ResumeAcrossTheStageBoundaryIsExact) {
  const train::TrainConfig cfg = train::train_config_from_json(two_stage(), "staged");
  const std::string straight = fresh_dir("staged_straight"), resumed = fresh_dir("staged_resumed");
  train::train_run(cfg, straight, false);
  EXPECT_TRUE(train::train_run(cfg, resumed, false, 7).interrupted);
  EXPECT_FALSE(file_exists(resumed + "/stage-1/model/config.json"));
  EXPECT_TRUE(train::run_started(resumed));
  EXPECT_TRUE(train::train_run(cfg, resumed, true, 7).interrupted);  // 5 steps of stage 1, 2 of stage 2
  EXPECT_TRUE(file_exists(resumed + "/stage-1/model/config.json"));
  EXPECT_FALSE(file_exists(resumed + "/stage-2/model/config.json"));
  const train::TrainResult r = train::train_run(cfg, resumed, true);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(r.steps, 20);
  for (const char* stage : {"/stage-1", "/stage-2"}) {
    EXPECT_EQ(folder_weights(resumed + stage + "/model"), folder_weights(straight + stage + "/model")) << stage;
    EXPECT_EQ(metrics_without_speed(resumed + stage + "/metrics.jsonl"),
              metrics_without_speed(straight + stage + "/metrics.jsonl"))
        << stage;
  }
}

// A fresh run in a folder that held an earlier staged run starts every stage over: a later --resume
// must not take the earlier run's stage 2 for this run's.
TEST(Stages, AFreshRunClearsAnEarlierRunsStages) {
  const train::TrainConfig cfg = train::train_config_from_json(two_stage(), "staged");
  const std::string dir = fresh_dir("staged_again"), reference = fresh_dir("staged_reference");
  train::train_run(cfg, reference, false);
  json other = two_stage();
  other["stages"][1]["seed"] = 10;
  train::train_run(train::train_config_from_json(other, "other"), dir, false);
  EXPECT_TRUE(train::train_run(cfg, dir, false, 3).interrupted);
  EXPECT_FALSE(std::filesystem::exists(dir + "/stage-2"));
  train::train_run(cfg, dir, true);
  EXPECT_EQ(folder_weights(dir + "/stage-2/model"), folder_weights(reference + "/stage-2/model"));
}

TEST(Stages, ABadStageIsNamed) {
  json j = two_stage();
  j["stages"][1]["optimizer"]["lrr"] = 1e-3;
  std::string e = error_of(j);
  EXPECT_NE(e.find("stages[1]"), std::string::npos) << e;
  EXPECT_NE(e.find("lrr"), std::string::npos) << e;

  j = two_stage();
  j["stages"][1]["steps"] = -1;
  e = error_of(j);
  EXPECT_NE(e.find("stages[1]"), std::string::npos) << e;
  EXPECT_NE(e.find("steps"), std::string::npos) << e;

  for (const char* key : {"init", "out"}) {
    j = two_stage();
    j["stages"][0][key] = "x";
    e = error_of(j);
    EXPECT_NE(e.find("stages[0]"), std::string::npos) << e;
    EXPECT_NE(e.find(std::string("'") + key + "'"), std::string::npos) << e;
  }
  j = two_stage();
  j["stages"] = json::array({kSecondStage});  // not {x}: a one-element brace list of a json is a copy under clang
  EXPECT_NE(error_of(j).find("one stage"), std::string::npos);
  j["stages"] = {json::object(), 3};
  EXPECT_NE(error_of(j).find("stages[1]"), std::string::npos);
  j["stages"] = "no";
  EXPECT_NE(error_of(j).find("'stages'"), std::string::npos);
}

// A stage may change the model when it grows it (init_new_parameters): an input rule switched on
// after a first stage (the route pose), or an ego-state token added. Checked before anything trains.
TEST(Stages, AStageMayGrowTheModelAndIsCheckedBeforeTraining) {
  json j = two_stage();
  j["stages"][1]["model"] = {{"encoder", {{"ego_state_token", true}}}};
  const std::string refused = fresh_dir("staged_grow_refused");
  try {
    train::train_run(train::train_config_from_json(j, "grow"), refused, false);
    FAIL() << "a stage changed the model without init_new_parameters";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("stages[1]"), std::string::npos) << what;
    EXPECT_NE(what.find("ego_state_token"), std::string::npos) << what;
  }
  EXPECT_FALSE(std::filesystem::exists(refused + "/stage-1/checkpoint.h5"));  // refused before training

  j["stages"][1]["init_new_parameters"] = true;
  const std::string grown = fresh_dir("staged_grow");
  const train::TrainResult r = train::train_run(train::train_config_from_json(j, "grow"), grown, false);
  EXPECT_EQ(r.steps, 20);
  const auto first = infer::load_model_folder(grown + "/stage-1/model");
  const auto second = infer::load_model_folder(grown + "/stage-2/model");
  EXPECT_GT(second.model->params().store().numel(), first.model->params().store().numel());

  json narrower = two_stage();
  narrower["stages"][1]["model"] = {{"hidden", 8}};
  narrower["stages"][1]["init_new_parameters"] = true;
  try {
    train::train_run(train::train_config_from_json(narrower, "narrower"), fresh_dir("staged_narrower"), false);
    FAIL() << "a stage of another width started from the stage before";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("of another shape"), std::string::npos) << e.what();
  }
}

// init_only picks what stage 1 loads; a later stage continues the whole model of the one before
// (unless it names its own init_only), while freeze carries over to every stage.
TEST(Stages, InitOnlyIsStageOnesAndFreezeCarriesOver) {
  json j = two_stage();
  j["init"] = "some/model";
  j["init_only"] = {"encoder."};
  j["freeze"] = {"encoder."};
  const train::TrainConfig base = train::train_config_from_json(j, "partial");
  const train::TrainConfig first = train::stage_config(base, "out", 1), second = train::stage_config(base, "out", 2);
  EXPECT_EQ(first.init, "some/model");
  EXPECT_EQ(first.init_only, std::vector<std::string>{"encoder."});
  EXPECT_EQ(second.init, train::stage_dir("out", 1) + "/model");
  EXPECT_TRUE(second.init_only.empty());
  EXPECT_EQ(second.freeze, std::vector<std::string>{"encoder."});
  j["stages"][1]["init_only"] = {"decoder."};
  EXPECT_EQ(train::stage_config(train::train_config_from_json(j, "partial"), "out", 2).init_only,
            std::vector<std::string>{"decoder."});
}
