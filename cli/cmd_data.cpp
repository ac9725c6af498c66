// The data commands: tddm scenes (scenario file -> scene-tensor dataset, the feature builder over
// logged snapshots), tddm stats (normalization statistics) and tddm schema.
#include <cstdio>
#include <string>
#include <vector>

#include "data/scenes_from_scenarios.h"
#include "data/stats.h"
#include "cli/cli.h"
#include "util/error.h"
#include "util/files.h"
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

void run_scenes(const ScenesArgs& a) {
  data::ScenesFromScenariosOptions o;
  o.every = a.every;
  o.threads = a.threads;
  o.write.chunk_samples = a.chunk;
  o.write.deflate = a.deflate;
  const data::ScenesWritten w = data::write_scenes_from_scenarios(a.scenarios, a.out, o);
  std::printf("wrote %lld samples from %lld scenarios to %s\n", (long long)w.samples, (long long)w.scenarios, a.out.c_str());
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

}  // namespace

void add_data_commands(CLI::App& app) {
  static ScenesArgs scenes;
  auto* cmd = app.add_subcommand("scenes", "build a scene-tensor dataset from a scenarios file (feature builder)");
  cmd->add_option("--scenarios", scenes.scenarios, "scenarios HDF5 file")->required();
  cmd->add_option("--out", scenes.out, "output scene-tensor HDF5 file")->required();
  cmd->add_option("--every", scenes.every, "one sample every K frames (frames 20, 20+K, ... with 8 s of future)");
  cmd->add_option("--jobs,--threads", scenes.threads, "worker threads (0 = all cores)");
  cmd->add_option("--chunk", scenes.chunk, "samples per HDF5 chunk (64-256)")->check(CLI::Range(1, 65536));
  cmd->add_option("--deflate", scenes.deflate, "zlib level 0-9")->check(CLI::Range(0, 9));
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

}  // namespace tddm::cli
