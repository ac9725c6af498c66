// The closed-loop simulation of one scenario (docs/simulation.md): after the log's 2 s pre-roll, the
// planner is called every 0.1 s with a world snapshot; its trajectory is tracked by the LQR tracker
// and the kinematic bicycle; the other agents replay their log (non-reactive) or drive with IDM
// (reactive); lights follow the log.
#pragma once
#include <string>

#include "sim/agents.h"
#include "sim/bicycle.h"
#include "sim/planner.h"
#include "sim/sim_log.h"
#include "sim/tracker.h"

namespace tddm::sim {

enum class SimMode { NonReactive, Reactive };
SimMode parse_sim_mode(const std::string& text);  // "nr" | "r"
const char* sim_mode_name(SimMode m);             // "nr" | "r"

struct SimOptions {
  SimMode mode = SimMode::NonReactive;
  TrackerParams tracker;
  BicycleParams bicycle;
  ReactiveParams reactive;
};

struct SimRun {
  SimLog log;
  double planner_seconds = 0;  // time spent inside Planner::plan
  std::map<std::string, double> planner_counters;  // Planner::counters() at the end of the run
};

// Runs the scenario with the planner (reset() first). The log holds simulated_steps(s) + 1 states.
SimRun simulate(const data::Scenario& s, Planner& planner, const SimOptions& options = {});

// The snapshot a planner sees: map, route, lights from the log at `frame`, the ego's last
// kHistoryFrames states and the agents' histories.
data::WorldSnapshot make_snapshot(const data::Scenario& s, int64_t frame, const std::vector<data::EgoState>& ego_history,
                                  const AgentWorld& agents);

}  // namespace tddm::sim
