// Pictures of a run's worst scenarios: each is simulated again (runs are deterministic) and drawn
// (render_run.h), with the ego's simulated states beside it as CSV (what the comfort and progress
// metrics read). What `tddm simulate --renders N` writes.
#pragma once
#include <string>
#include <vector>

#include "sim/evaluate.h"
#include "sim/sim_log.h"

namespace tddm::sim {

// One row per step: step, t, x, y, heading, vx, vy, ax, ay, steering, yaw_rate.
std::string ego_states_csv(const SimLog& log);

// The `count` lowest-scoring of `results` (worst first) re-simulated with planner `name`, written as
// dir/NN-<id>.svg and dir/NN-<id>.csv (NN = rank from 01); returns the SVG paths. `title` heads each
// picture's caption ("<title>: <id> (<type>)").
std::vector<std::string> render_worst(const data::ScenarioFile& file, const std::vector<ScenarioResult>& results,
                                      const std::string& name, const PlannerArgs& args, const EvaluationOptions& options,
                                      const std::string& title, const std::string& dir, int count);

}  // namespace tddm::sim
