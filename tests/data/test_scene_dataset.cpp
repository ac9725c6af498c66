#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <tuple>

#include "data/chunk_pipeline.h"
#include "data/features.h"
#include "data/grid_scenario.h"
#include "data/loader.h"
#include "data/scenario_io.h"
#include "data/scene_dataset.h"
#include "data/scenes_from_scenarios.h"
#include "tests/error_of.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::data;

using tddm::test::error_of;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("tddm_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

void expect_equal(const SceneSample& a, const SceneSample& b) {
  for (const SceneKey& k : scene_keys()) {
    if (k.is_bool) EXPECT_EQ(*a.bools(k.name), *b.bools(k.name)) << k.name;
    else EXPECT_EQ(*a.floats(k.name), *b.floats(k.name)) << k.name;
  }
  EXPECT_EQ(a.scenario_id, b.scenario_id);
  EXPECT_EQ(a.scenario_type, b.scenario_type);
  EXPECT_EQ(a.frame_index, b.frame_index);
}

// 40 samples from two grid scenarios, in chunks of 16: [0, 16), [16, 32), [32, 40).
constexpr int64_t kChunk = 16;
std::vector<SceneSample> make_samples() {
  std::vector<SceneSample> out;
  for (uint64_t seed : {1, 2}) {
    GridScenarioSpec spec;
    spec.seed = seed;
    spec.roads = 3;
    spec.num_frames = 120;
    const Scenario s = make_grid_scenario(spec);
    for (int64_t f : sample_frames(s)) out.push_back(scene_from_log(s, f));
  }
  return out;
}

SceneWriteOptions small_chunks() {
  SceneWriteOptions o;
  o.chunk_samples = kChunk;
  return o;
}

class SceneDatasetTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { samples_ = new std::vector<SceneSample>(make_samples()); }
  static void TearDownTestSuite() { delete samples_; }
  void SetUp() override {
    path_ = temp_path("scenes.h5");
    SceneDatasetWriter w(path_, small_chunks());
    for (auto& s : *samples_) w.add(s);
    w.close();
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
  static std::vector<SceneSample>* samples_;
};
std::vector<SceneSample>* SceneDatasetTest::samples_ = nullptr;

hid_t open_rw(const std::string& path) { return H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT); }

}  // namespace

TEST_F(SceneDatasetTest, RoundTripsInBothModes) {
  SceneDataset d(path_);
  ASSERT_EQ(d.size(), 40);
  EXPECT_EQ(d.chunk_samples(), kChunk);
  EXPECT_EQ(d.num_chunks(), 3);
  EXPECT_TRUE(d.raw_decodable());
  EXPECT_EQ(d.scenario_ids()[39], "grid-2");
  EXPECT_EQ(d.scenario_ids()[19], "grid-1");
  EXPECT_EQ(d.frame_indices()[0], 20);
  EXPECT_EQ(d.frame_indices()[21], 21);
  for (int64_t i : {0, 15, 16, 30, 32, 39}) expect_equal(d.read(i), (*samples_)[i]);
  for (int64_t c = 0; c < 3; ++c) {
    auto raw = d.read_chunk(c, ChunkReadMode::Raw), lib = d.read_chunk(c, ChunkReadMode::Hdf5);
    EXPECT_EQ(raw->count, c < 2 ? kChunk : 8);
    EXPECT_EQ(raw->keys, lib->keys) << "chunk " << c;
  }
  // The samples carry real content: some lanes and agents.
  EXPECT_GT(d.read(5).lanes_has_speed_limit[0] + d.read(5).lanes_has_speed_limit[1], 0);
}

TEST_F(SceneDatasetTest, EmptyDatasetOpens) {
  const std::string empty = temp_path("empty.h5");
  SceneDatasetWriter(empty).close();
  SceneDataset d(empty);
  EXPECT_EQ(d.size(), 0);
  EXPECT_EQ(d.num_chunks(), 0);
  std::filesystem::remove(empty);
}

TEST_F(SceneDatasetTest, RejectsMissingKeyWrongDtypeWrongShape) {
  hid_t f = open_rw(path_);
  H5Ldelete(f, "static_objects", H5P_DEFAULT);
  H5Fclose(f);
  std::string err = error_of([&] { SceneDataset d(path_); });
  EXPECT_NE(err.find(path_), std::string::npos) << err;
  EXPECT_NE(err.find("'static_objects': dataset missing"), std::string::npos) << err;

  auto replace = [&](const char* name, hid_t type, std::vector<hsize_t> dims) {
    SetUp();
    hid_t file = open_rw(path_);
    H5Ldelete(file, name, H5P_DEFAULT);
    hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
    hid_t ds = H5Dcreate2(file, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dclose(ds), H5Sclose(space), H5Fclose(file);
    return error_of([&] { SceneDataset d(path_); });
  };
  err = replace("lanes", H5T_NATIVE_DOUBLE, {40, 70, 20, 12});
  EXPECT_NE(err.find("'lanes': dtype float64, expected float32"), std::string::npos) << err;
  err = replace("ego_agent_future", H5T_NATIVE_FLOAT, {40, 80, 4});
  EXPECT_NE(err.find("'ego_agent_future': shape [40, 80, 4], expected [N, 80, 3]"), std::string::npos) << err;
  err = replace("route_lanes", H5T_NATIVE_FLOAT, {39, 25, 20, 12});
  EXPECT_NE(err.find("'route_lanes': 39 samples"), std::string::npos) << err;
}

// The fuzzer's scenes finding of 2026-12-24: a damaged 'frame_index' header declaring 3 x 2^49 rows
// became a std::vector of that size (ASan: allocator out of memory), not a named error.
TEST_F(SceneDatasetTest, RowAndChunkCountsBeyondMemoryAreNamedErrors) {
  auto replace_chunked = [&](const char* name, hid_t type, std::vector<hsize_t> dims, std::vector<hsize_t> chunk) {
    SetUp();
    hid_t file = open_rw(path_);
    H5Ldelete(file, name, H5P_DEFAULT);
    std::vector<hsize_t> max = dims;
    max[0] = H5S_UNLIMITED;  // so that a chunk may hold more rows than the dataset has
    hid_t space = H5Screate_simple(int(dims.size()), dims.data(), max.data()), dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, int(chunk.size()), chunk.data());
    hid_t ds = H5Dcreate2(file, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);  // nothing written: sparse
    H5Dclose(ds), H5Pclose(dcpl), H5Sclose(space), H5Fclose(file);
    return error_of([&] { SceneDataset d(path_); });
  };
  std::string err = replace_chunked("frame_index", H5T_NATIVE_INT64, {hsize_t(3) << 49}, {64});
  EXPECT_NE(err.find("'frame_index': 1688849860263936 rows"), std::string::npos) << err;
  EXPECT_NE(err.find("more than this machine's"), std::string::npos) << err;
  // Chunks HDF5 accepts (below its 4 GiB) but larger than the 1 GiB our decoder allows.
  err = replace_chunked("lanes", H5T_NATIVE_FLOAT, {40, 70, 20, 12}, {20000, 70, 20, 12});
  EXPECT_NE(err.find("'lanes': chunks of 20000 samples (1.344 GB) are larger than the 1 GiB"), std::string::npos)
      << err;
  EXPECT_EQ(replace_chunked("lanes", H5T_NATIVE_FLOAT, {40, 70, 20, 12}, {hsize_t(kChunk), 70, 20, 12}), "")
      << "the writer's own chunking opens";
}

TEST_F(SceneDatasetTest, NanValueNamesKeySampleAndScenario) {
  hid_t f = open_rw(path_);
  hid_t ds = H5Dopen2(f, "neighbor_agents_past", H5P_DEFAULT);
  hid_t space = H5Dget_space(ds);
  hsize_t start[4] = {20, 3, 4, 5}, count[4] = {1, 1, 1, 1};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t mem = H5Screate_simple(4, count, nullptr);
  const float inf = INFINITY;
  H5Dwrite(ds, H5T_NATIVE_FLOAT, mem, space, H5P_DEFAULT, &inf);
  H5Sclose(mem), H5Sclose(space), H5Dclose(ds), H5Fclose(f);
  SceneDataset d(path_);
  EXPECT_NO_THROW(d.read(10));
  for (auto mode : {ChunkReadMode::Raw, ChunkReadMode::Hdf5}) {
    std::string err = error_of([&] { d.read_chunk(1, mode); });
    EXPECT_NE(err.find("key 'neighbor_agents_past': sample 20"), std::string::npos) << err;
    EXPECT_NE(err.find("scenario '" + (*samples_)[20].scenario_id + "' frame " +
                       std::to_string((*samples_)[20].frame_index)),
              std::string::npos)
        << err;
    EXPECT_NE(err.find("non-finite"), std::string::npos) << err;
  }
}

TEST_F(SceneDatasetTest, CorruptChunkNamesKeyAndSamples) {
  // Overwrite the middle of the stored bytes of the lanes chunk for samples [16, 32).
  haddr_t addr = 0;
  hsize_t size = 0;
  {
    hid_t f = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t ds = H5Dopen2(f, "lanes", H5P_DEFAULT);
    hsize_t offset[4] = {16, 0, 0, 0};
    unsigned mask = 0;
    ASSERT_GE(H5Dget_chunk_info_by_coord(ds, offset, &mask, &addr, &size), 0);
    H5Dclose(ds), H5Fclose(f);
  }
  {
    std::fstream io(path_, std::ios::in | std::ios::out | std::ios::binary);
    io.seekp(std::streamoff(addr + size / 2));
    const std::string junk(64, '\x5a');
    io.write(junk.data(), std::streamsize(junk.size()));
  }
  SceneDataset d(path_);
  EXPECT_NO_THROW(d.read_chunk(0));
  std::string err = error_of([&] { d.read_chunk(1, ChunkReadMode::Raw); });
  EXPECT_NE(err.find("'lanes': chunk of rows [16, 32)"), std::string::npos) << err;
  err = error_of([&] { d.read_chunk(1, ChunkReadMode::Hdf5); });
  EXPECT_NE(err.find("'lanes'"), std::string::npos) << err;
  EXPECT_NE(err.find("[16, 32)"), std::string::npos) << err;
}

TEST_F(SceneDatasetTest, TruncatedFileNamesTheFile) {
  std::filesystem::resize_file(path_, std::filesystem::file_size(path_) / 2);
  std::string err = error_of([&] {
    SceneDataset d(path_);
    for (int64_t c = 0; c < d.num_chunks(); ++c) d.read_chunk(c);
  });
  EXPECT_NE(err.find(path_), std::string::npos) << err;
}

TEST_F(SceneDatasetTest, WriterRejectsBadSamplesAndLeavesNothing) {
  const std::string out = temp_path("bad.h5");
  SceneSample s = (*samples_)[3];
  s.lanes[17] = NAN;
  std::string err = error_of([&] {
    SceneDatasetWriter w(out);
    w.add((*samples_)[0]);
    w.add(s);
    w.close();
  });
  EXPECT_NE(err.find("scenario '" + s.scenario_id + "' frame " + std::to_string(s.frame_index)), std::string::npos) << err;
  EXPECT_NE(err.find("key 'lanes' has a non-finite value"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(out));
  SceneSample short_key = (*samples_)[3];
  short_key.route_lanes.pop_back();
  err = error_of([&] { check_sample(short_key, "x.h5"); });
  EXPECT_NE(err.find("key 'route_lanes' has 5999 values, expected 6000"), std::string::npos) << err;
}

// The schema is declared once (data/scene.cpp): every key's name maps to its sample and batch
// members, and data/scene_schema.json (what the Python converters read) is that declaration's output.
TEST(SceneSchema, NamesMapToTheirMembersAndTheCommittedFileIsCurrent) {
  tddm::data::SceneSample s = tddm::data::SceneSample::zeros();
  tddm::data::SceneBatch b;
  for (const tddm::data::SceneKey& k : tddm::data::scene_keys()) {
    SCOPED_TRACE(k.name);
    EXPECT_EQ(tddm::data::find_scene_key(k.name), &k);
    if (k.is_bool) {
      ASSERT_NE(s.bools(k.name), nullptr);
      EXPECT_EQ(s.floats(k.name), nullptr);
      EXPECT_EQ(s.bools(k.name)->size(), tddm::data::elements(k));
    } else {
      ASSERT_NE(s.floats(k.name), nullptr);
      EXPECT_EQ(s.bools(k.name), nullptr);
      EXPECT_EQ(s.floats(k.name)->size(), tddm::data::elements(k));
    }
    EXPECT_EQ(b.key(k.name), &(b.*(k.batch)));
  }
  EXPECT_EQ(s.floats("lanes"), &s.lanes);
  EXPECT_EQ(s.bools("route_lanes_has_speed_limit"), &s.route_lanes_has_speed_limit);
  EXPECT_EQ(b.key("ego_agent_future"), &b.ego_agent_future);
  EXPECT_EQ(s.floats("lane"), nullptr);
  EXPECT_EQ(b.key("lane"), nullptr);
  std::ifstream f(std::string(TDDM_SOURCE_DIR) + "/data/scene_schema.json");
  const std::string committed((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(committed, tddm::data::scene_schema_json()) << "regenerate it: tddm schema --out data/scene_schema.json";
}


// set_values / get_values: what the C API and the Python module fill scenes through.
TEST(SceneSample, ValuesByKeyRoundTripAndBadInputNamesTheKey) {
  SceneSample s = SceneSample::zeros();
  std::vector<float> flags(elements(*find_scene_key("lanes_has_speed_limit")), 0.0f);
  flags[3] = 2.5f;  // any non-zero value is true
  s.set_values("lanes_has_speed_limit", flags.data(), flags.size());
  EXPECT_EQ(s.lanes_has_speed_limit[3], 1);
  EXPECT_EQ(s.lanes_has_speed_limit[2], 0);
  std::vector<float> back(flags.size(), -1.0f);
  s.get_values("lanes_has_speed_limit", back.data(), back.size());
  EXPECT_EQ(back[3], 1.0f);
  EXPECT_EQ(back[0], 0.0f);

  std::vector<float> ego(kEgoCols);
  for (int i = 0; i < kEgoCols; ++i) ego[size_t(i)] = 0.5f * float(i);
  s.set_values("ego_current_state", ego.data(), ego.size());
  EXPECT_EQ(s.ego_current_state, ego);

  EXPECT_NE(error_of([&] { s.set_values("lane", ego.data(), ego.size()); }).find("unknown key 'lane'"), std::string::npos);
  EXPECT_NE(error_of([&] { s.set_values("ego_current_state", ego.data(), 9); }).find("has 10 values, got 9"),
            std::string::npos);
  ego[4] = std::nanf("");
  EXPECT_NE(error_of([&] { s.set_values("ego_current_state", ego.data(), ego.size()); }).find("value 4 is not finite"),
            std::string::npos);
  EXPECT_EQ(s.ego_current_state[4], 2.0f) << "a refused write leaves the tensor as it was";
  SceneSample empty;
  EXPECT_NE(error_of([&] { empty.get_values("lanes", back.data(), elements(*find_scene_key("lanes"))); }).find("not allocated"),
            std::string::npos);
}
// tddm scenes' pipeline: every sampled frame of every scenario, in file order, the same samples
// as featurizing one at a time, whatever the thread count.
TEST(ScenesFromScenarios, WritesEverySampledFrameInOrderForAnyThreadCount) {
  const std::string scenarios = temp_path("scenes_src.h5");
  std::vector<SceneSample> expected;
  {
    ScenarioWriter w(scenarios);
    for (uint64_t seed : {1, 2, 3}) {
      GridScenarioSpec spec;
      spec.seed = seed;
      spec.roads = 3;
      spec.num_frames = 120;
      w.add(make_grid_scenario(spec));
    }
    w.close();
  }
  const ScenarioFile file(scenarios);  // featurized as read back (the file rounds to its own precision)
  for (size_t i = 0; i < file.size(); ++i) {
    const Scenario s = file.read(i);
    for (int64_t f : sample_frames(s, 7)) expected.push_back(scene_from_log(s, f));
  }
  for (int threads : {1, 2}) {
    const std::string out = temp_path(cat("scenes_out_", threads, ".h5"));
    ScenesFromScenariosOptions o;
    o.every = 7;
    o.threads = threads;
    o.progress = false;
    const ScenesWritten w = write_scenes_from_scenarios(scenarios, out, o);
    EXPECT_EQ(w.scenarios, 3);
    ASSERT_EQ(w.samples, int64_t(expected.size()));
    const SceneDataset d(out);
    ASSERT_EQ(d.size(), int64_t(expected.size()));
    for (int64_t i = 0; i < d.size(); ++i) expect_equal(d.read(i), expected[size_t(i)]);
    std::filesystem::remove(out);
  }
  ScenesFromScenariosOptions bad;
  bad.every = 0;
  EXPECT_NE(error_of([&] { write_scenes_from_scenarios(scenarios, temp_path("never.h5"), bad); }).find("--every"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(temp_path("never.h5")));
  std::filesystem::remove(scenarios);
}

// Bad writer options are refused before any file exists; an error on the compression threads is
// carried to the caller (it used to terminate the process, leaving the temporary file behind).
TEST(SceneWriter, BadOptionsAndCompressionErrorsAreReportedNotFatal) {
  const std::string path = temp_path("bad_options.h5");
  for (auto [chunk, deflate, what] : {std::tuple{64, 99, "deflate (the zlib level) must lie in [0, 9], got 99"},
                                      std::tuple{0, 1, "chunk_samples must lie in [1, 65536], got 0"}}) {
    SceneWriteOptions o;
    o.chunk_samples = chunk, o.deflate = deflate;
    const std::string e = error_of([&] { SceneDatasetWriter w(path, o); });
    EXPECT_NE(e.find(path), std::string::npos) << e;
    EXPECT_NE(e.find(what), std::string::npos) << e;
  }
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::temp_directory_path()))
    EXPECT_NE(entry.path().filename().string().rfind(std::filesystem::path(path).filename().string(), 0), 0u) << entry.path();

  ChunkPipeline pipeline(2, 99);  // zlib refuses level 99 on the worker threads
  const std::string e = error_of([&] {
    for (int i = 0; i < 8; ++i) pipeline.submit(-1, {hsize_t(i)}, std::vector<uint8_t>(4096, 7), 4, cat("chunk ", i));
    pipeline.finish();
  });
  EXPECT_NE(e.find("chunk 0: "), std::string::npos) << e;  // the first chunk's error, whatever thread met it
  EXPECT_NE(e.find("deflate"), std::string::npos) << e;
}
