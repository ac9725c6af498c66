#include "sim/render_worst.h"

#include <omp.h>

#include <cstdio>

#include "sim/render_run.h"
#include "util/error.h"
#include "util/files.h"

namespace tddm::sim {

std::string ego_states_csv(const SimLog& log) {
  std::string text = "step,t,x,y,heading,vx,vy,ax,ay,steering,yaw_rate\n";
  char row[256];
  for (size_t k = 0; k < log.ego.size(); ++k) {
    const data::EgoState& e = log.ego[k];
    std::snprintf(row, sizeof row, "%zu,%.1f,%.4f,%.4f,%.5f,%.4f,%.4f,%.4f,%.4f,%.5f,%.5f\n", k, log.dt * double(k), e.x, e.y,
                  e.heading, e.vx, e.vy, e.ax, e.ay, e.steering, e.yaw_rate);
    text += row;
  }
  return text;
}

std::vector<std::string> render_worst(const data::ScenarioFile& file, const std::vector<ScenarioResult>& results,
                                      const std::string& name, const PlannerArgs& args, const EvaluationOptions& options,
                                      const std::string& title, const std::string& dir, int count) {
  std::vector<std::string> written;
  if (count <= 0 || results.empty()) return written;
  make_dirs(dir);
  // One thread, as in the simulation's workers: a nested team is slower at batch 1 and stalls
  // badly when other jobs share the cores.
  const int threads_before = omp_get_max_threads();
  omp_set_num_threads(1);
  auto planner = make_planner(name, args);
  int rank = 0;
  for (size_t i : worst_results(results, size_t(count))) {
    const ScenarioResult& r = results[i];
    const data::Scenario s = file.read(r.index);
    const SimRun run = simulate(s, *planner, options.sim);
    const ScenarioMetrics m = evaluate_metrics(run.log, options.metrics);
    char prefix[32];
    std::snprintf(prefix, sizeof prefix, "%02d-", ++rank);
    const std::string stem = cat(dir, "/", prefix, safe_file_name(s.id));  // ids come from data files
    render_run(run.log, m, cat(title, ": ", s.id, " (", s.type, ")"), stem + ".svg");
    write_text_atomic(stem + ".csv", ego_states_csv(run.log));
    written.push_back(stem + ".svg");
  }
  omp_set_num_threads(threads_before);
  return written;
}

}  // namespace tddm::sim
