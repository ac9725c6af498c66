// The data commands: tddm scenes (scenario file -> scene-tensor dataset, the feature builder over
// logged snapshots), tddm stats (normalization statistics) and tddm bench data.
#include <omp.h>

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "data/features.h"
#include "data/grid_scenario.h"
#include "data/loader.h"
#include "data/scenario_io.h"
#include "data/scene_dataset.h"
#include "data/stats.h"
#include "cli/bench_util.h"
#include "cli/cli.h"
#include "util/error.h"
#include "util/files.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/threads.h"

namespace tddm::cli {

namespace {

struct ScenesArgs {
  std::string scenarios, out;
  int every = 1;
  int threads = 0;
  int chunk = 64;
  int deflate = 1;
};

// Scenarios are processed a block at a time in parallel and written in file order, so the output
// does not depend on the thread count.
void run_scenes(const ScenesArgs& a) {
  TDDM_CHECK(a.every >= 1, "--every must be >= 1, got ", a.every);
  set_num_threads(a.threads);
  data::ScenarioFile file(a.scenarios);
  data::SceneWriteOptions opt;
  opt.chunk_samples = a.chunk;
  opt.deflate = a.deflate;
  opt.threads = a.threads;
  data::SceneDatasetWriter writer(a.out, opt);
  const int64_t n = int64_t(file.size());
  const int64_t block = std::max(1, num_threads()) * 2;
  Progress progress(n, "scenes");
  for (int64_t begin = 0; begin < n; begin += block) {
    const int64_t end = std::min(n, begin + block);
    std::vector<std::vector<data::SceneSample>> samples(size_t(end - begin));
    parallel_for_ordered(end - begin, 0, [&](int64_t j) {
      const data::Scenario s = file.read(size_t(begin + j));
      for (int64_t f : data::sample_frames(s, a.every)) samples[size_t(j)].push_back(data::scene_from_log(s, f));
      progress.advance(1);
    });
    for (auto& per_scenario : samples)
      for (auto& sample : per_scenario) writer.add(sample);
  }
  writer.close();
  progress.finish(cat(writer.count(), " samples"));
  std::printf("wrote %lld samples from %lld scenarios to %s\n", (long long)writer.count(), (long long)n, a.out.c_str());
}

struct StatsArgs {
  std::vector<std::string> data;
  std::string out;
  int64_t max_samples = 0;
  int threads = 0;
};

void run_stats(const StatsArgs& a) {
  set_num_threads(a.threads);
  const data::NormStats st = data::compute_stats(a.data, a.max_samples);
  st.save(a.out);
  const auto& traj = st.trajectory;
  std::printf("statistics of %lld samples -> %s (trajectory x mean %.3f, std %.3f)\n", (long long)st.num_samples,
              a.out.c_str(), traj.mean[0], traj.std[0]);
}

// ---- tddm bench data ----

struct BenchArgs {
  std::string data;
  std::vector<int> workers = {1, 2};
  std::vector<std::string> modes = {"raw", "hdf5"};
  int batch = 64;
  int batches = 30;
  bool augment = false;
  int scenarios = 200;
};

// A temporary dataset of grid scenarios (about 150 samples each), when no --data is given.
std::string synthetic_dataset(int num_scenarios, const std::string& dir) {
  const std::string scen = dir + "/bench_scenarios.h5", out = dir + "/bench_scenes.h5";
  {
    data::ScenarioWriter w(scen);
    for (int i = 0; i < num_scenarios; ++i) {
      data::GridScenarioSpec spec;
      spec.seed = uint64_t(i + 1);
      w.add(data::make_grid_scenario(spec));
    }
    w.close();
  }
  const data::ScenarioFile file(scen);
  data::SceneDatasetWriter writer(out);
  for (size_t i = 0; i < file.size(); ++i) {
    const data::Scenario s = file.read(i);
    for (int64_t f : data::sample_frames(s, 10)) writer.add(data::scene_from_log(s, f));
  }
  writer.close();
  return out;
}

void bench_build_scene() {
  data::GridScenarioSpec spec;
  spec.roads = 6;  // 288 lanes
  spec.dynamic_agents = 60;
  const data::Scenario s = data::make_grid_scenario(spec);
  std::vector<data::WorldSnapshot> snaps;
  for (int64_t f = 20; f < 170; f += 5) snaps.push_back(data::snapshot_from_log(s, f));
  size_t k = 0;
  const double sec = median_seconds([&] { data::build_scene(snaps[k++ % snaps.size()]); });
  std::printf("build_scene        %8.1f us/call  (map of %zu lanes, %d agents)\n", sec * 1e6, s.map.lanes.size(),
              spec.dynamic_agents + spec.static_objects);
}

void bench_scenario_io(const std::string& dir) {
  std::vector<data::Scenario> base;
  for (int i = 0; i < 10; ++i) {
    data::GridScenarioSpec spec;
    spec.seed = uint64_t(i + 1);
    spec.dynamic_agents = 47;  // + 8 static = 55 tracks x 250 frames, 200 lanes
    base.push_back(data::make_grid_scenario(spec));
  }
  const int n = 300;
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
  t.reset();
  for (int i = 0; i < 50; ++i) file.read(size_t(i * 37) % file.size());
  const double read_s = t.seconds() / 50;
  std::printf("scenario write     %8.2f ms/scenario (10,000 in %.0f s; %.0f KB each)\n", write_s * 1e3 / n,
              write_s / n * 1e4, double(std::filesystem::file_size(path)) / n / 1e3);
  std::printf("scenario read      %8.2f ms/scenario (one of %d, random access)\n", read_s * 1e3, n);
}

struct LoaderFigures {
  double samples_per_s = 0;
  double decode_ms_per_sample = 0, in_hdf5 = 0;  // share of decoding time inside HDF5's lock
};

LoaderFigures loader_rate(const std::string& data, int workers, data::ChunkReadMode mode, const BenchArgs& a) {
  data::LoaderOptions o;
  o.files = {data};
  o.batch_size = a.batch;
  o.workers = workers;
  o.read_mode = mode;
  o.augment.enabled = a.augment;
  data::Loader loader(o);
  data::SceneBatch b;
  loader.next(b);  // start-up: the workers begin filling the queue
  Timer t;
  int64_t samples = 0;
  for (int i = 0; i < a.batches; ++i) {
    if (!loader.next(b)) loader.next(b);
    samples += b.size;
  }
  LoaderFigures f;
  f.samples_per_s = double(samples) / t.seconds();
  const data::SceneDataset::Timing dt = loader.decode_timing();
  f.decode_ms_per_sample = dt.total_s * 1e3 / double(std::max<int64_t>(1, dt.samples));
  f.in_hdf5 = dt.total_s > 0 ? dt.in_hdf5_s / dt.total_s : 0;
  return f;
}

void run_bench(const BenchArgs& a) {
  const std::string dir = (std::filesystem::temp_directory_path() / cat("tddm_bench_data_", ::getpid())).string();
  std::filesystem::create_directories(dir);
  struct Cleanup {
    std::string dir;
    ~Cleanup() { std::filesystem::remove_all(dir); }
  } cleanup{dir};
  bench_build_scene();
  bench_scenario_io(dir);
  const std::string data = a.data.empty() ? synthetic_dataset(a.scenarios, dir) : a.data;
  const data::SceneDataset d(data);
  std::printf("loader on %s: %lld samples, chunks of %lld, batch %d%s\n", a.data.empty() ? "grid scenes" : data.c_str(),
              (long long)d.size(), (long long)d.chunk_samples(), a.batch, a.augment ? ", augmentation on" : "");
  for (const std::string& mode : a.modes) {
    TDDM_CHECK(mode == "raw" || mode == "hdf5", "--modes: '", mode, "' is neither raw nor hdf5");
    for (int w : a.workers) {
      const LoaderFigures f =
          loader_rate(data, w, mode == "raw" ? data::ChunkReadMode::Raw : data::ChunkReadMode::Hdf5, a);
      // With a share s of decoding serialized by HDF5's lock, n workers decode at most 1 / (s + (1 - s) / n) x faster.
      std::printf("loader %-4s %d worker%s %8.0f samples/s  (decode %.2f ms/sample, %2.0f%% of it inside HDF5's lock: "
                  "2 workers gain at most %.2fx)\n",
                  mode.c_str(), w, w == 1 ? " " : "s", f.samples_per_s, f.decode_ms_per_sample, 100 * f.in_hdf5,
                  1.0 / (f.in_hdf5 + (1 - f.in_hdf5) / 2));
    }
  }
}

}  // namespace

void add_data_commands(CLI::App& app) {
  static ScenesArgs scenes;
  auto* cmd = app.add_subcommand("scenes", "build a scene-tensor dataset from a scenarios file (feature builder)");
  cmd->add_option("--scenarios", scenes.scenarios, "scenarios HDF5 file")->required();
  cmd->add_option("--out", scenes.out, "output scene-tensor HDF5 file")->required();
  cmd->add_option("--every", scenes.every, "one sample every K frames (frames 20, 20+K, ... with 8 s of future)");
  cmd->add_option("--jobs,--threads", scenes.threads, "worker threads (0 = all cores)");
  cmd->add_option("--chunk", scenes.chunk, "samples per HDF5 chunk (64-256)");
  cmd->add_option("--deflate", scenes.deflate, "zlib level 0-9");
  cmd->callback([] { run_scenes(scenes); });

  static StatsArgs stats;
  auto* st = app.add_subcommand("stats", "normalization statistics of scene-tensor datasets (JSON)");
  st->add_option("--data", stats.data, "scene-tensor HDF5 file (repeat for several)")->required();
  st->add_option("--out", stats.out, "output JSON")->required();
  st->add_option("--max-samples", stats.max_samples, "use only the first N samples (0 = all)");
  st->add_option("--jobs,--threads", stats.threads, "threads (0 = all cores)");
  st->callback([] { run_stats(stats); });

  static std::string schema_out;
  auto* sc = app.add_subcommand("schema", "the scene-tensor schema (keys, shapes, dtypes) as JSON, as data/scene_schema.json holds it");
  sc->add_option("--out", schema_out, "write it to this file instead of standard output");
  sc->callback([] {
    if (schema_out.empty()) std::fputs(data::scene_schema_json().c_str(), stdout);
    else write_text_atomic(schema_out, data::scene_schema_json());
  });
}

void add_bench_data(CLI::App& bench) {
  static BenchArgs args;
  auto* cmd = bench.add_subcommand("data", "build_scene, scenario file I/O and loader samples/s");
  cmd->add_option("--data", args.data, "scene-tensor file to load (default: a temporary one from grid scenarios)");
  cmd->add_option("--workers", args.workers, "loader worker counts to measure")->delimiter(',');
  cmd->add_option("--modes", args.modes, "chunk decoding: raw (ours, outside HDF5's lock), hdf5")->delimiter(',');
  cmd->add_option("--batch", args.batch, "batch size");
  cmd->add_option("--batches", args.batches, "batches timed per measurement");
  cmd->add_option("--scenarios", args.scenarios, "grid scenarios in the temporary dataset");
  cmd->add_flag("--augment", args.augment, "with state perturbation");
  cmd->callback([] { run_bench(args); });
}

}  // namespace tddm::cli
