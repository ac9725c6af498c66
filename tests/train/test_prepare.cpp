// The cache of derived files (statistics, anchors) a training run builds for the user's own scenes.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "data/stats.h"
#include "train/prepare.h"
#include "train_fixture.h"

namespace tddm::test {
namespace fs = std::filesystem;

namespace {

void write_bytes(const std::string& path, size_t n) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path, std::ios::binary) << std::string(n, 'x');
}

}  // namespace

TEST(DerivedFilesDir, SameNameInTwoFoldersGetsTwoCaches) {
  const std::string root = fresh_dir("derived_names");
  write_bytes(root + "/a/scenes.h5", 10);
  write_bytes(root + "/b/scenes.h5", 10);
  const std::string a = train::derived_files_dir("cache", {root + "/a/scenes.h5"});
  const std::string b = train::derived_files_dir("cache", {root + "/b/scenes.h5"});
  EXPECT_NE(a, b);
  EXPECT_EQ(a, train::derived_files_dir("cache", {root + "/a/scenes.h5"}));  // stable
  EXPECT_EQ(fs::path(a).parent_path().string(), "cache");
  EXPECT_EQ(fs::path(a).filename().string().rfind("a-scenes-", 0), 0u) << a;
}

TEST(DerivedFilesDir, KeyedByEveryFileAndItsSize) {
  const std::string root = fresh_dir("derived_sizes");
  write_bytes(root + "/a/scenes.h5", 10);
  write_bytes(root + "/extra.h5", 10);
  const std::string one = train::derived_files_dir("cache", {root + "/a/scenes.h5"});
  const std::string two = train::derived_files_dir("cache", {root + "/a/scenes.h5", root + "/extra.h5"});
  EXPECT_NE(one, two);
  write_bytes(root + "/a/scenes.h5", 11);  // rewritten with other content
  EXPECT_NE(one, train::derived_files_dir("cache", {root + "/a/scenes.h5"}));
}

TEST(PrepareRunData, TwoDatasetsWithOneFileNameKeepTheirOwnStatistics) {
  // Before: both runs read <cache>/scenes/stats.json, so the second used the first one's statistics.
  const TrainData& d = TrainData::get();
  const std::string root = fresh_dir("prepare_two_sets");
  fs::create_directories(root + "/full");
  fs::create_directories(root + "/few");
  fs::copy_file(d.scenes, root + "/full/scenes.h5");
  fs::copy_file(d.few, root + "/few/scenes.h5");
  auto prepared = [&](const std::string& scenes) {
    json j = tiny_run(10);
    j["data"]["train"] = {scenes};
    j["data"]["cache"] = root + "/cache";
    return train::prepare_run_data(train::train_config_from_json(j, "test"));
  };
  const train::RunData full = prepared(root + "/full/scenes.h5"), few = prepared(root + "/few/scenes.h5");
  EXPECT_NE(full.stats, few.stats);
  EXPECT_NE(full.anchors, few.anchors);
  auto keys = [](const std::string& stats) { return data::NormStats::load(stats).to_json().at("keys").dump(); };
  EXPECT_NE(keys(full.stats), keys(few.stats));
  EXPECT_EQ(keys(full.stats), data::compute_stats({d.scenes}).to_json().at("keys").dump());
}

TEST(PrepareRunData, GivenStatisticsAndAnchorsLeaveTheCacheUntouched) {
  // Before: the derived-files folder was made on every call, so each test run left an empty one.
  const TrainData& d = TrainData::get();
  const std::string root = fresh_dir("prepare_nothing_derived");
  json j = tiny_run(10);
  j["data"]["cache"] = root + "/cache";
  j["data"]["stats"] = d.stats;
  j["data"]["anchors"] = d.anchors;
  const train::RunData r = train::prepare_run_data(train::train_config_from_json(j, "test"));
  EXPECT_EQ(r.stats, d.stats);
  EXPECT_EQ(r.anchors, d.anchors);
  EXPECT_FALSE(fs::exists(root + "/cache"));
}

}  // namespace tddm::test
