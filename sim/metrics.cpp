// The scenario score: every metric of one run and their combination.
#include "sim/metrics.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"

namespace tddm::sim {

double combine_metrics(const std::array<double, 8>& v, const MetricParams& p) {
  const double multiplier = v[0] * v[1] * v[2] * v[3];
  const double weights = p.w_progress + p.w_ttc + p.w_speed_limit + p.w_comfort;
  const double weighted = (p.w_progress * v[4] + p.w_ttc * v[5] + p.w_speed_limit * v[6] + p.w_comfort * v[7]) / weights;
  return multiplier * weighted;
}

ScenarioMetrics evaluate_metrics(const SimLog& log, const MetricParams& p) {
  TDDM_CHECK(log.scenario != nullptr && log.scenario->map.indexed(), "evaluate_metrics: the scenario's map is not indexed");
  TDDM_CHECK(log.agents.size() == log.ego.size() && !log.ego.empty(), "evaluate_metrics: scenario '", log.scenario->id,
             "': ", log.ego.size(), " ego states but ", log.agents.size(), " agent frames");
  const data::Scenario& s = *log.scenario;
  const data::VehicleGeometry& g = s.ego_geometry;
  ScenarioMetrics m;

  std::vector<EgoMapInfo> info;
  info.reserve(log.steps());
  for (const auto& e : log.ego) info.push_back(ego_map_info(s.map, e, g));

  m.collisions = find_collisions(log, info, p);
  for (const auto& e : m.collisions) m.at_fault_collisions += e.at_fault ? 1 : 0;
  m[0] = collision_score(m.collisions, p);

  for (size_t k = 0; k < info.size(); ++k)
    if (info[k].outside_drivable > m.max_outside_drivable) m.max_outside_drivable = info[k].outside_drivable, m.max_outside_step = int(k);
  m[1] = m.max_outside_drivable >= p.max_outside_drivable ? 0.0 : 1.0;

  const int window = std::max(1, int(std::lround(p.direction_window_s / log.dt)));
  m.worst_reverse_progress = worst_reverse_progress(direction_progress(s.map, log.ego, g), window);
  m[2] = direction_score(m.worst_reverse_progress, p);

  const ExpertRoute route(s);
  m.ego_progress = route.progress(log.ego);
  m.expert_progress = route.expert_progress();
  m.progress_ratio = progress_ratio(m.ego_progress, m.expert_progress, p);
  m[3] = m.progress_ratio >= p.min_progress_ratio ? 1.0 : 0.0;
  m[4] = m.progress_ratio;

  for (size_t k = 0; k < log.steps(); ++k) {
    // Agents touching the ego now are the collision metric's business, not TTC's.
    std::vector<int64_t> touching;
    const data::Box ego_box = data::ego_box(log.ego[k], g);
    for (const auto& a : log.agents[k])
      if (data::boxes_overlap(ego_box, a.state.box())) touching.push_back(a.id);
    const double ttc = time_to_collision(log.ego[k], g, info[k], log.agents[k], touching, p);
    if (ttc < m.min_ttc) m.min_ttc = ttc, m.min_ttc_step = int(k);
  }
  m[5] = (m.min_ttc < p.ttc_threshold || m.at_fault_collisions > 0) ? 0.0 : 1.0;

  m[6] = speed_limit_score(log.ego, info, log.dt, p, &m.overspeed_integral);

  m.comfort_violation = comfort_violation(log.ego, log.dt, p);
  m[7] = m.comfort_violation.empty() ? 1.0 : 0.0;

  m.score = combine_metrics(m.value, p);
  return m;
}

ScenarioMetrics score_ego_states(const data::Scenario& s, const std::vector<data::EgoState>& ego, const MetricParams& p) {
  return evaluate_metrics(nonreactive_log(s, ego), p);
}

ScenarioMetrics score_log(const data::Scenario& s, const MetricParams& p) { return evaluate_metrics(expert_log(s), p); }

nlohmann::json metrics_to_json(const ScenarioMetrics& m) {
  nlohmann::json j;
  j["score"] = m.score;
  for (size_t i = 0; i < kMetricNames.size(); ++i) j["metrics"][kMetricNames[i]] = m[i];
  nlohmann::json collisions = nlohmann::json::array();
  for (const auto& e : m.collisions)
    collisions.push_back({{"step", e.step},
                          {"track", e.track_id},
                          {"type", data::agent_type_name(e.type)},
                          {"kind", collision_kind_name(e.kind)},
                          {"at_fault", e.at_fault}});
  j["collisions"] = collisions;
  j["at_fault_collisions"] = m.at_fault_collisions;
  j["max_outside_drivable_m"] = m.max_outside_drivable;
  j["max_outside_step"] = m.max_outside_step;
  j["worst_reverse_progress_m"] = m.worst_reverse_progress;
  j["ego_progress_m"] = m.ego_progress;
  j["expert_progress_m"] = m.expert_progress;
  j["min_ttc_s"] = m.min_ttc < 1e8 ? nlohmann::json(m.min_ttc) : nlohmann::json(nullptr);
  j["min_ttc_step"] = m.min_ttc_step;
  j["overspeed_integral_m"] = m.overspeed_integral;
  j["comfort_violation"] = m.comfort_violation;
  j["progress_ratio"] = m.progress_ratio;
  return j;
}

ScenarioMetrics metrics_from_json(const nlohmann::json& j) {
  ScenarioMetrics m;
  m.score = j.at("score").get<double>();
  for (size_t i = 0; i < kMetricNames.size(); ++i) m[i] = j.at("metrics").at(kMetricNames[i]).get<double>();
  auto type_of = [](const std::string& name) {
    for (int t = 0; t <= int(data::AgentType::GenericObject); ++t)
      if (name == data::agent_type_name(data::AgentType(t))) return data::AgentType(t);
    fail("scenario result: unknown agent type '", name, "'");
  };
  auto kind_of = [](const std::string& name) {
    for (int k = 0; k <= int(CollisionKind::ActiveLateral); ++k)
      if (name == collision_kind_name(CollisionKind(k))) return CollisionKind(k);
    fail("scenario result: unknown collision kind '", name, "'");
  };
  for (const auto& e : j.at("collisions"))
    m.collisions.push_back({e.at("step").get<int>(), e.at("track").get<int64_t>(), type_of(e.at("type").get<std::string>()),
                            kind_of(e.at("kind").get<std::string>()), e.at("at_fault").get<bool>()});
  m.at_fault_collisions = j.at("at_fault_collisions").get<int>();
  m.max_outside_drivable = j.at("max_outside_drivable_m").get<double>();
  m.max_outside_step = j.at("max_outside_step").get<int>();
  m.worst_reverse_progress = j.at("worst_reverse_progress_m").get<double>();
  m.ego_progress = j.at("ego_progress_m").get<double>();
  m.expert_progress = j.at("expert_progress_m").get<double>();
  m.min_ttc = j.at("min_ttc_s").is_null() ? 1e9 : j.at("min_ttc_s").get<double>();
  m.min_ttc_step = j.at("min_ttc_step").get<int>();
  m.overspeed_integral = j.at("overspeed_integral_m").get<double>();
  m.comfort_violation = j.at("comfort_violation").get<std::string>();
  m.progress_ratio = j.value("progress_ratio", 1.0);
  return m;
}

}  // namespace tddm::sim
