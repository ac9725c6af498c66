#include "bench/data.h"

#include <unistd.h>

#include <filesystem>

#include "data/features.h"
#include "data/grid_scenario.h"
#include "data/loader.h"
#include "data/scenario_io.h"
#include "data/scene_dataset.h"
#include "data/scenes_from_scenarios.h"
#include "util/error.h"

namespace tddm::bench {

namespace {

BuildSceneFigure bench_build_scene(const TimingOptions& timing) {
  data::GridScenarioSpec spec;
  spec.roads = 6;  // 288 lanes
  spec.dynamic_agents = 60;
  const data::Scenario s = data::make_grid_scenario(spec);
  std::vector<data::WorldSnapshot> snaps;
  for (int64_t f = 20; f < 170; f += 5) snaps.push_back(data::snapshot_from_log(s, f));
  size_t k = 0;
  const double sec = median_seconds([&] { data::build_scene(snaps[k++ % snaps.size()]); }, timing);
  return {sec * 1e6, s.map.lanes.size(), spec.dynamic_agents + spec.static_objects};
}

ScenarioIoFigure bench_scenario_io(const std::string& dir, int n) {
  std::vector<data::Scenario> base;
  for (int i = 0; i < 10; ++i) {
    data::GridScenarioSpec spec;
    spec.seed = uint64_t(i + 1);
    spec.dynamic_agents = 47;  // + 8 static = 55 tracks x 250 frames, 200 lanes
    base.push_back(data::make_grid_scenario(spec));
  }
  const std::string path = dir + "/bench_io.h5";
  Timer t;
  {
    data::ScenarioWriter w(path);
    for (int i = 0; i < n; ++i) {
      data::Scenario s = base[size_t(i) % base.size()];
      s.id = cat("s", i);
      w.add(s);
    }
    w.close();
  }
  const double write_s = t.seconds();
  const data::ScenarioFile file(path);
  const int reads = std::min(50, n);
  t.reset();
  for (int i = 0; i < reads; ++i) file.read(size_t(i * 37) % file.size());
  const double read_s = t.seconds() / reads;
  return {n, write_s * 1e3 / n, read_s * 1e3, double(std::filesystem::file_size(path)) / n / 1e3};
}

LoaderRow loader_rate(const std::string& data, const std::string& mode, int workers, const DataBenchOptions& o) {
  data::LoaderOptions lo;
  lo.files = {data};
  lo.batch_size = o.batch;
  lo.workers = workers;
  lo.read_mode = mode == "raw" ? data::ChunkReadMode::Raw : data::ChunkReadMode::Hdf5;
  lo.augment.enabled = o.augment;
  data::Loader loader(lo);
  data::SceneBatch b;
  loader.next(b);  // start-up: the workers begin filling the queue
  Timer t;
  int64_t samples = 0;
  for (int i = 0; i < o.batches; ++i) {
    if (!loader.next(b)) loader.next(b);  // an epoch boundary
    samples += b.size;
  }
  LoaderRow r{mode, workers, double(samples) / t.seconds(), 0, 0};
  const data::SceneDataset::Timing dt = loader.decode_timing();
  r.decode_ms_per_sample = dt.total_s * 1e3 / double(std::max<int64_t>(1, dt.samples));
  r.in_hdf5 = dt.total_s > 0 ? dt.in_hdf5_s / dt.total_s : 0;
  return r;
}

}  // namespace

int64_t write_grid_scene_dataset(int scenarios, const std::string& dir, const std::string& out) {
  const std::string scen = dir + "/bench_scenarios.h5";
  {
    data::ScenarioWriter w(scen);
    for (int i = 0; i < scenarios; ++i) {
      data::GridScenarioSpec spec;
      spec.seed = uint64_t(i + 1);
      w.add(data::make_grid_scenario(spec));
    }
    w.close();
  }
  data::ScenesFromScenariosOptions o;
  o.every = 10;
  o.progress = false;
  return data::write_scenes_from_scenarios(scen, out, o).samples;
}

DataBench run_data_bench(const DataBenchOptions& o) {
  TDDM_CHECK(o.batch >= 1 && o.batches >= 1 && o.scenarios >= 1 && o.io_scenarios >= 1,
             "bench data: --batch, --batches, --scenarios must be at least 1");
  for (const std::string& mode : o.modes)
    TDDM_CHECK(mode == "raw" || mode == "hdf5", "--modes: '", mode, "' is neither raw nor hdf5");
  const std::string dir = (std::filesystem::temp_directory_path() / cat("tddm_bench_data_", ::getpid())).string();
  std::filesystem::create_directories(dir);
  struct Cleanup {
    std::string dir;
    ~Cleanup() { std::filesystem::remove_all(dir); }
  } cleanup{dir};
  DataBench out;
  out.build_scene = bench_build_scene(o.timing);
  out.scenario_io = bench_scenario_io(dir, o.io_scenarios);
  std::string data = o.data;
  if (data.empty()) {
    data = dir + "/bench_scenes.h5";
    write_grid_scene_dataset(o.scenarios, dir, data);
  }
  out.loaded = o.data.empty() ? "grid scenes" : o.data;
  const data::SceneDataset d(data);
  out.samples = d.size();
  out.chunk_samples = d.chunk_samples();
  for (const std::string& mode : o.modes)
    for (int w : o.workers) out.loader.push_back(loader_rate(data, mode, w, o));
  return out;
}

}  // namespace tddm::bench
