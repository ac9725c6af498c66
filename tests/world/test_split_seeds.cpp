// The dev splits (dev, dev2: where every choice is made) share no seed with the benchmark splits,
// the demo's split, each other or any training set: a choice made on dev is never made on data it is
// later judged on.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>

#include "util/config.h"
#include "util/files.h"
#include "world/generate.h"
#include "world/split.h"

namespace fs = std::filesystem;
using tddm::json;

namespace {

const fs::path kRoot = TDDM_SOURCE_DIR;

json read_json(const fs::path& p) { return tddm::load_json_file(p.string()); }

const std::vector<std::string> kDevSplits = {"dev", "dev2"};

// Every split spec other than `except`: path -> spec.
std::map<std::string, json> other_splits(const std::string& except) {
  std::map<std::string, json> out;
  for (const fs::path& dir : {kRoot / "experiments/splits", kRoot / "configs/demo/splits"})
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".json" && e.path().stem() != except) out[e.path().string()] = read_json(e.path());
  return out;
}

// The world seeds of every training config and of tools/demo.sh (generate --seed N).
std::set<uint64_t> training_world_seeds() {
  std::set<uint64_t> seeds;
  for (const fs::path& dir : {kRoot / "configs/train", kRoot / "configs/demo"})
    for (const auto& e : fs::directory_iterator(dir)) {
      if (e.path().extension() != ".json") continue;
      const json c = read_json(e.path());
      if (!c.contains("data") || !c["data"].contains("generate")) continue;
      for (const char* k : {"seed", "val_seed"})
        if (c["data"]["generate"].contains(k)) seeds.insert(c["data"]["generate"][k].get<uint64_t>());
    }
  const std::string demo = tddm::read_text((kRoot / "tools/demo.sh").string());
  const std::regex seed_flag("generate [^\\n]*--seed ([0-9]+)");
  for (std::sregex_iterator it(demo.begin(), demo.end(), seed_flag), end; it != end; ++it)
    seeds.insert(std::stoull((*it)[1].str()));
  return seeds;
}

}  // namespace

TEST(SplitSeeds, DevIsDisjointFromEverySplitAndTrainingSet) {
  const auto worlds = training_world_seeds();
  ASSERT_GE(worlds.size(), 4u);  // at least the small, world and demo configs' seeds
  for (const std::string& name : kDevSplits) {
    const uint64_t seed = read_json(kRoot / "experiments/splits" / (name + ".json"))["seed"];
    const auto splits = other_splits(name);
    ASSERT_GE(splits.size(), 5u);  // val14, test14-random, test14-hard, holdout, demo5 (and the other dev)
    for (const auto& [path, other] : splits) EXPECT_NE(seed, other["seed"].get<uint64_t>()) << name << " shares its seed with " << path;
    EXPECT_EQ(worlds.count(seed), 0u) << name << "'s seed " << seed << " is a training world seed";
    for (const auto& [path, other] : splits)
      EXPECT_EQ(worlds.count(other["seed"].get<uint64_t>()), 0u) << path << "'s seed is a training world seed";
  }
}

TEST(SplitSeeds, DevScenarioSeedsMeetNoOtherSplits) {
  // The per-scenario seeds the split generator derives (world::split_index; five attempts
  // per pooled scenario cover every pool with room for rejections) do not meet those of any other split.
  auto derived = [](const json& spec, std::set<uint64_t>& out) {
    const int64_t attempts = 5 * spec.value("pool_per_type", int64_t(8));
    for (int64_t t = 0; t < 14; ++t)
      for (int64_t k = 0; k < attempts; ++k) out.insert(tddm::world::scenario_seed(spec["seed"], tddm::world::split_index(int(t), k)));
  };
  for (const std::string& name : kDevSplits) {
    std::set<uint64_t> dev, others;
    derived(read_json(kRoot / "experiments/splits" / (name + ".json")), dev);
    for (const auto& [path, spec] : other_splits(name)) derived(spec, others);
    for (uint64_t s : dev) EXPECT_EQ(others.count(s), 0u) << name;
  }
}
