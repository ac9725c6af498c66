// world/split.h: a split spec is read with errors that name the key, and build_split regenerates the
// same scenarios whatever the job count, keeping per type the lowest PDM-Closed scores of the pool.
#include <gtest/gtest.h>

#include <filesystem>
#include <unistd.h>

#include "data/scenario_io.h"
#include "util/config.h"
#include "util/files.h"
#include "world/split.h"

namespace fs = std::filesystem;
using tddm::json;

namespace {

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("tddm_test_split_" + std::to_string(::getpid()));
  TempDir() { fs::remove_all(path), fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

fs::path write_spec(const fs::path& dir, const json& spec) {
  const fs::path p = dir / "spec.json";
  tddm::write_text_atomic(p.string(), spec.dump());
  return p;
}

json tiny_spec() {
  return {{"name", "tiny"}, {"seed", 4242}, {"per_type", 2}, {"pool_per_type", 2}, {"selection", "all"},
          {"types", {"following_lane_with_lead", "stopping_with_lead"}}};
}

std::string error_of(const fs::path& spec) {
  try {
    tddm::world::read_split_spec(spec.string());
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Split, SpecErrorsNameTheFileAndKey) {
  TempDir tmp;
  json s = tiny_spec();
  s["seed"] = 0;
  EXPECT_NE(error_of(write_spec(tmp.path, s)).find("'seed'"), std::string::npos);
  s = tiny_spec(), s["selection"] = "hardest";
  EXPECT_NE(error_of(write_spec(tmp.path, s)).find("'selection'"), std::string::npos);
  s = tiny_spec(), s["pool_per_type"] = 3;  // "all" keeps the whole pool
  EXPECT_NE(error_of(write_spec(tmp.path, s)).find("pool_per_type"), std::string::npos);
  s = tiny_spec(), s["per_tipe"] = 2;  // misspelt key
  const std::string e = error_of(write_spec(tmp.path, s));
  EXPECT_NE(e.find("per_tipe"), std::string::npos) << e;
  EXPECT_NE(e.find("spec.json"), std::string::npos) << e;
  s = tiny_spec(), s["types"] = {"following_lane"};
  EXPECT_NE(error_of(write_spec(tmp.path, s)), "");
}

TEST(Split, SameScenariosForAnyJobCount) {
  TempDir tmp;
  const fs::path spec_path = write_spec(tmp.path, tiny_spec());
  const tddm::world::SplitSpec spec = tddm::world::read_split_spec(spec_path.string());
  ASSERT_EQ(spec.types.size(), 2u);
  const json one = tddm::world::build_split(spec, spec_path.string(), (tmp.path / "one").string(), 1);
  const json two = tddm::world::build_split(spec, spec_path.string(), (tmp.path / "two").string(), 2);
  EXPECT_EQ(one["scenarios"], two["scenarios"]);
  ASSERT_EQ(one["scenarios"].size(), 4u);
  EXPECT_EQ(one["scenarios"][0]["type"], "following_lane_with_lead");
  EXPECT_EQ(one["scenarios"][3]["type"], "stopping_with_lead");
  EXPECT_FALSE(fs::exists(tmp.path / "one" / "pool.h5"));  // the pool is removed
  const tddm::data::ScenarioFile a((tmp.path / "one" / "scenarios.h5").string()), b((tmp.path / "two" / "scenarios.h5").string());
  EXPECT_EQ(a.ids(), b.ids());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a.ids()[i], one["scenarios"][i]["id"].get<std::string>());
  EXPECT_EQ(tddm::load_json_file((tmp.path / "one" / "split.json").string())["scenarios"], one["scenarios"]);
}

TEST(Split, HardSelectionKeepsTheLowestPdmClosedScoresPerType) {
  TempDir tmp;
  json s = tiny_spec();
  s["per_type"] = 1, s["pool_per_type"] = 3, s["selection"] = "lowest_pdm_closed_nr";
  const fs::path spec_path = write_spec(tmp.path, s);
  const json m = tddm::world::build_split(tddm::world::read_split_spec(spec_path.string()), spec_path.string(),
                                          (tmp.path / "hard").string(), 2);
  ASSERT_EQ(m["scenarios"].size(), 2u);
  ASSERT_EQ(m["pool"].size(), 6u);
  // Pool entries are in type order (3 of each); the kept one of each type has its type's minimum.
  for (int t = 0; t < 2; ++t) {
    double lowest = 2;
    for (int i = 0; i < 3; ++i) lowest = std::min(lowest, m["pool"][t * 3 + i]["pdm_closed_nr_score"].get<double>());
    EXPECT_EQ(m["scenarios"][t]["pdm_closed_nr_score"].get<double>(), lowest);
  }
  EXPECT_LE(m["pdm_closed_nr_kept_mean"].get<double>(), m["pdm_closed_nr_pool_mean"].get<double>());
}
