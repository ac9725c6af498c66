#include "bench/planners.h"

#include <sstream>

#include "bench/timing.h"
#include "data/scenario_io.h"
#include "sim/registry.h"
#include "sim/simulator.h"
#include "util/error.h"

namespace tddm::bench {

sim::Trajectory TimedPlanner::plan(const data::WorldSnapshot& snap) {
  Timer t;
  sim::Trajectory out = inner_->plan(snap);
  ms_.push_back(t.ms());
  return out;
}

PlannerSpec parse_planner_spec(const std::string& spec) {
  const size_t colon = spec.find(':');
  PlannerSpec out{spec.substr(0, colon), {}};
  TDDM_CHECK(!out.name.empty(), "--planners '", spec, "': no planner name before ':'");
  std::stringstream settings(colon == std::string::npos ? "" : spec.substr(colon + 1));
  for (std::string item; std::getline(settings, item, ';');)
    if (!item.empty()) out.overrides.push_back(item);
  return out;
}

PlannersBench run_planners_bench(const PlannersBenchOptions& o) {
  data::ScenarioFile file(o.scenarios);
  TDDM_CHECK(file.size() > 0, o.scenarios, ": no scenarios");
  PlannersBench out;
  out.scenarios = std::min(o.count, file.size());
  const int restore = num_threads();
  for (const int threads : o.threads) {
    set_num_threads(checked_threads(threads, "bench planners: threads"));
    for (const std::string& spec : o.planners) {
      const PlannerSpec p = parse_planner_spec(spec);
      const bool learnt = p.name.rfind("tddm", 0) == 0;
      TimedPlanner planner(sim::make_planner(p.name, {learnt ? o.model : "", p.overrides}));
      for (size_t i = 0; i < out.scenarios; ++i) sim::simulate(file.read(i), planner);
      out.rows.push_back({spec, threads, planner.call_ms().size(), percentile(planner.call_ms(), 50),
                          percentile(planner.call_ms(), 99)});
    }
  }
  set_num_threads(restore);
  return out;
}

}  // namespace tddm::bench
