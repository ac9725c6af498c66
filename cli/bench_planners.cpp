// tddm bench planners: latency of one Planner::plan call in closed loop (feature building, the model,
// the scorer: everything a simulation step asks of the planner), per planner, on real scenarios, one
// thread as in `tddm simulate`'s workers: median and p99 over every call of the first --count
// scenarios. tddm-hybrid's budget is stated against plain tddm's here (issue 16: at most 2x). E.g.
//   tddm bench planners --scenarios S.h5 --model models/tddm-world --planners tddm
//     --planners 'tddm-hybrid:anchors=10;lateral_offsets=[0.0,-1.0,1.0]' --planners pdm-closed
#include <omp.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "data/scenario_io.h"
#include "sim/registry.h"
#include "sim/simulator.h"
#include "cli/bench_util.h"
#include "cli/cli.h"
#include "util/error.h"

namespace tddm::cli {

namespace {

struct PlannersBenchOptions {
  std::string scenarios, model;
  std::vector<std::string> planners{"tddm", "tddm-hybrid", "pdm-closed"};
  size_t count = 4;
  bool json = false;
};

// Times every call of the planner it wraps.
class TimedPlanner : public sim::Planner {
 public:
  explicit TimedPlanner(std::unique_ptr<sim::Planner> inner) : inner_(std::move(inner)) {}
  std::string name() const override { return inner_->name(); }
  void reset(const data::Scenario& s) override { inner_->reset(s); }
  sim::Trajectory plan(const data::WorldSnapshot& snap) override {
    Timer t;
    sim::Trajectory out = inner_->plan(snap);
    ms.push_back(t.ms());
    return out;
  }
  std::vector<double> ms;

 private:
  std::unique_ptr<sim::Planner> inner_;
};

// The CPU's name from /proc/cpuinfo ("unknown CPU" elsewhere): timings are only comparable on one.
std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

void run_planners_bench(const PlannersBenchOptions& o) {
  data::ScenarioFile file(o.scenarios);
  TDDM_CHECK(file.size() > 0, o.scenarios, ": no scenarios");
  omp_set_num_threads(1);
  const size_t n = std::min(o.count, file.size());
  std::printf("planning calls in closed loop (NR), first %zu scenarios of %s, 1 thread, %s\n", n, o.scenarios.c_str(),
              cpu_model().c_str());
  if (!o.json) std::printf("%-56s %7s %10s %10s\n", "planner", "calls", "median ms", "p99 ms");
  for (const std::string& name : o.planners) {
    // NAME or NAME:KEY=VALUE;KEY=VALUE (the planner's settings, as `tddm simulate` takes them).
    const size_t colon = name.find(':');
    const std::string planner_name = name.substr(0, colon);
    std::vector<std::string> overrides;
    std::stringstream settings(colon == std::string::npos ? "" : name.substr(colon + 1));
    for (std::string item; std::getline(settings, item, ';');)
      if (!item.empty()) overrides.push_back(item);
    const bool learnt = planner_name.rfind("tddm", 0) == 0;
    TimedPlanner planner(sim::make_planner(planner_name, {learnt ? o.model : "", overrides}));
    for (size_t i = 0; i < n; ++i) sim::simulate(file.read(i), planner);
    const double median = percentile(planner.ms, 50), p99 = percentile(planner.ms, 99);
    if (o.json)
      std::printf("{\"planner\": \"%s\", \"calls\": %zu, \"median_ms\": %.3f, \"p99_ms\": %.3f}\n", name.c_str(),
                  planner.ms.size(), median, p99);
    else
      std::printf("%-56s %7zu %10.2f %10.2f\n", name.c_str(), planner.ms.size(), median, p99);
  }
}

}  // namespace

void add_bench_planners(CLI::App& bench) {
  static PlannersBenchOptions o;
  auto* cmd = bench.add_subcommand("planners", "closed-loop latency of Planner::plan per planner (median, p99)");
  cmd->add_option("--scenarios", o.scenarios, "scenario file (tddm generate / tddm split)")->required();
  cmd->add_option("--model", o.model, "model folder for the learnt planners");
  cmd->add_option("--planners", o.planners, "planners, repeatable: NAME or NAME:KEY=VALUE;KEY=VALUE")->capture_default_str();
  cmd->add_option("--count", o.count, "scenarios simulated per planner")->capture_default_str();
  cmd->add_flag("--json", o.json, "one JSON object per line");
  cmd->callback([] { run_planners_bench(o); });
}

}  // namespace tddm::cli
