#include <fstream>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <thread>

#include "data/grid_scenario.h"
#include "data/scenario_io.h"
#include "data/snapshot.h"
#include "tests/error_of.h"
#include "util/error.h"

using namespace tddm;
using namespace tddm::data;

using tddm::test::error_of;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("tddm_test_" + std::to_string(::getpid()) + "_" + name)).string();
}

Scenario small_scenario(uint64_t seed) {
  GridScenarioSpec spec;
  spec.seed = seed;
  spec.roads = 2;
  spec.dynamic_agents = 6;
  spec.static_objects = 2;
  spec.num_frames = 60;
  return make_grid_scenario(spec);
}

void expect_same_polyline(const Polyline& a, const Polyline& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].x, b[i].x);
    EXPECT_EQ(a[i].y, b[i].y);
  }
}

// Everything survives the round trip; columns stored as float32 agree to float precision.
void expect_same(const Scenario& a, const Scenario& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.type, b.type);
  EXPECT_EQ(a.num_frames, b.num_frames);
  EXPECT_EQ(a.sim_start_frame, b.sim_start_frame);
  EXPECT_EQ(a.sim_num_steps, b.sim_num_steps);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.map.name, b.map.name);
  EXPECT_EQ(a.route_roadblocks, b.route_roadblocks);
  EXPECT_EQ(a.ego_geometry.rear_axle_to_center, b.ego_geometry.rear_axle_to_center);
  EXPECT_EQ(a.ego_geometry.wheelbase, b.ego_geometry.wheelbase);
  ASSERT_EQ(a.map.lanes.size(), b.map.lanes.size());
  for (size_t i = 0; i < a.map.lanes.size(); ++i) {
    const Lane &x = a.map.lanes[i], &y = b.map.lanes[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.roadblock_id, y.roadblock_id);
    EXPECT_EQ(x.speed_limit, y.speed_limit);
    EXPECT_EQ(x.successors, y.successors);
    EXPECT_EQ(x.predecessors, y.predecessors);
    EXPECT_EQ(x.left_neighbor, y.left_neighbor);
    EXPECT_EQ(x.right_neighbor, y.right_neighbor);
    EXPECT_EQ(x.traffic_light_id, y.traffic_light_id);
    EXPECT_EQ(x.is_connector, y.is_connector);
    EXPECT_EQ(x.is_pickup_dropoff, y.is_pickup_dropoff);
    expect_same_polyline(x.centerline, y.centerline);
    expect_same_polyline(x.left_boundary, y.left_boundary);
    expect_same_polyline(x.right_boundary, y.right_boundary);
  }
  ASSERT_EQ(a.map.crosswalks.size(), b.map.crosswalks.size());
  for (size_t i = 0; i < a.map.crosswalks.size(); ++i) {
    EXPECT_EQ(a.map.crosswalks[i].id, b.map.crosswalks[i].id);
    expect_same_polyline(a.map.crosswalks[i].polygon, b.map.crosswalks[i].polygon);
  }
  ASSERT_EQ(a.map.stop_lines.size(), b.map.stop_lines.size());
  EXPECT_EQ(a.map.stop_lines[0].lane_id, b.map.stop_lines[0].lane_id);
  EXPECT_EQ(a.map.stop_lines[0].traffic_light_id, b.map.stop_lines[0].traffic_light_id);
  ASSERT_EQ(a.map.drivable_areas.size(), b.map.drivable_areas.size());
  expect_same_polyline(a.map.drivable_areas.back(), b.map.drivable_areas.back());
  EXPECT_EQ(a.lights.light_ids, b.lights.light_ids);
  EXPECT_EQ(a.lights.states, b.lights.states);
  ASSERT_EQ(a.tracks.size(), b.tracks.size());
  for (size_t i = 0; i < a.tracks.size(); ++i) {
    const Track &x = a.tracks[i], &y = b.tracks[i];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.type, y.type);
    ASSERT_EQ(x.states.size(), y.states.size());
    for (size_t f = 0; f < x.states.size(); ++f) {
      ASSERT_EQ(x.states[f].valid, y.states[f].valid) << "track " << x.id << " frame " << f;
      if (!x.states[f].valid) continue;
      EXPECT_EQ(x.states[f].x, y.states[f].x);
      EXPECT_EQ(x.states[f].y, y.states[f].y);
      EXPECT_NEAR(x.states[f].heading, y.states[f].heading, 1e-6);
      EXPECT_NEAR(x.states[f].vx, y.states[f].vx, 1e-5);
      EXPECT_NEAR(x.states[f].length, y.states[f].length, 1e-6);
    }
  }
  ASSERT_EQ(a.ego.size(), b.ego.size());
  for (size_t f = 0; f < a.ego.size(); ++f) {
    EXPECT_EQ(a.ego[f].x, b.ego[f].x);
    EXPECT_EQ(a.ego[f].heading, b.ego[f].heading);
    EXPECT_EQ(a.ego[f].vx, b.ego[f].vx);
    EXPECT_EQ(a.ego[f].ax, b.ego[f].ax);
  }
}

// Opens a written file for editing with the raw HDF5 API, to damage it in a chosen way.
struct RawEdit {
  hid_t file;
  explicit RawEdit(const std::string& path) : file(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {}
  ~RawEdit() { H5Fclose(file); }
  void remove(const char* name) { H5Ldelete(file, name, H5P_DEFAULT); }
  template <class T>
  void replace(const char* name, hid_t type, std::vector<hsize_t> dims, const std::vector<T>& values) {
    remove(name);
    hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
    hid_t ds = H5Dcreate2(file, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
    H5Dclose(ds);
    H5Sclose(space);
  }
};

class ScenarioIo : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = temp_path("scenarios.h5");
    for (uint64_t seed : {3, 4, 5}) scenarios_.push_back(small_scenario(seed));
    write_scenarios(path_, scenarios_);
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
  std::vector<Scenario> scenarios_;
};

}  // namespace

TEST_F(ScenarioIo, RoundTripsEveryField) {
  ScenarioFile file(path_);
  ASSERT_EQ(file.size(), 3u);
  EXPECT_EQ(file.ids()[1], "grid-4");
  EXPECT_EQ(file.types()[1], scenarios_[1].type);
  EXPECT_EQ(file.num_frames(2), 60);
  for (size_t i = 0; i < 3; ++i) expect_same(scenarios_[i], file.read(i));
  Scenario by_id = file.read("grid-5");
  EXPECT_EQ(by_id.id, "grid-5");
  EXPECT_TRUE(by_id.map.indexed());
  EXPECT_EQ(file.index_of("nope"), -1);
  EXPECT_NE(error_of([&] { file.read("nope"); }).find("no scenario with id 'nope'"), std::string::npos);
  auto all = read_scenarios(path_);
  ASSERT_EQ(all.size(), 3u);
  expect_same(scenarios_[2], all[2]);
}

TEST_F(ScenarioIo, WorldVersionIsRecordedAndDefaultsToUnversioned) {
  EXPECT_EQ(ScenarioFile(path_).world_version(), "unversioned");  // written without one
  const std::string versioned = path_ + ".v.h5";
  {
    ScenarioWriter w(versioned);
    w.set_world_version("7");
    w.add(scenarios_[0]);
    w.close();
  }
  EXPECT_EQ(ScenarioFile(versioned).world_version(), "7");
  std::filesystem::remove(versioned);
}

TEST_F(ScenarioIo, ConcurrentReadsAgree) {
  ScenarioFile file(path_);
  std::vector<Scenario> got(8);
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t) threads.emplace_back([&, t] { got[t] = file.read(size_t(t % 3)); });
  for (auto& th : threads) th.join();
  for (int t = 0; t < 8; ++t) expect_same(scenarios_[t % 3], got[t]);
}

TEST_F(ScenarioIo, TracksOutsideTheirValidSpanComeBackInvalid) {
  Scenario s = small_scenario(9);
  s.id = "gap";
  Track& t = s.tracks[0];
  for (auto& st : t.states) st.valid = false;
  t.states[10].valid = t.states[12].valid = true;
  write_scenarios(path_, {s});
  Scenario r = ScenarioFile(path_).read(0);
  for (int f = 0; f < 60; ++f) EXPECT_EQ(r.tracks[0].states[f].valid, f == 10 || f == 12) << f;
  EXPECT_EQ(r.tracks[0].states[12].x, t.states[12].x);
}

TEST_F(ScenarioIo, RejectsMissingDataset) {
  { RawEdit(path_).remove("/tracks/span"); }
  std::string err = error_of([&] { ScenarioFile f(path_); });
  EXPECT_NE(err.find(path_), std::string::npos) << err;
  EXPECT_NE(err.find("tracks/span"), std::string::npos) << err;
  EXPECT_NE(err.find("missing"), std::string::npos) << err;
}

TEST_F(ScenarioIo, RejectsWrongDtypeAndShape) {
  { RawEdit(path_).replace<float>("/lanes/speed_limit", H5T_NATIVE_FLOAT, {3}, {1, 2, 3}); }
  std::string err = error_of([&] { ScenarioFile f(path_); });
  EXPECT_NE(err.find("lanes/speed_limit"), std::string::npos) << err;
  EXPECT_NE(err.find("float32"), std::string::npos) << err;
  write_scenarios(path_, scenarios_);
  { RawEdit(path_).replace<int64_t>("/lanes/counts", H5T_NATIVE_INT64, {2, 4}, std::vector<int64_t>(8, 0)); }
  err = error_of([&] { ScenarioFile f(path_); });
  EXPECT_NE(err.find("lanes/counts"), std::string::npos) << err;
  EXPECT_NE(err.find("expected [N, 5]"), std::string::npos) << err;
}

TEST_F(ScenarioIo, RejectsWrongSchemaVersionAndNonHdf5) {
  {
    RawEdit e(path_);
    H5Adelete(e.file, "schema_version");
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(e.file, "schema_version", H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT);
    int64_t v = 99;
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
    H5Sclose(space);
  }
  EXPECT_NE(error_of([&] { ScenarioFile f(path_); }).find("schema_version 99"), std::string::npos);
  { std::ofstream(path_) << "not hdf5"; }
  EXPECT_NE(error_of([&] { ScenarioFile f(path_); }).find("not an HDF5 file"), std::string::npos);
}

TEST_F(ScenarioIo, NanPointNamesScenarioAndKey) {
  {
    RawEdit e(path_);
    hid_t ds = H5Dopen2(e.file, "/points/xy", H5P_DEFAULT);
    hid_t space = H5Dget_space(ds);
    // Scenario #1's points start where scenario #0's end.
    hsize_t start[2] = {0, 0}, count[2] = {1, 1};
    std::vector<int64_t> index(6);
    hid_t ix = H5Dopen2(e.file, "/index/points", H5P_DEFAULT);
    H5Dread(ix, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, index.data());
    H5Dclose(ix);
    start[0] = hsize_t(index[2] + 3);
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    hid_t mem = H5Screate_simple(2, count, nullptr);
    double nan = std::nan("");
    H5Dwrite(ds, H5T_NATIVE_DOUBLE, mem, space, H5P_DEFAULT, &nan);
    H5Sclose(mem);
    H5Sclose(space);
    H5Dclose(ds);
  }
  ScenarioFile file(path_);
  EXPECT_NO_THROW(file.read(0));
  std::string err = error_of([&] { file.read(1); });
  EXPECT_NE(err.find("scenario 'grid-4'"), std::string::npos) << err;
  EXPECT_NE(err.find("'points'"), std::string::npos) << err;
  EXPECT_NE(err.find("non-finite"), std::string::npos) << err;
}

TEST_F(ScenarioIo, FailedWriteLeavesNoFile) {
  std::string out = temp_path("failed.h5");
  std::vector<Scenario> bad = {small_scenario(1), small_scenario(2)};
  bad[1].ego.pop_back();  // fails validate()
  std::string err = error_of([&] { write_scenarios(out, bad); });
  EXPECT_NE(err.find("scenario 'grid-2'"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(out));
  for (auto& entry : std::filesystem::directory_iterator(std::filesystem::temp_directory_path()))
    EXPECT_EQ(entry.path().string().find(out + ".tmp"), std::string::npos) << entry.path();
  std::vector<Scenario> dup = {small_scenario(1), small_scenario(1)};
  EXPECT_NE(error_of([&] { write_scenarios(out, dup); }).find("duplicate scenario id 'grid-1'"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(Snapshot, PadsEgoHistoryAndKeepsAgentsValidNow) {
  Scenario s = small_scenario(7);
  s.map.build_index();
  WorldSnapshot snap = snapshot_from_log(s, 5);
  ASSERT_EQ(snap.ego_history.size(), size_t(kHistoryFrames));
  EXPECT_EQ(snap.ego_history_missing, 15);
  EXPECT_EQ(snap.ego_history[0].x, s.ego[0].x);   // padded from frame 0
  EXPECT_EQ(snap.ego_history[15].x, s.ego[0].x);  // the first real frame
  EXPECT_EQ(snap.ego_history[16].x, s.ego[1].x);
  EXPECT_EQ(snap.ego().x, s.ego[5].x);
  EXPECT_NEAR(snap.time_s, 0.5, 1e-12);
  size_t valid_now = 0;
  for (auto& t : s.tracks) valid_now += t.states[5].valid;
  EXPECT_EQ(snap.agents.size(), valid_now);
  for (auto& a : snap.agents) {
    EXPECT_TRUE(a.now().valid);
    EXPECT_FALSE(a.states[0].valid);  // frame -15 does not exist
  }
  ASSERT_EQ(snap.lights.size(), 4u);
  EXPECT_EQ(snap.light(500), s.lights.state(5, 500));
  EXPECT_EQ(snap.light(12345), LightState::Unknown);
  WorldSnapshot late = snapshot_from_log(s, 40);
  EXPECT_EQ(late.ego_history_missing, 0);
  EXPECT_EQ(late.ego_history[0].x, s.ego[20].x);
  EXPECT_THROW(snapshot_from_log(s, 60), Error);
}
