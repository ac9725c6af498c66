# The closed-loop simulator: motion model, tracker, agents, CLS metrics, planners and the evaluation.
add_library(tddm_sim STATIC
  bicycle.cpp
  tracker.cpp
  sim_log.cpp
  savgol.cpp
  metrics.cpp
  metrics_collision.cpp
  metrics_map.cpp
  map_query.cpp
  metrics_motion.cpp
  nuplan_fixture.cpp
  nuplan_fixture_metrics.cpp
  route.cpp
  agents.cpp
  simulator.cpp
  baselines.cpp
  registry.cpp
  evaluate.cpp
  bootstrap.cpp
  pdm_closed.cpp
  proposals.cpp
  render_run.cpp
  render_worst.cpp
)
target_link_libraries(tddm_sim PUBLIC tddm_data tddm_util tddm_dist)
