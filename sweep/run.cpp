// The sweep loop: for each (cell, seed) not in the ledger, train (or reuse, or resume) its model,
// export it, simulate it on every target and mode, and append its ledger line.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>

#include "data/scenario_io.h"
#include "infer/planner.h"
#include "sim/evaluate.h"
#include "sweep/sweep.h"
#include "train/stages.h"
#include "train/export.h"
#include "train/stages.h"
#include "util/dist.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"
#include "util/threads.h"

namespace tddm::sweep {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// Assumed until the ledger holds measured figures of this sweep (2-core machine, small model).
constexpr double kAssumedSamplesPerS = 80.0;
constexpr double kAssumedScenarioSeconds = 4.0;  // per scenario and mode on one job

// `git rev-parse` of the working directory ("unknown" outside a checkout), "-dirty" with changes.
std::string current_commit() {
  auto run = [](const char* cmd) {
    std::string out;
    if (FILE* p = ::popen(cmd, "r")) {
      char buf[128];
      while (std::fgets(buf, sizeof buf, p)) out += buf;
      if (::pclose(p) != 0) return std::string();
    }
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    return out;
  };
  std::string head = run("git rev-parse --short=12 HEAD 2>/dev/null");
  if (head.empty()) return "unknown";
  if (!run("git status --porcelain --untracked-files=no 2>/dev/null").empty()) head += "-dirty";
  return head;
}

// A torn last line (a killed append) is cut off before anything is appended after it.
void repair_ledger(const std::string& path) {
  if (!file_exists(path)) return;
  const std::string text = read_text(path);
  if (text.empty() || text.back() == '\n') return;
  read_ledger(path);  // warns; throws if a line before the last is broken
  write_text_atomic(path, text.substr(0, text.rfind('\n') + 1));
}

// One (cell, seed) resolved: its training config, and what names its model and its evaluation.
struct Job {
  size_t cell = 0;
  int seed_index = 0;
  uint64_t seed = 0;
  train::TrainConfig train;  // without the cell's sampler keys
  json inference;            // the cell's whole sampler section (its file's, then its grid values)
  std::string train_hash, eval_key;
};

Job resolve_job(const Cell& cell, size_t index, int seed_index, const SweepOptions& o,
                const std::vector<EvalTarget>& targets) {
  Job j;
  j.cell = index;
  j.seed_index = seed_index;
  std::vector<std::string> ov = cell.training_overrides();
  j.seed = train::load_train_config(cell.config, ov).seed + uint64_t(seed_index);
  ov.push_back(cat("seed=", j.seed));
  if (o.threads > 0) ov.push_back(cat("threads=", o.threads));
  j.train = train::load_train_config(cell.config, ov);
  std::vector<std::string> all = ov;
  for (const auto& s : cell.sampler_overrides()) all.push_back(s);
  j.inference = train::load_train_config(cell.config, all).resolved.at("inference");  // checks the sampler keys
  j.train_hash = training_hash(j.train.resolved);
  json key = {{"train", j.train_hash}, {"inference", j.inference}, {"modes", o.modes}};
  for (const auto& t : targets) key["eval"].push_back(t.file);
  j.eval_key = fnv1a_hex(key.dump());
  return j;
}

bool in_ledger(const std::vector<json>& ledger, const std::string& eval_key) {
  for (const auto& l : ledger)
    if (l.value("eval_key", "") == eval_key && l.value("numerics_version", "") == kNumericsVersion) return true;
  return false;
}

// Trains the job's model unless its folder exists (another cell of the same training, or an earlier
// run); a started run without a model folder (a checkpoint, or a staged run's config) was killed: it
// resumes. Returns the seconds
// trained in this call, or -1 when the training stopped early (interrupted).
double ensure_model(const Job& j, const std::string& run_dir, const SweepOptions& o, json& info) {
  const std::string model_dir = run_dir + "/model";
  info["trained"] = false;
  const bool done = file_exists(model_dir + "/config.json");
  const bool resume = !done && train::run_started(run_dir);
  dist::barrier();  // under MPI every rank has looked before rank 0 writes anything
  if (done) return 0.0;
  const train::TrainResult r = train::train_run(j.train, run_dir, resume, o.stop_after_steps);
  if (r.interrupted) return -1.0;
  if (dist::world().rank == 0) train::export_model_folder(run_dir, model_dir);
  dist::barrier();  // the other ranks read the exported folder next
  info["trained"] = true;
  info["resumed"] = resume;
  info["steps"] = r.steps;
  info["samples_per_s"] = r.samples_per_s;
  return r.seconds;
}

// inference.KEY=VALUE for every sampler key of the cell that differs from the model folder's own.
std::vector<std::string> sampler_overrides(const json& inference, const std::string& model_dir) {
  const json stored = load_json_file(model_dir + "/config.json").at("inference");
  std::vector<std::string> out;
  for (const auto& [k, v] : inference.items())
    if (!stored.contains(k) || stored.at(k) != v) out.push_back(cat("inference.", k, "=", v.dump()));
  return out;
}

json evaluate(const Job& j, const std::string& model_dir, const std::vector<EvalTarget>& targets,
              const SweepOptions& o, const std::string& eval_dir, double& seconds) {
  Timer timer;
  const sim::PlannerArgs args{model_dir, sampler_overrides(j.inference, model_dir)};
  json evals = json::object();
  for (const auto& t : targets) {
    data::ScenarioFile file(t.file);
    std::vector<size_t> indices(file.size());
    for (size_t i = 0; i < indices.size(); ++i) indices[i] = i;
    for (const auto& mode : o.modes) {
      sim::EvaluationOptions eo;
      eo.sim.mode = sim::parse_sim_mode(mode);
      eo.jobs = o.jobs > 0 ? o.jobs : num_threads();
      eo.progress = o.progress && dist::world().rank == 0;
      const auto results = sim::evaluate_planner(file, indices, "tddm", args, eo);  // under MPI: sharded, all results on every rank
      const sim::Summary s = sim::summarize(results);
      const std::string dir = cat(eval_dir, "/", t.name, "-", mode);
      if (dist::world().rank == 0) {
        make_dirs(dir);
        std::string lines;
        for (const auto& r : results) lines += sim::result_to_json(r).dump() + "\n";
        write_text_atomic(dir + "/results.jsonl", lines);
      }
      json scores = json::array(), types = json::object();
      for (const auto& r : results) scores.push_back(std::round(r.metrics.score * 1e4) / 1e4);
      for (const auto& ty : s.types) types[ty.type] = std::round(ty.score * 100) / 100;
      evals[t.name][mode] = {{"file", t.file},       {"world_version", file.world_version()},
                             {"score", s.score},     {"ci95", s.score_ci95},
                             {"scenarios", s.count}, {"scenario_scores", scores},
                             {"types", types}};
    }
  }
  seconds = timer.seconds();
  return evals;
}

// Projected wall time of what is left, from this sweep's measured figures where the ledger has them.
void print_projection(const std::vector<Job>& todo, const std::vector<json>& ledger, const std::vector<EvalTarget>& targets,
                      const SweepOptions& o, const std::string& runs_dir) {
  double sps = 0, eval_per = 0;
  int n_sps = 0, n_eval = 0;
  for (const auto& l : ledger) {
    if (l.value("trained", false) && l.value("samples_per_s", 0.0) > 0) sps += l["samples_per_s"].get<double>(), ++n_sps;
    if (l.value("eval_units", 0.0) > 0) eval_per += l["eval_seconds"].get<double>() / l["eval_units"].get<double>(), ++n_eval;
  }
  const bool measured = n_sps > 0 && n_eval > 0;
  sps = n_sps ? sps / n_sps : kAssumedSamplesPerS;
  const int jobs = o.jobs > 0 ? o.jobs : num_threads();
  eval_per = n_eval ? eval_per / n_eval : kAssumedScenarioSeconds / jobs;
  size_t scenarios = 0;
  for (const auto& t : targets) scenarios += t.scenarios;
  std::set<std::string> trainings;
  double train_s = 0;
  int unprojected = 0;  // epoch or time budgets only: their step count depends on the data's size or the machine
  for (const auto& j : todo)
    if (!file_exists(runs_dir + "/" + j.train_hash + "/model/config.json") && trainings.insert(j.train_hash).second) {
      const int64_t samples = train::planned_samples(j.train);
      if (samples > 0) train_s += double(samples) / sps;
      else ++unprojected;
    }
  if (unprojected > 0) std::printf("sweep: %d trainings with an epoch or time budget only are left out of the projection\n", unprojected);
  const double eval_s = double(todo.size() * scenarios * o.modes.size()) * eval_per;
  std::printf("sweep: %zu (cell, seed) to run: %zu trainings (%.2f h at %.0f samples/s), %zu evaluations of %zu scenarios x "
              "%zu modes (%.2f h); projected %.2f h%s\n",
              todo.size(), trainings.size(), train_s / 3600, sps, todo.size(), scenarios, o.modes.size(), eval_s / 3600,
              (train_s + eval_s) / 3600, measured ? " (from this sweep's ledger)" : " (assumed speeds: no measured line yet)");
}

}  // namespace

int run_sweep(const SweepOptions& o) {
  TDDM_CHECK(!o.out.empty(), "sweep: give --out DIR");
  infer::register_tddm_planner();  // the planner every cell is simulated with (adding it twice replaces it)
  TDDM_CHECK(o.seeds >= 1, "sweep: --seeds must be >= 1, got ", o.seeds);
  for (const auto& m : o.modes) sim::parse_sim_mode(m);
  const std::vector<Cell> cells = make_cells(o.base_config, o.presets, o.grids);
  TDDM_CHECK(o.only_cell < int(cells.size()), "sweep: --cell ", o.only_cell, " but the grid has ", cells.size(), " cells");
  const std::vector<EvalTarget> targets = resolve_eval_targets(o.eval, o.splits_dir);
  const std::string ledger_path = o.out + "/ledger.jsonl", runs_dir = o.out + "/runs";
  // Under MPI every rank runs every job together (training and evaluation are split over the ranks
  // inside); rank 0 alone writes the ledger, the reports and the progress lines.
  const bool writer = dist::world().rank == 0;
  if (!o.dry_run && writer) repair_ledger(ledger_path);  // a dry run writes nothing
  dist::barrier();
  std::vector<json> ledger = read_ledger(ledger_path);

  std::vector<Job> todo;
  for (size_t c = 0; c < cells.size(); ++c) {
    if (o.only_cell >= 0 && size_t(o.only_cell) != c) continue;
    for (int s = 0; s < o.seeds; ++s) {
      Job j = resolve_job(cells[c], c, s, o, targets);
      if (!in_ledger(ledger, j.eval_key)) todo.push_back(std::move(j));
    }
  }
  if (writer) {
    for (size_t c = 0; c < cells.size(); ++c) std::printf("cell %zu: %s\n", c, cells[c].name.c_str());
    print_projection(todo, ledger, targets, o, runs_dir);
  }
  if (o.dry_run) return 0;
  if (writer) make_dirs(o.out);
  dist::barrier();

  const std::string commit = current_commit();
  Timer wall;
  int appended = 0;
  for (const Job& j : todo) {
    const Cell& cell = cells[j.cell];
    const std::string run_dir = runs_dir + "/" + j.train_hash;
    json line = {{"cell", cell.name},        {"cell_index", j.cell},        {"overrides", cell.overrides},
                 {"seed", j.seed},           {"seed_index", j.seed_index},  {"config_hash", j.train_hash},
                 {"eval_key", j.eval_key},   {"commit", commit},            {"numerics_version", kNumericsVersion},
                 {"config", cell.config},    {"modes", o.modes}};
    const double train_s = ensure_model(j, run_dir, o, line);
    if (train_s < 0) {
      if (writer)
        std::printf("sweep: training of cell %zu seed %llu stopped early (checkpoint in %s); rerun to continue\n",
                    j.cell, (unsigned long long)j.seed, run_dir.c_str());
      break;
    }
    double eval_s = 0;
    line["evals"] = evaluate(j, run_dir + "/model", targets, o, cat(o.out, "/evals/", j.eval_key), eval_s);
    size_t units = 0;
    for (const auto& t : targets) units += t.scenarios * o.modes.size();
    line["train_seconds"] = train_s;
    line["eval_seconds"] = eval_s;
    line["eval_units"] = units;
    ledger.push_back(line);
    ++appended;
    if (!writer) continue;
    append_ledger(ledger_path, line);
    write_report(ledger, cells, o.baseline, o.out);
    const double done = wall.seconds(), eta = done / appended * double(todo.size() - size_t(appended));
    std::printf("sweep [%d/%zu] %s seed %llu: train %.0f s, eval %.0f s; elapsed %s, eta %s\n", appended, todo.size(),
                cell.name.c_str(), (unsigned long long)j.seed, train_s, eval_s, format_duration(done).c_str(),
                format_duration(eta).c_str());
    std::fflush(stdout);
  }
  if (writer) write_report(ledger, cells, o.baseline, o.out);
  dist::barrier();  // the ledger is whole before any rank returns
  return appended;
}

}  // namespace tddm::sweep
