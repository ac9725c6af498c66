#include "sim/simulator.h"

#include "util/error.h"
#include "util/threads.h"

namespace tddm::sim {

SimMode parse_sim_mode(const std::string& text) {
  if (text == "nr") return SimMode::NonReactive;
  if (text == "r") return SimMode::Reactive;
  fail("unknown simulation mode '", text, "' (expected nr or r)");
}

const char* sim_mode_name(SimMode m) { return m == SimMode::NonReactive ? "nr" : "r"; }

data::WorldSnapshot make_snapshot(const data::Scenario& s, int64_t frame, const std::vector<data::EgoState>& ego_history,
                                  const AgentWorld& agents) {
  data::WorldSnapshot snap;
  snap.map = &s.map;
  snap.route_roadblocks = &s.route_roadblocks;
  snap.time_s = double(frame) * s.dt;
  snap.frame = frame;
  snap.ego_geometry = s.ego_geometry;
  const size_t n = ego_history.size(), keep = std::min<size_t>(n, data::kHistoryFrames);
  snap.ego_history_missing = int(data::kHistoryFrames - keep);
  for (int i = 0; i < snap.ego_history_missing; ++i) snap.ego_history.push_back(ego_history[n - keep]);
  snap.ego_history.insert(snap.ego_history.end(), ego_history.end() - keep, ego_history.end());
  snap.agents = agents.histories();
  for (int64_t id : s.lights.light_ids) snap.lights.emplace_back(id, s.lights.state(frame, id));
  return snap;
}

SimRun simulate(const data::Scenario& s, Planner& planner, const SimOptions& options) {
  TDDM_CHECK(s.map.indexed(), "scenario '", s.id, "': map not indexed");
  const int64_t steps = simulated_steps(s);
  TDDM_CHECK(steps > 0, "scenario '", s.id, "': nothing to simulate after frame ", s.sim_start_frame);
  const int64_t start = s.sim_start_frame;
  std::unique_ptr<AgentWorld> agents = options.mode == SimMode::Reactive
                                           ? make_reactive_agents(s, start, options.reactive)
                                           : make_log_agents(s, start);
  const LqrTracker tracker(options.tracker);

  SimRun run;
  run.log.scenario = &s;
  run.log.start_frame = start;
  run.log.dt = s.dt;
  std::vector<data::EgoState> history(s.ego.begin() + std::max<int64_t>(0, start - (data::kHistoryFrames - 1)),
                                      s.ego.begin() + start + 1);
  data::EgoState ego = history.back();
  run.log.ego.push_back(ego);
  run.log.agents.push_back(agents->current());

  planner.reset(s);
  for (int64_t k = 0; k < steps; ++k) {
    const int64_t frame = start + k;
    const data::WorldSnapshot snap = make_snapshot(s, frame, history, *agents);
    Timer timer;
    const Trajectory plan = planner.plan(snap);
    run.planner_seconds += timer.seconds();
    check_trajectory(plan, planner.name());
    const ReferenceTrajectory ref(plan, ego.pose());
    const data::EgoState next = track_step(ego, ref, 0.0, tracker, options.bicycle, s.dt);
    agents->advance(ego);
    ego = next;
    history.push_back(ego);
    if (history.size() > size_t(2 * data::kHistoryFrames)) history.erase(history.begin(), history.end() - data::kHistoryFrames);
    run.log.ego.push_back(ego);
    run.log.agents.push_back(agents->current());
  }
  run.planner_counters = planner.counters();
  return run;
}

}  // namespace tddm::sim
