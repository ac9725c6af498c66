// The metrics that read the map: drivable area, driving direction, speed limit, and the per-state
// lane facts the collision and TTC rules need.
#include <algorithm>
#include <array>
#include <cmath>

#include "sim/metrics.h"
#include "sim/map_query.h"
#include "sim/route.h"

namespace tddm::sim {

using data::Map;
using data::Vec2;

namespace {

bool connected_or_same(const Map& map, int a, int b) {
  if (a == b) return true;
  const data::Lane& la = map.lanes[size_t(a)];
  const int64_t id_b = map.lanes[size_t(b)].id;
  return std::find(la.successors.begin(), la.successors.end(), id_b) != la.successors.end() ||
         std::find(la.predecessors.begin(), la.predecessors.end(), id_b) != la.predecessors.end();
}

// True if some lane holding the centre, together with the lanes connected to it, holds every corner.
bool inside_one_lane(const Map& map, const LaneSet& center_lanes, const std::array<LaneSet, 4>& corner_lanes) {
  for (const LaneSet& lanes : corner_lanes)
    if (lanes.empty()) return false;
  for (int lane : center_lanes) {
    bool all = true;
    for (const auto& lanes : corner_lanes) {
      bool any = false;
      for (int l : lanes) any = any || connected_or_same(map, lane, l);
      all = all && any;
    }
    if (all) return true;
  }
  return false;
}

}  // namespace

EgoMapInfo ego_map_info(const Map& map, const data::EgoState& ego, const data::VehicleGeometry& g, bool speed_limit) {
  return ego_map_info(MapQuery(map), ego, g, speed_limit);
}

EgoMapInfo ego_map_info(const MapQuery& q, const data::EgoState& ego, const data::VehicleGeometry& g, bool speed_limit) {
  const Map& map = q.map();
  EgoMapInfo info;
  const data::Box box = data::ego_box(ego, g);
  const std::vector<Vec2> corners = box.corners();
  // Each point is asked once (PDM-Closed's scorer asks this of every simulated state).
  std::array<LaneSet, 4> corner_lanes;
  for (size_t i = 0; i < 4; ++i) {
    const PointFacts f = q.facts(corners[i]);
    info.outside_drivable = std::max(info.outside_drivable, f.outside);
    corner_lanes[i] = f.lanes;
  }
  const LaneSet center_lanes = q.lanes_containing(box.center);
  info.in_single_lane = inside_one_lane(map, center_lanes, corner_lanes);
  for (int lane : center_lanes) info.in_intersection = info.in_intersection || map.lanes[size_t(lane)].is_connector;
  if (!speed_limit) return info;
  const int matched = map.match_lane({box.center.x, box.center.y, ego.heading});
  if (matched >= 0) info.speed_limit = map.lanes[size_t(matched)].speed_limit;
  return info;
}

std::vector<double> direction_progress(const Map& map, const std::vector<data::EgoState>& ego,
                                       const data::VehicleGeometry& g) {
  return direction_progress(MapQuery(map), ego, g);
}

std::vector<double> direction_progress(const MapQuery& q, const std::vector<data::EgoState>& ego,
                                       const data::VehicleGeometry& g) {
  const Map& map = q.map();
  std::vector<double> progress(ego.size(), 0.0);
  // The previous step's arc positions of its centre, by lane: the ego mostly stays on its lanes, so
  // each projection serves two steps.
  LaneSet prev_lanes;
  std::array<double, 8> prev_arc{};
  for (size_t k = 1; k < ego.size(); ++k) {
    const Vec2 prev = data::ego_box(ego[k - 1], g).center, cur = data::ego_box(ego[k], g).center;
    // Of the lanes holding the ego now, the one that reads the step most favourably: overlapping
    // connectors of other directions inside an intersection must not count as wrong-way driving.
    double best = 0.0;
    bool any = false;
    const LaneSet lanes = q.lanes_containing(cur);
    std::array<double, 8> cur_arc{};
    for (int i = 0; i < lanes.n; ++i) {
      const int lane = lanes.lanes[size_t(i)];
      const auto& line = map.lanes[size_t(lane)].centerline;
      const auto& arc = map.lane_arc(lane);
      const int* known = std::find(prev_lanes.begin(), prev_lanes.end(), lane);
      const double from = known != prev_lanes.end() ? prev_arc[size_t(known - prev_lanes.begin())] : arc_position(line, arc, prev);
      cur_arc[size_t(i)] = arc_position(line, arc, cur);
      const double ds = cur_arc[size_t(i)] - from;
      best = any ? std::max(best, ds) : ds;
      any = true;
    }
    prev_lanes = lanes, prev_arc = cur_arc;
    progress[k] = any ? best : 0.0;
  }
  return progress;
}

double worst_reverse_progress(const std::vector<double>& progress, int window) {
  // Sums over every window of `window` steps (fewer at the start); the most negative one, as a
  // positive distance.
  double worst = 0.0, sum = 0.0;
  for (size_t k = 0; k < progress.size(); ++k) {
    sum += progress[k];
    if (k >= size_t(window)) sum -= progress[k - size_t(window)];
    worst = std::min(worst, sum);
  }
  return -worst;
}

double direction_score(double worst_reverse, const MetricParams& p) {
  if (worst_reverse < p.direction_ok) return 1.0;
  if (worst_reverse < p.direction_violation) return 0.5;
  return 0.0;
}

double speed_limit_score(const std::vector<data::EgoState>& ego, const std::vector<EgoMapInfo>& info, double dt,
                         const MetricParams& p, double* overspeed_integral) {
  double integral = 0.0;
  for (size_t k = 0; k < ego.size(); ++k) {
    const double limit = info[k].speed_limit;
    if (limit > 0) integral += std::max(0.0, ego[k].speed() - limit) * dt;
  }
  if (overspeed_integral) *overspeed_integral = integral;
  // Each state stands for dt seconds, so a constant overspeed o scores 1 - o / max_overspeed.
  const double duration = std::max(dt, dt * double(ego.size()));
  return std::max(0.0, 1.0 - integral / (p.max_overspeed * duration));
}

}  // namespace tddm::sim
