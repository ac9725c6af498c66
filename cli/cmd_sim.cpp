// tddm simulate: closed-loop evaluation of a planner over a scenario file (nuPlan's CLS rules).
// tddm split: the fixed benchmark splits (val14, test14-random, test14-hard) rebuilt from the seeds
// in experiments/splits/*.json through the world generator.
#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "data/scenario_io.h"
#include "data/scenario_types.h"
#include "sim/evaluate.h"
#include "sim/registry.h"
#include "sim/render_run.h"
#include "cli/cli.h"
#include "util/config.h"
#include "util/error.h"
#include "util/files.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/threads.h"
#include "world/generate.h"

namespace tddm::cli {

namespace {

struct SimulateArgs {
  std::string planner, model, scenarios, mode = "nr", out;
  int jobs = 0;
  size_t limit = 0;
  int renders = 10;
  std::vector<std::string> overrides;
};

void write_results(const std::string& dir, const std::vector<sim::ScenarioResult>& results) {
  std::string lines;
  for (const auto& r : results) lines += sim::result_to_json(r).dump() + "\n";
  write_text_atomic(dir + "/results.jsonl", lines);
}

// The ego's simulated states, one CSV row per step (what the comfort and progress metrics read).
void write_ego_states(const sim::SimLog& log, const std::string& path) {
  std::string text = "step,t,x,y,heading,vx,vy,ax,ay,steering,yaw_rate\n";
  char row[256];
  for (size_t k = 0; k < log.ego.size(); ++k) {
    const data::EgoState& e = log.ego[k];
    std::snprintf(row, sizeof row, "%zu,%.1f,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.4f,%.5f,%.5f\n", k, log.dt * double(k), e.x, e.y,
                  e.heading, e.vx, e.vy, e.ax, e.ay, e.steering, e.yaw_rate);
    text += row;
  }
  write_text_atomic(path, text);
}

// Re-simulates the n worst scenarios (runs are deterministic) and draws them, with their ego states.
void render_worst(const data::ScenarioFile& file, const std::vector<sim::ScenarioResult>& results,
                  const SimulateArgs& a, const sim::EvaluationOptions& options) {
  if (a.renders <= 0 || results.empty()) return;
  const std::string dir = a.out + "/renders";
  make_dirs(dir);
  // One thread, as in the simulation's workers: a nested team is slower at batch 1 and stalls
  // badly when other jobs share the cores.
  const int threads_before = omp_get_max_threads();
  omp_set_num_threads(1);
  auto planner = sim::make_planner(a.planner, {a.model, a.overrides});
  int rank = 0;
  for (size_t i : sim::worst_results(results, size_t(a.renders))) {
    const auto& r = results[i];
    const data::Scenario s = file.read(r.index);
    const sim::SimRun run = sim::simulate(s, *planner, options.sim);
    const sim::ScenarioMetrics m = sim::evaluate_metrics(run.log, options.metrics);
    char name[32];
    std::snprintf(name, sizeof name, "%02d-", ++rank);
    sim::render_run(run.log, m, cat(a.planner, " ", a.mode, ": ", s.id, " (", s.type, ")"),
                    cat(dir, "/", name, s.id, ".svg"));
    write_ego_states(run.log, cat(dir, "/", name, s.id, ".csv"));
  }
  omp_set_num_threads(threads_before);
}

void run_simulate(const SimulateArgs& a) {
  const sim::SimMode mode = sim::parse_sim_mode(a.mode);
  TDDM_CHECK(a.jobs >= 0, "--jobs must be >= 0, got ", a.jobs);
  const int jobs = a.jobs > 0 ? a.jobs : num_threads();
  const sim::PlannerArgs planner_args{a.model, a.overrides};
  make_planner(a.planner, planner_args);  // fail early on an unknown planner or a bad override
  data::ScenarioFile file(a.scenarios);
  std::vector<size_t> indices;
  for (size_t i = 0; i < file.size() && (a.limit == 0 || i < a.limit); ++i) indices.push_back(i);
  make_dirs(a.out);

  sim::EvaluationOptions options;
  options.sim.mode = mode;
  options.jobs = jobs;
  Timer timer;
  const auto results = sim::evaluate_planner(file, indices, a.planner, planner_args, options);
  const double seconds = timer.seconds();

  double planner_seconds = 0;
  std::map<std::string, double> counters;
  for (const auto& r : results) {
    planner_seconds += r.planner_seconds;
    for (const auto& [key, value] : r.planner_counters) counters[key] += value;
  }
  const sim::Summary summary = sim::summarize(results);
  nlohmann::json extra = {{"scenario_file", a.scenarios},
                          {"world_version", file.world_version()},
                          {"overrides", a.overrides},
                          {"model", a.model},
                          {"jobs", jobs},
                          {"wall_seconds", seconds},
                          {"planner_seconds", planner_seconds}};
  if (!counters.empty()) extra["planner_counters"] = counters;
  write_results(a.out, results);
  write_text_atomic(a.out + "/summary.json", sim::summary_to_json(summary, a.planner, mode, extra).dump(2) + "\n");
  const std::string preamble = cat("Scenarios: `", a.scenarios, "` (", results.size(), ", world version ",
                                   file.world_version(), "), jobs ", jobs, ", ",
                                   format_duration(seconds), " wall clock.");
  write_text_atomic(a.out + "/summary.md", sim::summary_to_markdown(summary, a.planner, mode, preamble));
  render_worst(file, results, a, options);
  std::printf("%s %s: score %.2f over %zu scenarios in %.1f s (%.3f s per scenario per job, planner %.1f%%)\n",
              a.planner.c_str(), a.mode.c_str(), summary.score, results.size(), seconds,
              results.empty() ? 0.0 : seconds * jobs / double(results.size()),
              seconds > 0 ? 100.0 * planner_seconds / (seconds * jobs) : 0.0);
  std::printf("wrote %s/{results.jsonl,summary.json,summary.md,renders/}\n", a.out.c_str());
}


// ---- tddm split ----

struct SplitArgs {
  std::string name, out, specs_dir = "experiments/splits", world_version = world::kWorldVersion;
  int jobs = 0;
};

// A split as experiments/splits/<name>.json fixes it.
struct SplitSpec {
  std::string name;
  uint64_t seed = 0;
  int per_type = 20;       // scenarios kept per type
  int pool_per_type = 20;  // scenarios generated per type (> per_type: select the hardest)
  std::string selection;   // "all" or "lowest_pdm_closed_nr"
  std::vector<int> types;  // indices into kScenarioTypes
};

SplitSpec read_split_spec(const std::string& path) {
  const json j = load_json_file(path);
  const json defaults = {{"name", ""},          {"description", ""}, {"seed", 0},    {"per_type", 20},
                         {"pool_per_type", 20}, {"selection", "all"}, {"types", json::array()}};
  const json c = resolve_config(defaults, j, path);
  SplitSpec s;
  s.name = c["name"].get<std::string>();
  s.seed = c["seed"].get<uint64_t>();
  s.per_type = c["per_type"].get<int>();
  s.pool_per_type = c["pool_per_type"].get<int>();
  s.selection = c["selection"].get<std::string>();
  std::vector<std::string> names = c["types"].get<std::vector<std::string>>();
  if (names.empty()) names.assign(data::kScenarioTypes.begin(), data::kScenarioTypes.end());
  s.types = world::parse_types(names);
  TDDM_CHECK(s.seed != 0, path, ": key 'seed' must be set (non-zero)");
  TDDM_CHECK(s.per_type >= 1 && s.pool_per_type >= s.per_type, path, ": need 1 <= per_type <= pool_per_type");
  TDDM_CHECK(s.selection == "all" || s.selection == "lowest_pdm_closed_nr", path, ": key 'selection' must be 'all' or "
             "'lowest_pdm_closed_nr', got '", s.selection, "'");
  TDDM_CHECK(s.selection != "all" || s.pool_per_type == s.per_type, path, ": selection 'all' keeps the whole pool, so "
             "pool_per_type must equal per_type");
  return s;
}

// Generator index of attempt k of type slot t: a scenario's seed and id follow from (seed, index).
int64_t split_index(int type_slot, int64_t k) { return int64_t(type_slot) * 100000 + k; }

struct PoolEntry {
  int type_slot = 0;
  int64_t k = 0;
  std::string id;
};

// Generates pool_per_type accepted scenarios of every type into `pool_path`, in rounds: each round
// asks for the missing count of every type at the next attempt indices, generates them in parallel
// and keeps, per type, the accepted ones in index order. The pool is the same for any job count.
std::vector<PoolEntry> generate_pool(const SplitSpec& spec, const std::string& pool_path, int jobs) {
  const int n_types = int(spec.types.size());
  std::vector<int> have(size_t(n_types), 0);
  std::vector<int64_t> next_k(size_t(n_types), 0);
  std::vector<PoolEntry> entries;
  data::ScenarioWriter writer(pool_path);
  writer.set_world_version(world::kWorldVersion);
  Progress progress(int64_t(n_types) * spec.pool_per_type, cat("generate ", spec.name));
  for (int round = 0; round < 8; ++round) {
    std::vector<PoolEntry> batch;
    for (int t = 0; t < n_types; ++t)
      for (int i = have[size_t(t)]; i < spec.pool_per_type; ++i) {
        const int64_t k = next_k[size_t(t)]++;
        const int64_t index = split_index(t, k);
        batch.push_back({t, k, world::scenario_id(spec.seed, index)});
      }
    if (batch.empty()) break;
    // Blocks of a few per thread keep memory bounded; results are written in batch order.
    const size_t block = size_t(std::max(1, jobs)) * 4;
    for (size_t begin = 0; begin < batch.size(); begin += block) {
      const size_t end = std::min(batch.size(), begin + block);
      std::vector<world::GeneratedScenario> made(end - begin);
      parallel_for_ordered(int64_t(end - begin), std::max(1, jobs), [&](int64_t j) {
        const PoolEntry& e = batch[begin + size_t(j)];
        try {
          made[size_t(j)] = world::generate_scenario(world::scenario_seed(spec.seed, split_index(e.type_slot, e.k)),
                                                     spec.types[size_t(e.type_slot)], e.id);
        } catch (const std::exception& ex) {
          fail("split '", spec.name, "': scenario ", e.id, ": ", ex.what());
        }
      });
      for (size_t i = begin; i < end; ++i) {
        const PoolEntry& e = batch[i];
        if (!made[i - begin].ok || have[size_t(e.type_slot)] >= spec.pool_per_type) continue;
        writer.add(made[i - begin].scenario);
        entries.push_back(e);
        ++have[size_t(e.type_slot)];
        progress.advance(1);
      }
    }
  }
  writer.close();
  progress.finish();
  for (int t = 0; t < n_types; ++t)
    TDDM_CHECK(have[size_t(t)] == spec.pool_per_type, "split '", spec.name, "': only ", have[size_t(t)], " of ",
               spec.pool_per_type, " scenarios of type ", data::kScenarioTypes[size_t(spec.types[size_t(t)])],
               " passed the generator's checks after ", next_k[size_t(t)], " attempts");
  return entries;
}

void run_split(const SplitArgs& a) {
  const std::string spec_path = cat(a.specs_dir, "/", a.name, ".json");
  TDDM_CHECK(file_exists(spec_path), "unknown split '", a.name, "': no ", spec_path);
  const SplitSpec spec = read_split_spec(spec_path);
  TDDM_CHECK(a.world_version == world::kWorldVersion, "split: world version '", a.world_version,
             "' is not made by this build (it makes version ", world::kWorldVersion,
             "; check out the commit whose world/generate.h names that version)");
  TDDM_CHECK(spec.name == a.name, spec_path, ": key 'name' is '", spec.name, "', expected '", a.name, "'");
  const int jobs = a.jobs > 0 ? a.jobs : num_threads();
  make_dirs(a.out);
  Timer timer;
  const std::string pool_path = a.out + "/pool.h5";
  const std::vector<PoolEntry> pool = generate_pool(spec, pool_path, jobs);
  const double generate_seconds = timer.seconds();

  // Per type, the pool positions kept: all, or the per_type lowest PDM-Closed NR scores (ties: index order).
  std::vector<double> pdm_score(pool.size(), -1.0);
  std::vector<size_t> keep;
  double evaluate_seconds = 0;
  auto pool_file_owner = std::make_unique<data::ScenarioFile>(pool_path);
  const data::ScenarioFile& pool_file = *pool_file_owner;
  if (spec.selection == "lowest_pdm_closed_nr") {
    Timer eval_timer;
    std::vector<size_t> all(pool.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    sim::EvaluationOptions options;
    options.jobs = jobs;
    const auto results = sim::evaluate_planner(pool_file, all, "pdm-closed", {}, options);
    for (size_t i = 0; i < results.size(); ++i) pdm_score[i] = results[i].metrics.score;
    evaluate_seconds = eval_timer.seconds();
  }
  for (int t = 0; t < int(spec.types.size()); ++t) {
    std::vector<size_t> of_type;
    for (size_t i = 0; i < pool.size(); ++i)
      if (pool[i].type_slot == t) of_type.push_back(i);
    std::stable_sort(of_type.begin(), of_type.end(), [&](size_t x, size_t y) { return pdm_score[x] < pdm_score[y]; });
    of_type.resize(size_t(spec.per_type));
    std::sort(of_type.begin(), of_type.end());
    keep.insert(keep.end(), of_type.begin(), of_type.end());
  }

  data::ScenarioWriter writer(a.out + "/scenarios.h5");
  writer.set_world_version(pool_file.world_version());
  json manifest = {{"world_version", pool_file.world_version()},
                   {"name", spec.name},
                   {"seed", spec.seed},
                   {"per_type", spec.per_type},
                   {"pool_per_type", spec.pool_per_type},
                   {"selection", spec.selection},
                   {"spec", spec_path},
                   {"generate_seconds", generate_seconds},
                   {"evaluate_seconds", evaluate_seconds}};
  json scenarios = json::array();
  for (size_t i : keep) {
    writer.add(pool_file.read(i));
    json e = {{"id", pool[i].id}, {"type", data::kScenarioTypes[size_t(spec.types[size_t(pool[i].type_slot)])]},
              {"generator_index", split_index(pool[i].type_slot, pool[i].k)}};
    if (pdm_score[i] >= 0) e["pdm_closed_nr_score"] = pdm_score[i];
    scenarios.push_back(e);
  }
  writer.close();
  manifest["scenarios"] = scenarios;
  if (spec.selection != "all") {
    // The whole pool's scores, so that the selection can be checked without regenerating it.
    double pool_mean = 0, kept_mean = 0;
    json scored = json::array();
    for (size_t i = 0; i < pool.size(); ++i) {
      pool_mean += pdm_score[i];
      scored.push_back({{"id", pool[i].id}, {"pdm_closed_nr_score", pdm_score[i]}});
    }
    for (size_t i : keep) kept_mean += pdm_score[i];
    manifest["pdm_closed_nr_pool_mean"] = 100.0 * pool_mean / double(pool.size());
    manifest["pdm_closed_nr_kept_mean"] = 100.0 * kept_mean / double(keep.size());
    manifest["pool"] = scored;
  }
  write_text_atomic(a.out + "/split.json", manifest.dump(2) + "\n");
  pool_file_owner.reset();
  std::filesystem::remove(pool_path);
  std::printf("split %s: %zu scenarios (%d per type) in %s/scenarios.h5; generated in %.1f s", spec.name.c_str(),
              keep.size(), spec.per_type, a.out.c_str(), generate_seconds);
  if (spec.selection != "all")
    std::printf(", PDM-Closed NR over the %zu-scenario pool in %.1f s (pool %.2f, kept %.2f)", pool.size(), evaluate_seconds,
                manifest["pdm_closed_nr_pool_mean"].get<double>(), manifest["pdm_closed_nr_kept_mean"].get<double>());
  std::printf("\n");
}

}  // namespace

void add_sim_commands(CLI::App& app) {
  static SimulateArgs sim_args;
  auto* cmd = app.add_subcommand("simulate", "closed-loop simulation of a planner, scored with nuPlan's CLS rules");
  cmd->add_option("--planner", sim_args.planner, "log-replay | constant-velocity | idm | pdm-closed | tddm")->required();
  cmd->add_option("--model", sim_args.model, "model directory (learnt planners)");
  cmd->add_option("--scenarios", sim_args.scenarios, "scenarios HDF5 file")->required();
  cmd->add_option("--mode", sim_args.mode, "nr (logged agents) or r (IDM agents)");
  cmd->add_option("--out", sim_args.out, "output directory")->required();
  cmd->add_option("--jobs", sim_args.jobs, "worker threads (0 = all cores)");
  cmd->add_option("--limit", sim_args.limit, "only the first N scenarios (0 = all)");
  cmd->add_option("--renders", sim_args.renders, "SVG renders (and ego-state CSVs) of the N worst scenarios");
  cmd->add_option("overrides", sim_args.overrides, "planner config overrides key=value");
  cmd->callback([] { run_simulate(sim_args); });

  static SplitArgs split_args;
  auto* split = app.add_subcommand("split", "build a benchmark split (val14, test14-random, test14-hard) from its seeds");
  split->add_option("--name", split_args.name, "split name: experiments/splits/<name>.json")->required();
  split->add_option("--out", split_args.out, "output directory (scenarios.h5, split.json)")->required();
  split->add_option("--jobs", split_args.jobs, "worker threads (0 = all cores)");
  split->add_option("--specs", split_args.specs_dir, "directory of split specs");
  split->add_option("--world-version", split_args.world_version,
                    "the world version to build (only the one this build makes; default: it)");
  split->callback([] { run_split(split_args); });
}

}  // namespace tddm::cli
