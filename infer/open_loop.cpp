#include "infer/open_loop.h"

#include <cmath>
#include <sstream>

namespace tddm::infer {

void OpenLoopMetrics::add(const OpenLoopMetrics& o) {
  count += o.count;
  ade2 += o.ade2, ade4 += o.ade4, ade8 += o.ade8, fde2 += o.fde2, fde4 += o.fde4, fde8 += o.fde8;
  miss += o.miss, collision += o.collision, off_lane += o.off_lane;
  anchor_count += o.anchor_count, anchor_first += o.anchor_first, anchor_last += o.anchor_last;
}

OpenLoopMetrics OpenLoopMetrics::mean() const {
  OpenLoopMetrics m = *this;
  if (count == 0) return m;
  for (double* v : {&m.ade2, &m.ade4, &m.ade8, &m.fde2, &m.fde4, &m.fde8, &m.miss, &m.collision, &m.off_lane}) *v /= count;
  if (anchor_count > 0) m.anchor_first /= anchor_count, m.anchor_last /= anchor_count;
  return m;
}

namespace {

// Lane polygons of a sample (ego frame): left boundary forward, right boundary back.
std::vector<data::Polygon> lane_polygons(const data::SceneSample& s) {
  std::vector<data::Polygon> out;
  for (int l = 0; l < data::kLanes; ++l) {
    const float* lane = &s.lanes[size_t(l) * data::kLanePoints * data::kLaneCols];
    bool any = false;
    for (int k = 0; k < data::kLanePoints * 8 && !any; ++k) any = lane[(k / 8) * data::kLaneCols + k % 8] != 0.0f;
    if (!any) continue;
    data::Polyline left, right;
    for (int p = 0; p < data::kLanePoints; ++p) {
      const float* f = lane + p * data::kLaneCols;
      left.push_back({f[0] + f[4], f[1] + f[5]});
      right.push_back({f[0] + f[6], f[1] + f[7]});
    }
    out.push_back(data::lane_polygon(left, right));
  }
  return out;
}

}  // namespace

OpenLoopMetrics score_plan(const std::vector<data::Pose>& plan, const data::SceneSample& s, double ego_length,
                           double ego_width, double rear_axle_to_center) {
  OpenLoopMetrics m;
  m.count = 1;
  const float* gt = s.ego_agent_future.data();
  double err_sum = 0;
  for (int t = 0; t < data::kFuture; ++t) {
    const double e = std::hypot(plan[t].x - gt[t * 3], plan[t].y - gt[t * 3 + 1]);
    err_sum += e;
    if (t == 19) m.ade2 = err_sum / 20, m.fde2 = e;
    if (t == 39) m.ade4 = err_sum / 40, m.fde4 = e;
    if (t == 79) m.ade8 = err_sum / 80, m.fde8 = e;
  }
  m.miss = m.fde8 > 2.0 ? 1 : 0;
  // Collisions with the logged agents' future boxes (their size from the last observed frame).
  bool hit = false;
  for (int a = 0; a < data::kAgents && !hit; ++a) {
    const float* last = &s.neighbor_agents_past[(size_t(a) * data::kPast + data::kPast - 1) * data::kAgentCols];
    const double width = last[6], length = last[7];
    if (width <= 0 || length <= 0) continue;
    for (int t = 0; t < data::kFuture && !hit; ++t) {
      const float* f = &s.neighbor_agents_future[(size_t(a) * data::kFuture + t) * 3];
      if (f[0] == 0 && f[1] == 0 && f[2] == 0) continue;  // unobserved
      const data::Pose& p = plan[t];
      const data::Box ego{{p.x + std::cos(p.heading) * rear_axle_to_center, p.y + std::sin(p.heading) * rear_axle_to_center},
                          p.heading, ego_length, ego_width};
      hit = data::boxes_overlap(ego, data::Box{{f[0], f[1]}, f[2], length, width});
    }
  }
  m.collision = hit ? 1 : 0;
  // Off lane: a plan point within the lanes' reach (80 m) inside no lane polygon.
  const auto polys = lane_polygons(s);
  bool off = false;
  for (int t = 0; t < data::kFuture && !off; ++t) {
    const data::Vec2 q{plan[t].x, plan[t].y};
    if (q.norm() > 80.0) continue;
    bool inside = false;
    for (const auto& poly : polys)
      if ((inside = data::point_in_polygon(poly, q))) break;
    off = !inside;
  }
  m.off_lane = off ? 1 : 0;
  return m;
}

std::vector<data::Pose> constant_velocity_plan(const data::SceneSample& s) {
  const double vx = s.ego_current_state[4], vy = s.ego_current_state[5];
  const double heading = std::hypot(vx, vy) > 0.2 ? std::atan2(vy, vx) : 0.0;
  std::vector<data::Pose> plan;
  for (int t = 1; t <= data::kFuture; ++t) plan.push_back({vx * 0.1 * t, vy * 0.1 * t, heading});
  return plan;
}

int nearest_anchor_index(const data::Anchors& anchors, const std::vector<data::Pose>& plan) {
  int best = 0;
  double best_d = 1e300;
  for (int k = 0; k < anchors.k; ++k) {
    double d = 0;
    for (int t = 0; t < data::kFuture; ++t) {
      const float* a = &anchors.metres[(size_t(k) * data::kFuture + t) * 4];
      d += (a[0] - plan[t].x) * (a[0] - plan[t].x) + (a[1] - plan[t].y) * (a[1] - plan[t].y);
    }
    if (d < best_d) best_d = d, best = k;
  }
  return best;
}

std::vector<data::Pose> expert_future(const data::SceneSample& s) {
  std::vector<data::Pose> out;
  for (int t = 0; t < data::kFuture; ++t) {
    const float* f = &s.ego_agent_future[size_t(t) * 3];
    out.push_back({f[0], f[1], f[2]});
  }
  return out;
}

std::vector<data::Pose> nearest_anchor(const data::Anchors& anchors, const std::vector<data::Pose>& plan) {
  const int best = nearest_anchor_index(anchors, plan);
  std::vector<data::Pose> out;
  for (int t = 0; t < data::kFuture; ++t) {
    const float* a = &anchors.metres[(size_t(best) * data::kFuture + t) * 4];
    out.push_back({a[0], a[1], std::atan2(a[3], a[2])});
  }
  return out;
}

std::string OpenLoopTable::markdown() const {
  std::ostringstream o;
  o << "| planner | type | samples | ADE 2s | ADE 4s | ADE 8s | FDE 2s | FDE 4s | FDE 8s | miss | collision | off-lane | "
       "anchor acc (first / last path) |\n"
    << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const auto& [planner, types] : rows)
    for (const auto& [type, raw] : types) {
      const OpenLoopMetrics m = raw.mean();
      char acc[64] = "-";
      if (m.anchor_count > 0) std::snprintf(acc, sizeof acc, "%.3f / %.3f", m.anchor_first, m.anchor_last);
      std::snprintf(buf, sizeof buf, "| %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s |\n",
                    planner.c_str(), type.c_str(), m.count, m.ade2, m.ade4, m.ade8, m.fde2, m.fde4, m.fde8, m.miss,
                    m.collision, m.off_lane, acc);
      o << buf;
    }
  return o.str();
}

json OpenLoopTable::to_json() const {
  json j = json::object();
  for (const auto& [planner, types] : rows)
    for (const auto& [type, raw] : types) {
      const OpenLoopMetrics m = raw.mean();
      j[planner][type] = {{"samples", m.count}, {"ade_2s", m.ade2}, {"ade_4s", m.ade4}, {"ade_8s", m.ade8},
                          {"fde_2s", m.fde2},   {"fde_4s", m.fde4}, {"fde_8s", m.fde8}, {"miss_rate", m.miss},
                          {"collision_rate", m.collision},          {"off_lane_rate", m.off_lane}};
      if (m.anchor_count > 0) j[planner][type]["anchor_accuracy"] = {m.anchor_first, m.anchor_last};
    }
  return j;
}

}  // namespace tddm::infer
