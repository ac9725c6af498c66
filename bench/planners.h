// tddm bench planners: latency of one Planner::plan call in closed loop (feature building, the model,
// the scorer: everything a simulation step asks of the planner), per planner, on real scenarios, one
// thread as in `tddm simulate`'s workers: median and p99 over every call of the first `count`
// scenarios. tddm-hybrid's budget is stated against plain tddm's here (issue 16: at most 2x).
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "sim/planner.h"

namespace tddm::bench {

// Times every call of the planner it wraps; plans are passed through unchanged.
class TimedPlanner : public sim::Planner {
 public:
  explicit TimedPlanner(std::unique_ptr<sim::Planner> inner) : inner_(std::move(inner)) {}
  std::string name() const override { return inner_->name(); }
  void reset(const data::Scenario& s) override { inner_->reset(s); }
  sim::Trajectory plan(const data::WorldSnapshot& snap) override;
  std::map<std::string, double> counters() const override { return inner_->counters(); }
  const std::vector<double>& call_ms() const { return ms_; }

 private:
  std::unique_ptr<sim::Planner> inner_;
  std::vector<double> ms_;
};

// "NAME" or "NAME:KEY=VALUE;KEY=VALUE" (the planner's settings, as `tddm simulate` takes them).
struct PlannerSpec {
  std::string name;
  std::vector<std::string> overrides;
};
PlannerSpec parse_planner_spec(const std::string& spec);

struct PlannersBenchOptions {
  std::string scenarios;  // scenario file
  std::string model;      // model folder, for the planners whose name starts with "tddm"
  std::vector<std::string> planners{"tddm", "tddm-hybrid", "pdm-closed"};
  size_t count = 4;       // scenarios simulated per planner
  std::vector<int> threads{1};  // thread counts, each planner measured at each (the kernels' and the scorer's)
};

struct PlannerRow {
  std::string planner;  // the spec as given
  int threads = 1;
  size_t calls;
  double median_ms, p99_ms;
};

struct PlannersBench {
  size_t scenarios = 0;  // simulated per planner
  std::vector<PlannerRow> rows;
};

// Runs on the calling thread with the thread count set to each of o.threads in turn (restored after):
// a row per planner and thread count, planners one after another at each count.
PlannersBench run_planners_bench(const PlannersBenchOptions& o);

}  // namespace tddm::bench
