// At-fault collisions and time to collision (docs/simulation.md).
#include <algorithm>
#include <cmath>

#include "sim/metrics.h"

namespace tddm::sim {

using data::Box;
using data::Vec2;

const char* collision_kind_name(CollisionKind k) {
  switch (k) {
    case CollisionKind::StoppedEgo: return "stopped_ego";
    case CollisionKind::StoppedTrack: return "stopped_track";
    case CollisionKind::ActiveFront: return "active_front";
    case CollisionKind::ActiveRear: return "active_rear";
    case CollisionKind::ActiveLateral: return "active_lateral";
  }
  return "unknown";
}

AgentClass agent_class(data::AgentType t) {
  if (t == data::AgentType::Vehicle) return AgentClass::Vehicle;
  if (t == data::AgentType::Pedestrian || t == data::AgentType::Bicycle) return AgentClass::Vru;
  return AgentClass::Object;
}

namespace {

double speed_of(const data::AgentState& a) { return std::hypot(a.vx, a.vy); }

// Bearing of a point seen from the ego's rear axle, relative to its heading, in degrees [0, 180].
double bearing_deg(const data::EgoState& ego, Vec2 p) {
  const double angle = std::atan2(p.y - ego.y, p.x - ego.x);
  return std::abs(data::wrap_angle(angle - ego.heading)) * 180.0 / M_PI;
}

}  // namespace

CollisionKind classify_collision(const data::EgoState& ego, const Box& ego_box, const data::AgentState& other,
                                 const MetricParams& p) {
  if (ego.speed() <= p.stopped_speed) return CollisionKind::StoppedEgo;
  if (speed_of(other) <= p.stopped_speed) return CollisionKind::StoppedTrack;
  if (bearing_deg(ego, {other.x, other.y}) > p.behind_angle_deg) return CollisionKind::ActiveRear;
  const auto corners = ego_box.corners();  // front-left, front-right, rear-right, rear-left
  const data::Polygon front_edge = {corners[0], corners[1]};
  if (data::convex_overlap(front_edge, other.box().corners())) return CollisionKind::ActiveFront;
  return CollisionKind::ActiveLateral;
}

bool collision_at_fault(CollisionKind kind, const EgoMapInfo& info) {
  switch (kind) {
    case CollisionKind::StoppedTrack:
    case CollisionKind::ActiveFront: return true;
    case CollisionKind::ActiveLateral: return !info.in_single_lane;
    default: return false;
  }
}

std::vector<CollisionEvent> find_collisions(const SimLog& log, const std::vector<EgoMapInfo>& info,
                                            const MetricParams& p) {
  const data::VehicleGeometry& g = log.scenario->ego_geometry;
  std::vector<CollisionEvent> events;
  std::vector<int64_t> collided;  // only the first contact with a track counts
  for (size_t k = 0; k < log.steps(); ++k) {
    const Box ego_box = data::ego_box(log.ego[k], g);
    for (const AgentFrame& a : log.agents[k]) {
      if (std::find(collided.begin(), collided.end(), a.id) != collided.end()) continue;
      if (!data::boxes_overlap(ego_box, a.state.box())) continue;
      collided.push_back(a.id);
      CollisionEvent e;
      e.step = int(k);
      e.track_id = a.id;
      e.type = a.type;
      e.kind = classify_collision(log.ego[k], ego_box, a.state, p);
      e.at_fault = collision_at_fault(e.kind, info[k]);
      events.push_back(e);
    }
  }
  return events;
}

double collision_score(const std::vector<CollisionEvent>& events, const MetricParams& p) {
  int count[3] = {0, 0, 0};
  for (const auto& e : events)
    if (e.at_fault) ++count[int(agent_class(e.type))];
  const int limit[3] = {p.max_vehicle_collisions, p.max_vru_collisions, p.max_object_collisions};
  double score = 1.0;
  for (int c = 0; c < 3; ++c) score *= std::max(0.0, 1.0 - double(count[c]) / double(limit[c] + 1));
  return score;
}

double time_to_collision(const data::EgoState& ego, const data::VehicleGeometry& g, const EgoMapInfo& info,
                         const std::vector<AgentFrame>& agents, const std::vector<int64_t>& in_collision,
                         const MetricParams& p) {
  const double none = 1e9;
  if (ego.speed() <= p.ttc_stopped_speed) return none;
  const Box ego_box = data::ego_box(ego, g);
  const Vec2 ego_velocity = Vec2{std::cos(ego.heading), std::sin(ego.heading)} * ego.speed();
  const bool wide_view = !info.in_single_lane || info.in_intersection;
  const double ego_radius = 0.5 * std::hypot(g.length, g.width);  // circumradius of the box
  const int n_steps = int(std::floor(p.ttc_horizon / p.ttc_step + 1e-9)) - 1;  // 0.1 ... 2.9 s
  double best = none;
  for (const AgentFrame& a : agents) {
    const Vec2 v_other{a.state.vx, a.state.vy};
    // Reject agents that cannot come close within the horizon (squared distances, no roots).
    const Vec2 rel = ego_box.center - Vec2{a.state.x, a.state.y}, dv = ego_velocity - v_other;
    const double reach = std::sqrt(dv.dot(dv)) * p.ttc_horizon + ego_radius + 0.5 * (a.state.length + a.state.width);
    if (rel.dot(rel) > reach * reach) continue;
    if (std::find(in_collision.begin(), in_collision.end(), a.id) != in_collision.end()) continue;
    const double bearing = bearing_deg(ego, {a.state.x, a.state.y});
    const bool relevant = bearing <= p.ahead_angle_deg || (wide_view && bearing <= p.behind_angle_deg);
    if (!relevant) continue;
    for (int i = 1; i <= n_steps; ++i) {
      const double t = p.ttc_step * i;
      if (t >= best) break;
      Box e = ego_box, o = a.state.box();
      e.center = e.center + ego_velocity * t;
      o.center = o.center + v_other * t;
      if (data::boxes_overlap(e, o)) {
        best = t;
        break;
      }
    }
  }
  return best;
}

}  // namespace tddm::sim
