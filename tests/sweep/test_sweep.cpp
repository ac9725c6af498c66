#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "../train/train_fixture.h"
#include "infer/planner.h"
#include "sweep/sweep.h"
#include "util/files.h"

using namespace tddm;
using namespace tddm::sweep;
namespace fs = std::filesystem;

namespace {

// A 5-scenario file for the closed loop, generated once per test binary.
const std::string& five_scenarios() {
  static const std::string path = [] {
    const std::string dir = test::fresh_dir("sweep_eval");
    world::GenerateOptions g;
    g.out_dir = dir;
    g.count = 5;
    g.seed = 23;
    g.progress = false;
    world::generate_dataset(g);
    return dir + "/scenarios.h5";
  }();
  return path;
}

// The fixture's tiny run as a config file (its own stats and anchors, so nothing is built).
std::string tiny_config(const std::string& dir, int64_t steps) {
  json j = test::tiny_run(steps);
  j["data"]["stats"] = test::TrainData::get().stats;
  j["data"]["anchors"] = test::TrainData::get().anchors;
  make_dirs(dir);
  write_text_atomic(dir + "/base.json", j.dump(2));
  return dir + "/base.json";
}

SweepOptions options(const std::string& dir, int64_t steps) {
  SweepOptions o;
  o.base_config = tiny_config(dir, steps);
  o.eval = {five_scenarios()};
  o.out = dir + "/sweep";
  o.jobs = 2;
  o.progress = false;
  return o;
}

size_t run_folders(const std::string& out) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(out + "/runs")) n += e.is_directory();
  return n;
}

struct Registered {
  Registered() { infer::register_tddm_planner(); }
} registered;

}  // namespace

TEST(SweepGrid, CellsAreTheProductWithTheLastGridFastest) {
  const Grid a = parse_grid("model.decoder.segments=1,4"), b = parse_grid("inference.cfg_scale=1.0,1.5,2.0");
  ASSERT_EQ(b.values.size(), 3u);
  const auto cells = make_cells("base.json", {}, {a, b});
  ASSERT_EQ(cells.size(), 6u);
  EXPECT_EQ(cells[0].name, "model.decoder.segments=1,inference.cfg_scale=1.0");
  EXPECT_EQ(cells[1].name, "model.decoder.segments=1,inference.cfg_scale=1.5");
  EXPECT_EQ(cells[3].name, "model.decoder.segments=4,inference.cfg_scale=1.0");
  EXPECT_EQ(cells[4].training_overrides(), std::vector<std::string>{"model.decoder.segments=4"});
  EXPECT_EQ(cells[4].sampler_overrides(), std::vector<std::string>{"inference.cfg_scale=1.5"});
  // JSON lists stay whole; presets are cells of their own with the grids over each.
  EXPECT_EQ(parse_grid("x=[0,1],[2]").values, (std::vector<std::string>{"[0,1]", "[2]"}));
  const auto presets = make_cells("", {"configs/ablation/id1.json", "configs/ablation/id6.json"}, {b});
  ASSERT_EQ(presets.size(), 6u);
  EXPECT_EQ(presets[3].name, "id6,inference.cfg_scale=1.0");
  EXPECT_THROW(parse_grid("novalues"), Error);
  EXPECT_THROW(parse_grid("k=1,,2"), Error);
}

TEST(SweepGrid, TrainingHashIgnoresWhatCannotChangeTheWeights) {
  const json a = {{"seed", 1}, {"out", "runs/a"}, {"threads", 1}, {"inference", {{"cfg_scale", 1.0}}}, {"steps", 10}};
  json b = a;
  b["out"] = "elsewhere", b["threads"] = 2, b["inference"]["cfg_scale"] = 2.0;
  EXPECT_EQ(training_hash(a), training_hash(b));
  b["seed"] = 2;
  EXPECT_NE(training_hash(a), training_hash(b));
}

TEST(SweepLedger, ATornLastLineIsSkippedAndABrokenMiddleLineIsAnError) {
  const std::string dir = test::fresh_dir("ledger");
  make_dirs(dir);
  append_ledger(dir + "/l.jsonl", {{"cell", "a"}});
  append_ledger(dir + "/l.jsonl", {{"cell", "b"}});
  { std::ofstream(dir + "/l.jsonl", std::ios::app) << "{\"cell\": \"c"; }
  const auto lines = read_ledger(dir + "/l.jsonl");
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_EQ(lines[1]["cell"], "b");
  { std::ofstream(dir + "/l.jsonl", std::ios::app) << "\n{\"cell\": \"d\"}\n"; }
  EXPECT_THROW(read_ledger(dir + "/l.jsonl"), Error);
}

// The CI check: a two-cell sweep over a sampler-only key trains once, has both cells in
// results.md, and a rerun repeats nothing.
TEST(Sweep, SamplerOnlyCellsShareOneTrainingAndARerunRepeatsNothing) {
  const std::string dir = test::fresh_dir("sweep_cfg");
  SweepOptions o = options(dir, 6);
  o.grids = {parse_grid("inference.cfg_scale=1.0,1.5")};
  ASSERT_EQ(run_sweep(o), 2);
  EXPECT_EQ(run_folders(o.out), 1u);
  const auto ledger = read_ledger(o.out + "/ledger.jsonl");
  ASSERT_EQ(ledger.size(), 2u);
  EXPECT_EQ(ledger[0]["config_hash"], ledger[1]["config_hash"]);
  EXPECT_TRUE(ledger[0]["trained"].get<bool>());
  EXPECT_FALSE(ledger[1]["trained"].get<bool>());
  EXPECT_NE(ledger[0]["eval_key"], ledger[1]["eval_key"]);
  ASSERT_EQ(ledger[0]["evals"].size(), 1u);  // one target, named after the file's folder
  const json& e = ledger[0]["evals"].begin().value()["nr"];
  EXPECT_EQ(e["scenarios"], 5);
  EXPECT_EQ(e["scenario_scores"].size(), 5u);
  const std::string md = read_text(o.out + "/results.md");
  EXPECT_NE(md.find("| inference.cfg_scale=1.0 | 1 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| inference.cfg_scale=1.5 | 1 |"), std::string::npos) << md;
  EXPECT_TRUE(file_exists(o.out + "/plot.svg"));
  EXPECT_EQ(run_sweep(o), 0);
  EXPECT_EQ(read_ledger(o.out + "/ledger.jsonl").size(), 2u);
}

// A sweep killed inside a training continues that training from its checkpoint; finished cells are
// never repeated, and a second seed is a training of its own.
TEST(Sweep, AKilledTrainingResumesAndFinishedCellsStayDone) {
  const std::string dir = test::fresh_dir("sweep_kill");
  SweepOptions o = options(dir, 10);
  o.grids = {parse_grid("optimizer.lr=0.001,0.002")};
  o.stop_after_steps = 4;
  EXPECT_EQ(run_sweep(o), 0);  // the first training stops at step 4 with its checkpoint
  EXPECT_EQ(run_folders(o.out), 1u);
  o.stop_after_steps = 0;
  o.only_cell = 0;
  ASSERT_EQ(run_sweep(o), 1);
  const auto first = read_ledger(o.out + "/ledger.jsonl");
  ASSERT_EQ(first.size(), 1u);
  EXPECT_TRUE(first[0]["resumed"].get<bool>());
  EXPECT_EQ(first[0]["steps"], 10);
  o.only_cell = -1;
  o.seeds = 2;
  EXPECT_EQ(run_sweep(o), 3);  // cell 1 seed 0, and both cells' second seed
  EXPECT_EQ(run_folders(o.out), 4u);
  EXPECT_EQ(run_sweep(o), 0);
  const std::string md = read_text(o.out + "/results.md");
  EXPECT_NE(md.find("| optimizer.lr=0.002 | 2 |"), std::string::npos) << md;
  EXPECT_NE(md.find("(2 seeds)"), std::string::npos) << md;  // the paired difference against the first cell
}
