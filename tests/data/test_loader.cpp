#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "data/loader.h"
#include "tests/error_of.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::data;

using tddm::test::error_of;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("tddm_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

// Sample i: vx = 2 + i (so the identity statistics hand back i), type "even"/"odd", a lane and an
// agent row so normalization and augmentation have something to move, future x = (2 + i) t.
SceneSample numbered(int64_t i) {
  SceneSample s = SceneSample::zeros();
  s.scenario_id = cat("s", i);
  s.scenario_type = i % 2 ? "odd" : "even";
  s.frame_index = i;
  s.ego_current_state = {0, 0, 1, 0, float(2 + i), 0, 0, 0, 0, 0};
  s.lanes[0] = 5, s.lanes[1] = 1, s.lanes[2] = 1, s.lanes[11] = 1;
  s.lanes_speed_limit[0] = 10, s.lanes_has_speed_limit[0] = 1;
  s.neighbor_agents_past[20 * kAgentCols] = 8, s.neighbor_agents_past[20 * kAgentCols + 2] = 1;
  for (int k = 0; k < kFuture; ++k) s.ego_agent_future[3 * k] = float(2 + i) * 0.1f * float(k + 1);
  return s;
}

void write_file(const std::string& path, int64_t first, int64_t n, int64_t chunk) {
  SceneWriteOptions o;
  o.chunk_samples = chunk;
  SceneDatasetWriter w(path, o);
  for (int64_t i = first; i < first + n; ++i) w.add(numbered(i));
  w.close();
}

class LoaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    a_ = temp_path("loader_a.h5"), b_ = temp_path("loader_b.h5");
    write_file(a_, 0, 60, 8);   // dataset indices 0..59
    write_file(b_, 60, 40, 8);  // 60..99
  }
  void TearDown() override {
    std::filesystem::remove(a_);
    std::filesystem::remove(b_);
  }
  LoaderOptions options(int workers) const {
    LoaderOptions o;
    o.files = {a_, b_};
    o.batch_size = 7;
    o.seed = 42;
    o.workers = workers;
    o.shuffle_window = 3;
    o.stats = NormStats::identity();
    return o;
  }
  static std::vector<SceneBatch> epoch(Loader& l) {
    std::vector<SceneBatch> out;
    SceneBatch b;
    while (l.next(b)) out.push_back(b);
    return out;
  }
  std::string a_, b_;
};

void expect_same(const SceneBatch& x, const SceneBatch& y) {
  EXPECT_EQ(x.index, y.index);
  EXPECT_EQ(x.ego_current_state, y.ego_current_state);
  EXPECT_EQ(x.lanes, y.lanes);
  EXPECT_EQ(x.ego_future_traj, y.ego_future_traj);
  EXPECT_EQ(x.neighbor_agents_past, y.neighbor_agents_past);
  EXPECT_EQ(x.augmented, y.augmented);
}

}  // namespace

TEST_F(LoaderTest, EveryKeptSampleOncePerEpochInEpochOrder) {
  LoaderOptions o = options(2);
  o.drop_last = false;
  Loader l(o);
  EXPECT_EQ(l.num_samples(), 100);
  EXPECT_EQ(l.batches_per_epoch(), 15);
  const std::vector<int64_t> order = l.epoch_order(0);
  std::vector<int64_t> seen;
  for (const SceneBatch& b : epoch(l)) {
    for (int j = 0; j < b.size; ++j) {
      seen.push_back(b.index[j]);
      EXPECT_EQ(b.ego_current_state[size_t(j) * kEgoCols + 4], float(2 + b.index[j]));  // content matches index
      EXPECT_EQ(b.scenario_id[j], cat("s", b.index[j]));
      EXPECT_EQ(b.frame_index[j], b.index[j]);
    }
  }
  EXPECT_EQ(seen, order);
  std::vector<int64_t> sorted = seen;
  std::sort(sorted.begin(), sorted.end());
  for (int64_t i = 0; i < 100; ++i) ASSERT_EQ(sorted[i], i);
  EXPECT_NE(seen, l.epoch_order(1));  // the next epoch is shuffled differently
  o.seed = 43;
  EXPECT_NE(Loader(o).epoch_order(0), order);
  o.shuffle = false;
  std::vector<int64_t> natural(100);
  for (int64_t i = 0; i < 100; ++i) natural[i] = i;
  EXPECT_EQ(Loader(o).epoch_order(5), natural);
}

TEST_F(LoaderTest, DropLastAndFullPermutation) {
  LoaderOptions o = options(1);
  Loader l(o);
  EXPECT_EQ(l.batches_per_epoch(), 14);
  const auto batches = epoch(l);
  ASSERT_EQ(batches.size(), 14u);
  for (auto& b : batches) EXPECT_EQ(b.size, 7);
  o.shuffle_window = 0;
  std::vector<int64_t> order = Loader(o).epoch_order(0);
  std::sort(order.begin(), order.end());
  EXPECT_EQ(order.size(), 100u);
  EXPECT_EQ(std::set<int64_t>(order.begin(), order.end()).size(), 100u);
}

TEST_F(LoaderTest, SameBatchesWhateverTheWorkerCount) {
  std::vector<std::vector<SceneBatch>> runs;
  for (int workers : {0, 1, 3}) {
    LoaderOptions o = options(workers);
    o.augment.enabled = true;
    o.augment.probability = 0.5;
    Loader l(o);
    std::vector<SceneBatch> two = epoch(l);
    for (auto& b : epoch(l)) two.push_back(b);  // and a second epoch
    runs.push_back(two);
  }
  for (size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].size(), runs[0].size());
    for (size_t i = 0; i < runs[0].size(); ++i) expect_same(runs[0][i], runs[r][i]);
  }
  int augmented = 0;
  for (auto& b : runs[0])
    for (uint8_t a : b.augmented) augmented += a;
  EXPECT_GT(augmented, 40);  // about half of 196
  EXPECT_LT(augmented, 160);
}

TEST_F(LoaderTest, RestoreResumesExactly) {
  Loader l(options(2));
  SceneBatch b;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(l.next(b));
  const LoaderState st = l.state();
  EXPECT_EQ(st.epoch, 0);
  EXPECT_EQ(st.position, 5);
  std::vector<SceneBatch> after;
  for (int i = 0; i < 12; ++i) {  // runs into epoch 1
    if (!l.next(b)) {
      ASSERT_TRUE(l.next(b));
    }
    after.push_back(b);
  }
  l.restore(st);
  Loader fresh(options(1));
  fresh.restore(st);
  for (size_t i = 0; i < after.size(); ++i) {
    SceneBatch x, y;
    if (!l.next(x)) {
      ASSERT_TRUE(l.next(x));
    }
    if (!fresh.next(y)) {
      ASSERT_TRUE(fresh.next(y));
    }
    expect_same(after[i], x);
    expect_same(after[i], y);
  }
  EXPECT_EQ(l.state().epoch, 1);
  EXPECT_THROW(l.restore({0, 99}), Error);
}

TEST_F(LoaderTest, FiltersByScenarioType) {
  LoaderOptions o = options(2);
  o.scenario_types = {"odd"};
  o.drop_last = false;
  Loader l(o);
  EXPECT_EQ(l.num_samples(), 50);
  for (const SceneBatch& b : epoch(l))
    for (int j = 0; j < b.size; ++j) {
      EXPECT_EQ(b.scenario_type[j], "odd");
      EXPECT_EQ(b.index[j] % 2, 1);
    }
  o.scenario_types = {"no_such_type"};
  EXPECT_NE(error_of([&] { Loader x(o); }).find("no samples of the requested scenario types"), std::string::npos);
}

TEST_F(LoaderTest, NormalizesWithStatsAndBuildsTargets) {
  LoaderOptions o = options(1);
  o.stats = NormStats::diffusion_planner();
  Loader l(o);
  SceneBatch b = l.get({3, 70});
  ASSERT_EQ(b.size, 2);
  EXPECT_EQ(b.index, (std::vector<int64_t>{3, 70}));
  // Lane point 0 of sample 3: x 5 -> (5 - 10) / 20; speed limit 10 -> 0.5; has-limit as float 1.
  EXPECT_FLOAT_EQ(b.lanes[0], -0.25f);
  EXPECT_FLOAT_EQ(b.lanes[kLaneCols], 0.0f);  // padding point stays zero
  EXPECT_FLOAT_EQ(b.lanes_speed_limit[0], 0.5f);
  EXPECT_FLOAT_EQ(b.lanes_has_speed_limit[0], 1.0f);
  EXPECT_FLOAT_EQ(b.lanes_has_speed_limit[1], 0.0f);
  // Raw future kept; target = ((x - 10) / 20, y / 20, cos, sin).
  const float x0 = 5 * 0.1f;  // sample 3: vx = 5
  EXPECT_FLOAT_EQ(b.ego_agent_future[0], x0);
  EXPECT_FLOAT_EQ(b.ego_future_traj[0], (x0 - 10) / 20);
  EXPECT_FLOAT_EQ(b.ego_future_traj[1], 0.0f);
  EXPECT_FLOAT_EQ(b.ego_future_traj[2], 1.0f);
  EXPECT_FLOAT_EQ(b.ego_current_state[size_t(kEgoCols) + 4], (2 + 70) / 20.0f);
  EXPECT_FLOAT_EQ(b.ego_current_state[0], -0.5f);  // DP's x mean 10 on x = 0
}

TEST_F(LoaderTest, InputRulesReachEveryBatch) {
  // Samples 0..2 move at 2, 3, 4 m/s: with the ego state hidden below 3.5 m/s, 0 and 1 lose it in
  // training batches and in get() alike, 2 keeps it.
  LoaderOptions o = options(1);
  o.input_rules.ego_state_min_speed = 3.5;
  Loader l(o);
  const SceneBatch g = l.get({0, 1, 2});
  EXPECT_FLOAT_EQ(g.ego_current_state[4], 0.0f);
  EXPECT_FLOAT_EQ(g.ego_current_state[kEgoCols + 4], 0.0f);
  EXPECT_FLOAT_EQ(g.ego_current_state[2 * kEgoCols + 4], 4.0f);
  EXPECT_FLOAT_EQ(g.ego_future_traj[0], 0.2f);  // the target is untouched (sample 0: x = 2 * 0.1)
  for (const SceneBatch& b : epoch(l))
    for (int j = 0; j < b.size; ++j) {
      const float vx = b.ego_current_state[size_t(j) * kEgoCols + 4];
      EXPECT_TRUE(b.index[j] < 2 ? vx == 0.0f : vx == float(2 + b.index[j])) << b.index[j];
    }
}

TEST_F(LoaderTest, WorkerErrorsReachTheConsumer) {
  hid_t f = H5Fopen(b_.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  hid_t ds = H5Dopen2(f, "lanes", H5P_DEFAULT);
  hid_t space = H5Dget_space(ds);
  hsize_t start[4] = {13, 2, 3, 4}, count[4] = {1, 1, 1, 1};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t mem = H5Screate_simple(4, count, nullptr);
  const float nan = NAN;
  H5Dwrite(ds, H5T_NATIVE_FLOAT, mem, space, H5P_DEFAULT, &nan);
  H5Sclose(mem), H5Sclose(space), H5Dclose(ds), H5Fclose(f);
  Loader l(options(2));
  std::string err = error_of([&] {
    SceneBatch b;
    while (l.next(b)) {
    }
  });
  EXPECT_NE(err.find(b_ + ": key 'lanes': sample 13 (scenario 's73' frame 73)"), std::string::npos) << err;
}

TEST_F(LoaderTest, BatchPartsAreTheSamplesOfTheWholeBatch) {
  // One rank's share under MPI: positions [part_begin, part_end) of every batch, augmentation
  // included (each sample draws from its own stream), whatever the other parts hold.
  auto with_part = [&](int begin, int end) {
    LoaderOptions o = options(1);
    o.augment.enabled = true;
    o.augment.probability = 0.5;
    o.part_begin = begin, o.part_end = end;
    Loader l(o);
    std::vector<SceneBatch> two = epoch(l);
    for (auto& b : epoch(l)) two.push_back(b);
    return two;
  };
  auto rows = [](const std::vector<float>& v, int size, int begin, int end) {
    const size_t per = v.size() / size_t(size);
    return std::vector<float>(v.begin() + ptrdiff_t(size_t(begin) * per), v.begin() + ptrdiff_t(size_t(end) * per));
  };
  const std::vector<SceneBatch> whole = with_part(0, -1);
  int augmented_in_parts = 0;
  for (auto [begin, end] : {std::pair{0, 3}, std::pair{3, 7}, std::pair{2, 5}}) {
    const std::vector<SceneBatch> parts = with_part(begin, end);
    ASSERT_EQ(parts.size(), whole.size());
    for (size_t i = 0; i < whole.size(); ++i) {
      const SceneBatch& w = whole[i];
      const SceneBatch& p = parts[i];
      ASSERT_EQ(p.size, end - begin);
      EXPECT_EQ(p.index, std::vector<int64_t>(w.index.begin() + begin, w.index.begin() + end));
      EXPECT_EQ(p.ego_current_state, rows(w.ego_current_state, w.size, begin, end));
      EXPECT_EQ(p.ego_future_traj, rows(w.ego_future_traj, w.size, begin, end));
      EXPECT_EQ(p.neighbor_agents_past, rows(w.neighbor_agents_past, w.size, begin, end));
      EXPECT_EQ(p.augmented, std::vector<uint8_t>(w.augmented.begin() + begin, w.augmented.begin() + end));
      for (uint8_t a : p.augmented) augmented_in_parts += a;
    }
  }
  EXPECT_GT(augmented_in_parts, 20);  // the comparison covers augmented samples
  EXPECT_NE(error_of([&] { with_part(5, 9); }).find("not inside a batch of 7"), std::string::npos);
}
