// tddm simulate: closed-loop evaluation of a planner over a scenario file (nuPlan's CLS rules).
// tddm split: a benchmark split rebuilt from its spec in experiments/splits (world/split.h).
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "data/scenario_io.h"
#include "sim/evaluate.h"
#include "sim/registry.h"
#include "sim/render_worst.h"
#include "cli/cli.h"
#include "util/config.h"
#include "util/dist.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"
#include "util/threads.h"
#include "world/generate.h"
#include "world/split.h"

namespace tddm::cli {

namespace {

struct SimulateArgs {
  std::string planner, model, scenarios, mode = "nr", out;
  int jobs = 0;
  size_t limit = 0;
  std::string only;  // comma-separated scenario ids; empty = all
  int renders = 10;
  std::vector<std::string> overrides;
};

void write_results(const std::string& dir, const std::vector<sim::ScenarioResult>& results) {
  std::string lines;
  for (const auto& r : results) lines += sim::result_to_json(r).dump() + "\n";
  write_text_atomic(dir + "/results.jsonl", lines);
}

void run_simulate(const SimulateArgs& a) {
  const sim::SimMode mode = sim::parse_sim_mode(a.mode);
  TDDM_CHECK(a.jobs >= 0, "--jobs must be >= 0, got ", a.jobs);
  const int jobs = a.jobs > 0 ? a.jobs : num_threads();
  const sim::PlannerArgs planner_args{a.model, a.overrides};
  make_planner(a.planner, planner_args);  // fail early on an unknown planner or a bad override
  data::ScenarioFile file(a.scenarios);
  std::vector<size_t> indices;
  std::istringstream ids(a.only);
  for (std::string id; std::getline(ids, id, ',');) {
    const int64_t i = file.index_of(id);
    TDDM_CHECK(i >= 0, "--only: no scenario '", id, "' in ", a.scenarios);
    indices.push_back(size_t(i));
  }
  for (size_t i = 0; a.only.empty() && i < file.size() && (a.limit == 0 || i < a.limit); ++i) indices.push_back(i);
  make_dirs(a.out);

  sim::EvaluationOptions options;
  options.sim.mode = mode;
  options.jobs = jobs;
  Timer timer;
  const auto results = sim::evaluate_planner(file, indices, a.planner, planner_args, options);
  const double seconds = timer.seconds();
  if (dist::world().rank != 0) return;  // under MPI every rank holds all results; rank 0 writes them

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
                          {"ranks", dist::world().size},
                          {"wall_seconds", seconds},
                          {"planner_seconds", planner_seconds}};
  if (!counters.empty()) extra["planner_counters"] = counters;
  write_results(a.out, results);
  write_text_atomic(a.out + "/summary.json", sim::summary_to_json(summary, a.planner, mode, extra).dump(2) + "\n");
  const std::string preamble = cat("Scenarios: `", a.scenarios, "` (", results.size(), ", world version ",
                                   file.world_version(), "), jobs ", jobs, ", ",
                                   format_duration(seconds), " wall clock.");
  write_text_atomic(a.out + "/summary.md", sim::summary_to_markdown(summary, a.planner, mode, preamble));
  sim::render_worst(file, results, a.planner, planner_args, options, cat(a.planner, " ", a.mode), a.out + "/renders", a.renders);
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

void run_split(const SplitArgs& a) {
  const std::string spec_path = cat(a.specs_dir, "/", a.name, ".json");
  TDDM_CHECK(file_exists(spec_path), "unknown split '", a.name, "': no ", spec_path);
  const world::SplitSpec spec = world::read_split_spec(spec_path);
  TDDM_CHECK(a.world_version == world::kWorldVersion, "split: world version '", a.world_version,
             "' is not made by this build (it makes version ", world::kWorldVersion,
             "; check out the commit whose world/generate.h names that version)");
  TDDM_CHECK(spec.name == a.name, spec_path, ": key 'name' is '", spec.name, "', expected '", a.name, "'");
  const nlohmann::json m = world::build_split(spec, spec_path, a.out, a.jobs > 0 ? a.jobs : num_threads());
  std::printf("split %s: %zu scenarios (%d per type) in %s/scenarios.h5; generated in %.1f s", spec.name.c_str(),
              m["scenarios"].size(), spec.per_type, a.out.c_str(), m["generate_seconds"].get<double>());
  if (spec.selection != "all")
    std::printf(", PDM-Closed NR over the %zu-scenario pool in %.1f s (pool %.2f, kept %.2f)", m["pool"].size(),
                m["evaluate_seconds"].get<double>(), m["pdm_closed_nr_pool_mean"].get<double>(),
                m["pdm_closed_nr_kept_mean"].get<double>());
  std::printf("\n");
}

}  // namespace

void add_sim_commands(CLI::App& app) {
  static SimulateArgs sim_args;
  auto* cmd = app.add_subcommand("simulate", "closed-loop simulation of a planner, scored with nuPlan's CLS rules");
  cmd->add_option("--planner", sim_args.planner, "log-replay | constant-velocity | idm | pdm-closed | tddm | tddm-hybrid")->required();
  cmd->add_option("--model", sim_args.model, "model directory (learnt planners)");
  cmd->add_option("--scenarios", sim_args.scenarios, "scenarios HDF5 file")->required();
  cmd->add_option("--mode", sim_args.mode, "nr (logged agents) or r (IDM agents)");
  cmd->add_option("--out", sim_args.out, "output directory")->required();
  cmd->add_option("--jobs", sim_args.jobs, "worker threads (0 = all cores)");
  auto* limit = cmd->add_option("--limit", sim_args.limit, "only the first N scenarios (0 = all)");
  cmd->add_option("--only", sim_args.only, "only these scenario ids (comma-separated), in this order")->excludes(limit);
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
