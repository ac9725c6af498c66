#include "sim/evaluate.h"

#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <numeric>

#include "data/scenario_types.h"
#include "sim/bootstrap.h"
#include "util/dist.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/threads.h"

namespace tddm::sim {

namespace {

ScenarioResult run_one(const data::Scenario& s, size_t index, Planner& planner, const EvaluationOptions& o) {
  Timer timer;
  ScenarioResult r;
  r.index = index;
  r.id = s.id;
  r.type = s.type;
  SimRun run = simulate(s, planner, o.sim);
  r.metrics = evaluate_metrics(run.log, o.metrics);
  r.planner_seconds = run.planner_seconds;
  r.planner_counters = run.planner_counters;
  r.sim_seconds = timer.seconds();
  return r;
}

// Runs `body(k, planner)` for k in [0, n) on `jobs` threads, one planner per thread; the error of
// the lowest k (or a planner that cannot be made) is rethrown once every thread has stopped.
void parallel_scenarios(size_t n, const std::string& name, const PlannerArgs& args, int jobs, bool progress_bar,
                        const std::function<void(size_t, Planner&)>& body) {
  Progress progress(int64_t(n), cat("simulate ", name), progress_bar);
  parallel_for_ordered(
      int64_t(n), std::max(1, jobs),
      [&] {
        // Scenarios are the parallelism: a planner's own kernels (GEMMs, parallel loops) run on this
        // thread alone, or with --jobs 1 they would spin up a nested team and fight other work for cores.
        omp_set_num_threads(1);
        return make_planner(name, args);
      },
      [&](int64_t k, Planner& planner) {
        body(size_t(k), planner);
        progress.advance(1);
      });
  progress.finish();
}

}  // namespace

namespace {

std::vector<ScenarioResult> evaluate_here(const data::ScenarioFile& file, const std::vector<size_t>& indices,
                                          const std::string& name, const PlannerArgs& args, const EvaluationOptions& o) {
  std::vector<ScenarioResult> results(indices.size());
  parallel_scenarios(indices.size(), name, args, o.jobs, o.progress, [&](size_t k, Planner& planner) {
    const data::Scenario s = file.read(indices[k]);
    try {
      results[k] = run_one(s, indices[k], planner, o);
    } catch (const Error& e) {
      fail(file.path(), ": scenario '", s.id, "': ", e.what());
    }
  });
  return results;
}

// Under MPI: rank r simulates positions r, r + K, r + 2K, ... (types are grouped in a file, so
// striding balances the ranks), and every rank receives all results in scenario order. Results are
// exchanged as result_to_json lines, which round-trip exactly: the summary is the one-process one.
std::vector<ScenarioResult> evaluate_sharded(const data::ScenarioFile& file, const std::vector<size_t>& indices,
                                             const std::string& name, const PlannerArgs& args, EvaluationOptions o) {
  const dist::Group& g = dist::world();
  std::vector<size_t> positions, mine;
  for (size_t k = size_t(g.rank); k < indices.size(); k += size_t(g.size)) positions.push_back(k), mine.push_back(indices[k]);
  o.progress = o.progress && g.rank == 0;
  const std::vector<ScenarioResult> here = evaluate_here(file, mine, name, args, o);
  std::string lines;
  for (size_t i = 0; i < here.size(); ++i) lines += nlohmann::json{{"position", positions[i]}, {"result", result_to_json(here[i])}}.dump() + "\n";
  const std::vector<char> all = dist::allgatherv(lines);
  std::vector<ScenarioResult> results(indices.size());
  std::vector<bool> seen(indices.size(), false);
  for (size_t at = 0; at < all.size();) {
    const size_t end = size_t(std::find(all.begin() + ptrdiff_t(at), all.end(), '\n') - all.begin());
    const nlohmann::json j = nlohmann::json::parse(all.begin() + ptrdiff_t(at), all.begin() + ptrdiff_t(end));
    const size_t k = j.at("position").get<size_t>();
    TDDM_CHECK(k < results.size() && !seen[k], "sharded evaluation: result for position ", k, " received twice or out of range");
    results[k] = result_from_json(j.at("result")), seen[k] = true;
    at = end + 1;
  }
  TDDM_CHECK(std::find(seen.begin(), seen.end(), false) == seen.end(), "sharded evaluation: a rank's results are missing");
  return results;
}

}  // namespace

std::vector<ScenarioResult> evaluate_planner(const data::ScenarioFile& file, const std::vector<size_t>& indices,
                                             const std::string& name, const PlannerArgs& args,
                                             const EvaluationOptions& o) {
  if (o.distribute && dist::world().size > 1) return evaluate_sharded(file, indices, name, args, o);
  return evaluate_here(file, indices, name, args, o);
}

std::vector<ScenarioResult> evaluate_planner(const std::vector<const data::Scenario*>& scenarios, const std::string& name,
                                             const PlannerArgs& args, const EvaluationOptions& o) {
  std::vector<ScenarioResult> results(scenarios.size());
  parallel_scenarios(scenarios.size(), name, args, o.jobs, o.progress, [&](size_t k, Planner& planner) {
    try {
      results[k] = run_one(*scenarios[k], k, planner, o);
    } catch (const Error& e) {
      fail("scenario '", scenarios[k]->id, "': ", e.what());
    }
  });
  return results;
}

Summary summarize(const std::vector<ScenarioResult>& results) {
  Summary s;
  s.count = int(results.size());
  std::vector<std::string> order(data::kScenarioTypes.begin(), data::kScenarioTypes.end());
  for (const auto& r : results)
    if (std::find(order.begin(), order.end(), r.type) == order.end()) order.push_back(r.type);
  for (const auto& type : order) {
    TypeSummary t;
    t.type = type;
    std::vector<double> scores;  // 0-100, in scenario order: the bootstrap's input
    for (const auto& r : results) {
      if (r.type != type) continue;
      ++t.count;
      t.score += r.metrics.score;
      scores.push_back(100.0 * r.metrics.score);
      for (size_t i = 0; i < 8; ++i) t.metric_mean[i] += r.metrics[i];
    }
    if (t.count == 0) continue;
    t.score = 100.0 * t.score / t.count;
    t.score_ci95 = bootstrap_mean_ci(scores);
    for (double& m : t.metric_mean) m /= t.count;
    s.types.push_back(t);
  }
  std::vector<double> scores;  // 0-100, in scenario order
  for (const auto& r : results) {
    s.score += r.metrics.score;
    scores.push_back(100.0 * r.metrics.score);
    for (size_t i = 0; i < 8; ++i) s.metric_mean[i] += r.metrics[i];
  }
  s.score_ci95 = bootstrap_mean_ci(scores);
  if (s.count > 0) {
    s.score = 100.0 * s.score / s.count;
    for (double& m : s.metric_mean) m /= s.count;
  }
  return s;
}

nlohmann::json result_to_json(const ScenarioResult& r) {
  nlohmann::json j = metrics_to_json(r.metrics);
  j["index"] = r.index;
  j["id"] = r.id;
  j["type"] = r.type;
  j["sim_seconds"] = r.sim_seconds;
  j["planner_seconds"] = r.planner_seconds;
  if (!r.planner_counters.empty()) j["planner_counters"] = r.planner_counters;
  return j;
}

ScenarioResult result_from_json(const nlohmann::json& j) {
  ScenarioResult r;
  r.metrics = metrics_from_json(j);
  r.index = j.at("index").get<size_t>();
  r.id = j.at("id").get<std::string>();
  r.type = j.at("type").get<std::string>();
  r.sim_seconds = j.at("sim_seconds").get<double>();
  r.planner_seconds = j.at("planner_seconds").get<double>();
  if (j.contains("planner_counters")) r.planner_counters = j.at("planner_counters").get<std::map<std::string, double>>();
  return r;
}

nlohmann::json summary_to_json(const Summary& s, const std::string& planner, SimMode mode, const nlohmann::json& extra) {
  nlohmann::json j = extra.is_object() ? extra : nlohmann::json::object();
  j["planner"] = planner;
  j["mode"] = sim_mode_name(mode);
  j["scenarios"] = s.count;
  j["score"] = s.score;
  j["score_ci95"] = {s.score_ci95[0], s.score_ci95[1]};
  for (size_t i = 0; i < 8; ++i) j["metrics"][kMetricNames[i]] = s.metric_mean[i];
  j["types"] = nlohmann::json::object();
  for (const auto& t : s.types) {
    nlohmann::json tj = {{"count", t.count}, {"score", t.score}, {"score_ci95", {t.score_ci95[0], t.score_ci95[1]}}};
    for (size_t i = 0; i < 8; ++i) tj["metrics"][kMetricNames[i]] = t.metric_mean[i];
    j["types"][t.type] = tj;
  }
  return j;
}

namespace {
std::string fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
// Short column names for the eight metrics.
constexpr std::array<const char*, 8> kShort = {"collisions", "drivable", "direction", "making progress",
                                               "progress",   "TTC",      "speed limit", "comfort"};
}  // namespace

std::string summary_to_markdown(const Summary& s, const std::string& planner, SimMode mode, const std::string& preamble) {
  std::string md = cat("# ", planner, ", ", mode == SimMode::NonReactive ? "non-reactive" : "reactive",
                       " (CLS-", mode == SimMode::NonReactive ? "NR" : "R", ")\n\n");
  if (!preamble.empty()) md += preamble + "\n\n";
  md += cat("**Score: ", fixed(s.score, 2), "** [", fixed(s.score_ci95[0], 2), ", ", fixed(s.score_ci95[1], 2),
            "] (95 % bootstrap interval over scenarios) over ", s.count, " scenarios.\n\n| metric | mean |\n| --- | --- |\n");
  for (size_t i = 0; i < 8; ++i) md += cat("| ", kMetricNames[i], " | ", fixed(s.metric_mean[i], 3), " |\n");
  md += "\n## Per scenario type\n\n| type | n | score | 95 % interval |";
  for (const char* m : kShort) md += cat(" ", m, " |");
  md += "\n| --- | --- | --- | --- |";
  for (size_t i = 0; i < 8; ++i) md += " --- |";
  md += "\n";
  for (const auto& t : s.types) {
    md += cat("| ", t.type, " | ", t.count, " | ", fixed(t.score, 1), " | [", fixed(t.score_ci95[0], 1), ", ",
              fixed(t.score_ci95[1], 1), "] |");
    for (size_t i = 0; i < 8; ++i) md += cat(" ", fixed(t.metric_mean[i], 2), " |");
    md += "\n";
  }
  return md;
}

std::vector<size_t> worst_results(const std::vector<ScenarioResult>& results, size_t n) {
  std::vector<size_t> order(results.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return results[a].metrics.score < results[b].metrics.score; });
  order.resize(std::min(n, order.size()));
  return order;
}

}  // namespace tddm::sim
