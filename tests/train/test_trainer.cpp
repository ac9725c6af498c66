// The training loop: overfitting a handful of samples, exact resume, thread-count independence,
// non-finite values stop the run (or are skipped and counted).
#include <omp.h>

#include <cmath>
#include <fstream>

#include "infer/model_folder.h"
#include "tests/train/train_fixture.h"
#include "train/export.h"
#include "util/error.h"
#include "util/files.h"

using namespace tddm;
using namespace tddm::test;

namespace {
std::vector<json> metrics_lines(const std::string& dir) {
  std::vector<json> out;
  std::ifstream in(dir + "/metrics.jsonl");
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) out.push_back(json::parse(line));
  return out;
}
}  // namespace

// 8 samples, 400 steps: the network can tell the samples apart from their scenes and memorize each
// future whatever the noise, so the L1 must fall to a quarter of its starting value. With t_max = 0.5
// every anchor stays visible under the noise (alpha >= 0.28), so the scores are learnable too: the
// BCE must fall to a third of its first logged value and the top-scored anchor must be the labelled
// one in at least 80% of the draws (chance is 1 in 6). Near t = 1 the anchors would be
// indistinguishable and neither could happen.
TEST(Trainer, OverfitsAHandfulOfSamples) {
  json j = tiny_run(400);
  j["data"]["train"] = {TrainData::get().few};
  j["optimizer"]["lr"] = 5e-3;
  j["optimizer"]["grad_clip"] = 0.0;
  j["diffusion"] = {{"t_max", 0.5}};
  j["log"]["every"] = 50;
  j["log"]["val_every"] = 400;
  j["log"]["checkpoint_every"] = 400;
  const std::string out = fresh_dir("overfit");
  train::Trainer t(train::train_config_from_json(j, "overfit"), run_data({TrainData::get().few}), out, false);
  const train::TrainResult r = t.run();
  const auto lines = metrics_lines(out);
  ASSERT_GE(lines.size(), 2u);
  const double first = lines.front()["train_l1"], last = lines.back()["train_l1"];
  std::printf("train L1 %.4f -> %.4f, BCE %.4f -> %.4f\n", first, last, double(lines.front()["train_bce"]),
              double(lines.back()["train_bce"]));
  EXPECT_LT(last, 0.25 * first);
  EXPECT_LT(double(lines.back()["train_bce"]), double(lines.front()["train_bce"]) / 3.0);
  EXPECT_GE(double(lines.back()["train_accuracy"]), 0.8);
  EXPECT_EQ(r.steps, 400);
}

TEST(Trainer, ResumeReproducesTheUninterruptedRunExactly) {
  const json j = tiny_run(30);
  const train::TrainConfig cfg = train::train_config_from_json(j, "resume");
  const std::string a = fresh_dir("straight"), b = fresh_dir("resumed");
  std::vector<float> weights_a, ema_a;
  {
    train::Trainer t(cfg, run_data({TrainData::get().scenes}), a, false);
    t.run();
    weights_a = t.model().params().store().values();
    ema_a = t.ema();
  }
  {
    train::Trainer t(cfg, run_data({TrainData::get().scenes}), b, false);
    EXPECT_TRUE(t.run(/*stop_after=*/13).interrupted);  // mid-way between logs and checkpoints
  }
  train::Trainer t(cfg, run_data({TrainData::get().scenes}), b, true);
  EXPECT_EQ(t.run().steps, 30);
  EXPECT_EQ(t.model().params().store().values(), weights_a);
  EXPECT_EQ(t.ema(), ema_a);
  auto la = metrics_lines(a), lb = metrics_lines(b);
  ASSERT_EQ(la.size(), lb.size());
  for (size_t i = 0; i < la.size(); ++i) {
    la[i].erase("samples_per_s"), lb[i].erase("samples_per_s");
    EXPECT_EQ(la[i].dump(), lb[i].dump()) << "metrics line " << i;
  }
}

TEST(Trainer, SameBitsWithOneAndTwoThreads) {
  const train::TrainConfig cfg = train::train_config_from_json(tiny_run(10), "threads");
  auto run = [&](int threads) {
    omp_set_num_threads(threads);
    train::Trainer t(cfg, run_data({TrainData::get().scenes}), fresh_dir("threads" + std::to_string(threads)), false);
    t.run();
    omp_set_num_threads(2);
    return t.model().params().store().values();
  };
  EXPECT_EQ(run(1), run(2));
}

TEST(Trainer, NonFiniteLossStopsNamingTheStepOrIsSkipped) {
  json j = tiny_run(4);
  {
    train::Trainer t(train::train_config_from_json(j, "nan"), run_data({TrainData::get().scenes}), fresh_dir("nan"), false);
    t.model().params().store().values()[0] = NAN;
    try {
      t.run();
      FAIL() << "expected an error";
    } catch (const Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("step 0"), std::string::npos) << m;
      EXPECT_NE(m.find("loss"), std::string::npos) << m;
    }
  }
  j["nan_policy"] = "skip";
  const std::string out = fresh_dir("nan_skip");
  train::Trainer t(train::train_config_from_json(j, "nan"), run_data({TrainData::get().scenes}), out, false);
  t.model().params().store().values()[0] = NAN;
  EXPECT_EQ(t.run().steps, 4);
  EXPECT_EQ(metrics_lines(out).back()["skipped"], 4);
}

TEST(Export, FolderHoldsTheEmaWeightsBitExactly) {
  const train::TrainConfig cfg = train::train_config_from_json(tiny_run(10), "export");
  const std::string run = fresh_dir("export_run"), folder = fresh_dir("export_folder");
  train::Trainer t(cfg, run_data({TrainData::get().scenes}), run, false);
  t.run();
  EXPECT_EQ(train::export_model_folder(run, folder), 10);
  const infer::ModelFolder f = infer::load_model_folder(folder);
  EXPECT_EQ(f.model->params().store().values(), t.ema());
  EXPECT_EQ(f.model_config.to_json(), cfg.model.to_json());
  EXPECT_EQ(f.sampler.to_json(), cfg.inference.to_json());  // every sampler key travels
  EXPECT_EQ(f.anchors.k, cfg.model.decoder.anchors);
  // Exporting again over it replaces the export's files and keeps the user's (a model card).
  write_text_atomic(folder + "/MODEL_CARD.md", "# card\n");
  EXPECT_EQ(train::export_model_folder(run, folder), 10);
  EXPECT_FALSE(std::filesystem::exists(folder + ".tmp." + std::to_string(::getpid())));
  EXPECT_EQ(read_text(folder + "/MODEL_CARD.md"), "# card\n");
  EXPECT_EQ(infer::load_model_folder(folder).model->params().store().values(), t.ema());
  // A folder that is not a model folder is never replaced (it used to be deleted whole).
  const std::string precious = fresh_dir("export_precious");
  make_dirs(precious);
  write_text_atomic(precious + "/notes.txt", "mine\n");
  try {
    train::export_model_folder(run, precious);
    FAIL() << "exported over a folder that is not a model folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is not a model folder"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read_text(precious + "/notes.txt"), "mine\n");
  EXPECT_FALSE(std::filesystem::exists(precious + "/model.safetensors"));
}

TEST(Export, KeptCheckpointsExportByStep) {
  json j = tiny_run(20);
  j["log"]["keep_every"] = 10;
  const train::TrainConfig cfg = train::train_config_from_json(j, "keep");
  const std::string run = fresh_dir("keep_run"), folder = fresh_dir("keep_folder");
  train::Trainer t(cfg, run_data({TrainData::get().scenes}), run, false);
  t.run();
  EXPECT_TRUE(std::filesystem::exists(run + "/checkpoints/step-10.h5"));
  EXPECT_TRUE(std::filesystem::exists(run + "/checkpoints/step-20.h5"));
  EXPECT_EQ(train::export_model_folder(run, folder, 10), 10);
  const json cfg_json = load_json_file(folder + "/config.json");
  EXPECT_EQ(cfg_json["format_version"], infer::kModelFolderVersion);
  EXPECT_EQ(train::export_model_folder(run, folder), 20);
  try {
    train::export_model_folder(run, folder, 15);
    FAIL() << "no error for a step that was not kept";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("step-15.h5"), std::string::npos) << e.what();
  }
}

TEST(Export, FolderOfANewerFormatIsRefusedNamingTheKey) {
  const train::TrainConfig cfg = train::train_config_from_json(tiny_run(5), "version");
  const std::string run = fresh_dir("version_run"), folder = fresh_dir("version_folder");
  train::Trainer t(cfg, run_data({TrainData::get().scenes}), run, false);
  t.run();
  train::export_model_folder(run, folder);
  json c = load_json_file(folder + "/config.json");
  c["format_version"] = infer::kModelFolderVersion + 1;
  write_text_atomic(folder + "/config.json", c.dump());
  try {
    infer::load_model_folder(folder);
    FAIL() << "a folder of a newer format loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("format_version"), std::string::npos) << e.what();
  }
}

// Fine-tuning: the run's first weights are the folder's (the EMA weights it exported), the
// optimizer starts fresh, and a model config that differs stops the run naming the key.
TEST(FineTune, InitStartsFromTheFolderWeights) {
  const train::TrainConfig base = train::train_config_from_json(tiny_run(10), "init_base");
  const std::string run = fresh_dir("init_base_run"), folder = fresh_dir("init_folder");
  train::Trainer t(base, run_data({TrainData::get().scenes}), run, false);
  t.run();
  train::export_model_folder(run, folder);
  const std::vector<float> exported = infer::load_model_folder(folder).model->params().store().values();

  json j = tiny_run(10);
  j["init"] = folder;
  const train::TrainConfig tuned = train::train_config_from_json(j, "init_tuned");
  // The constructor sets the first weights; nothing has trained yet.
  train::Trainer ft(tuned, run_data({TrainData::get().scenes}), fresh_dir("init_tuned_run"), false);
  EXPECT_EQ(ft.model().params().store().values(), exported);
  EXPECT_EQ(ft.ema(), exported);
  json fresh = j;
  fresh.erase("init");
  train::Trainer other(train::train_config_from_json(fresh, "fresh"), run_data({TrainData::get().scenes}),
                       fresh_dir("init_fresh_run"), false);
  EXPECT_NE(other.model().params().store().values(), exported);

  json wider = j;
  wider["model"]["hidden"] = 24;
  try {
    train::Trainer bad(train::train_config_from_json(wider, "wider"), run_data({TrainData::get().scenes}),
                       fresh_dir("init_bad_run"), false);
    FAIL() << "a model of another width started from the folder";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("hidden"), std::string::npos) << what;
    EXPECT_NE(what.find(folder), std::string::npos) << what;
  }

  // A model grown by the ego-state token: refused as it is, accepted with init_new_parameters, the
  // folder's tensors loaded and the token's left at their fresh values.
  json grown = j;
  grown["model"]["encoder"]["ego_state_token"] = true;
  EXPECT_THROW(train::Trainer(train::train_config_from_json(grown, "grown"), run_data({TrainData::get().scenes}),
                              fresh_dir("init_grown_bad"), false),
               Error);
  grown["init_new_parameters"] = true;
  train::Trainer g(train::train_config_from_json(grown, "grown"), run_data({TrainData::get().scenes}),
                   fresh_dir("init_grown_run"), false);
  json fresh_grown = grown;
  fresh_grown.erase("init");
  train::Trainer gf(train::train_config_from_json(fresh_grown, "fresh_grown"), run_data({TrainData::get().scenes}),
                    fresh_dir("init_grown_fresh"), false);
  const auto loaded = infer::load_model_folder(folder);
  const auto& folder_store = loaded.model->params().store();
  const auto& grown_store = g.model().params().store();
  int fresh_tensors = 0;
  for (const auto& e : grown_store.entries()) {
    const auto theirs = folder_store.find(e.name);
    const auto* mine = grown_store.values().data() + e.offset;
    const auto* untouched = gf.model().params().store().values().data() + e.offset;
    if (!theirs.valid()) {
      ++fresh_tensors;
      EXPECT_EQ(e.name.rfind("encoder.ego_state.", 0), 0u) << e.name;
      EXPECT_TRUE(std::equal(mine, mine + e.shape.numel(), untouched)) << e.name;
    } else {
      const auto* want = folder_store.values().data() + folder_store.entry(theirs).offset;
      EXPECT_TRUE(std::equal(mine, mine + e.shape.numel(), want)) << e.name;
    }
  }
  EXPECT_EQ(fresh_tensors, 4);  // fc1 and fc2, weight and bias
}
