#include "sim/evaluate.h"

#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <numeric>

#include "data/scenario_types.h"
#include "sim/bootstrap.h"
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

std::vector<ScenarioResult> evaluate_planner(const data::ScenarioFile& file, const std::vector<size_t>& indices,
                                             const std::string& name, const PlannerArgs& args,
                                             const EvaluationOptions& o) {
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
