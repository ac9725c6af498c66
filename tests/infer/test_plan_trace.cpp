// tddm plan --trace: the file the PyTorch round trip replays holds the model's inputs at the schema's
// shapes, the noise and anchors at [paths | M, T, 4], and every sampler call, matching the plan.
#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

#include "data/features.h"
#include "data/scenario_types.h"
#include "infer/plan_trace.h"
#include "util/h5.h"
#include "world/generate.h"

namespace fs = std::filesystem;
using namespace tddm;

TEST(PlanTrace, HoldsTheInputsNoiseAndEveryCallOfThePlan) {
  infer::TddmPlanner planner((fs::path(TDDM_SOURCE_DIR) / "models" / "tddm-world").string());
  const world::GeneratedScenario g = world::generate_scenario(13013, data::scenario_type_index("changing_lane"), "trace");
  ASSERT_TRUE(g.ok);
  const data::SceneSample sample = data::scene_from_log(g.scenario, 40);
  const infer::PlanOutput p = planner.plan_sample(sample);
  const std::string path = (fs::temp_directory_path() / cat("tddm_test_trace_", ::getpid(), ".h5")).string();
  infer::write_plan_trace(planner, sample, p, path);
  ASSERT_FALSE(fs::exists(cat(path, ".tmp.", ::getpid())));  // renamed onto its final name

  const h5::File f = h5::File::open_read(path);
  const h5::Location root = f.root();
  const auto& cfg = planner.folder().model_config;
  const hsize_t M = hsize_t(cfg.decoder.anchors), T = hsize_t(cfg.future), paths = hsize_t(p.trace.paths);
  const h5::Group scene = h5::Group::open(root, "scene");
  EXPECT_EQ(h5::list(scene.loc()).size(), 7u);
  for (const std::string& key : h5::list(scene.loc())) {
    const data::SceneKey* k = data::find_scene_key(key);
    ASSERT_NE(k, nullptr) << key;
    h5::Dims expected = {1};
    expected.insert(expected.end(), k->shape.begin(), k->shape.end());
    EXPECT_EQ(h5::shape(scene.loc(), key), expected) << key;
  }
  EXPECT_EQ(h5::shape(root, "anchors"), (h5::Dims{M, T, 4}));
  EXPECT_EQ(h5::shape(root, "noise"), (h5::Dims{paths, M, T, 4}));
  const std::vector<int64_t> kept = h5::read<int64_t>(root, "kept_anchor");
  ASSERT_EQ(kept.size(), p.kept_anchor.size());
  for (size_t i = 0; i < kept.size(); ++i) EXPECT_EQ(kept[i], p.kept_anchor[i]);
  EXPECT_EQ(h5::read<float>(root, "final"), p.trace.final_traj);
  ASSERT_EQ(h5::attr_int(root, "calls"), int64_t(p.trace.calls.size()));
  ASSERT_GT(p.trace.calls.size(), 0u);
  const h5::Group calls = h5::Group::open(root, "calls");
  for (size_t i = 0; i < p.trace.calls.size(); ++i) {
    const h5::Group c = h5::Group::open(calls.loc(), std::to_string(i));
    EXPECT_EQ(h5::read<float>(c.loc(), "x0"), p.trace.calls[i].x0) << "call " << i;
    EXPECT_EQ(h5::read<float>(c.loc(), "logits"), p.trace.calls[i].logits) << "call " << i;
  }
  EXPECT_EQ(json::parse(h5::attr_string(root, "sampler")), planner.folder().sampler.to_json());
  fs::remove(path);
}
