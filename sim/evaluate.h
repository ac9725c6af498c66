// Closed-loop evaluation of a planner over many scenarios, in parallel, and its summaries: the
// per-scenario results (JSON lines), the final score on nuPlan's 0-100 scale, each metric's mean and
// the per-type scores. Results do not depend on the number of worker threads: every scenario is
// simulated alone with a planner reset for it, and results are assembled in scenario order.
#pragma once
#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

#include "data/scenario_io.h"
#include "sim/metrics.h"
#include "sim/registry.h"
#include "sim/simulator.h"

namespace tddm::sim {

struct ScenarioResult {
  size_t index = 0;  // in the scenario file
  std::string id, type;
  ScenarioMetrics metrics;
  double sim_seconds = 0, planner_seconds = 0;
  std::map<std::string, double> planner_counters;
};

struct EvaluationOptions {
  SimOptions sim;
  MetricParams metrics;
  int jobs = 1;
  bool progress = true;
  // Under MPI (util/dist.h), split the scenarios over the ranks; every rank gets all results.
  bool distribute = true;
};

// Simulates and scores the scenarios `indices` of `file` with planner `name`. Each worker thread
// builds one planner; errors from any scenario stop the run and are rethrown naming the scenario.
// Under MPI every rank calls it, simulates its share, and returns the same, complete results.
std::vector<ScenarioResult> evaluate_planner(const data::ScenarioFile& file, const std::vector<size_t>& indices,
                                             const std::string& name, const PlannerArgs& args,
                                             const EvaluationOptions& options);

// The same over scenarios held in memory (e.g. generated on the fly).
std::vector<ScenarioResult> evaluate_planner(const std::vector<const data::Scenario*>& scenarios, const std::string& name,
                                             const PlannerArgs& args, const EvaluationOptions& options);

struct TypeSummary {
  std::string type;
  int count = 0;
  double score = 0;                   // mean scenario score x 100
  std::array<double, 2> score_ci95{};  // percentile bootstrap over this type's scenarios (sim/bootstrap.h)
  std::array<double, 8> metric_mean{};  // means of the metric values (0-1)
};

struct Summary {
  int count = 0;
  double score = 0;                     // final score: mean scenario score x 100
  std::array<double, 2> score_ci95{};   // percentile bootstrap over scenarios, 2000 resamples, fixed seed
  std::array<double, 8> metric_mean{};  // 0-1
  std::vector<TypeSummary> types;       // in kScenarioTypes order, then any other type; only those present
};

Summary summarize(const std::vector<ScenarioResult>& results);

nlohmann::json result_to_json(const ScenarioResult& r);
ScenarioResult result_from_json(const nlohmann::json& j);  // its inverse, bit-exact
// summary.json: {"planner", "mode", "scenarios", "score", "metrics": {...}, "types": {...}, plus `extra`}.
nlohmann::json summary_to_json(const Summary& s, const std::string& planner, SimMode mode, const nlohmann::json& extra = {});
std::string summary_to_markdown(const Summary& s, const std::string& planner, SimMode mode, const std::string& preamble = "");

// The indices of the n lowest-scoring results (ties by scenario order).
std::vector<size_t> worst_results(const std::vector<ScenarioResult>& results, size_t n);

}  // namespace tddm::sim
