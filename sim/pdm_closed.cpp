#include "sim/pdm_closed.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <omp.h>

#include "sim/baselines.h"
#include "sim/proposals.h"
#include "util/error.h"
#include "util/loop_pool.h"

namespace tddm::sim {

using data::EgoState;
using data::Vec2;

namespace {

constexpr double kDt = 0.1;

}  // namespace

nlohmann::json PdmParams::defaults() {
  PdmParams d;
  return {{"lateral_offsets", d.lateral_offsets},
          {"speed_factors", d.speed_factors},
          {"min_gap", d.idm.min_gap},
          {"headway", d.idm.headway},
          {"accel_max", d.idm.accel_max},
          {"decel", d.idm.decel_comfort},
          {"exponent", d.idm.exponent},
          {"proposal_horizon", d.proposal_horizon},
          {"unknown_limit_speed", d.unknown_limit_speed},
          {"map_radius", d.map_radius},
          {"lookahead", d.lookahead},
          {"brake_time", d.brake_time},
          {"brake_max_speed", d.brake_max_speed},
          {"brake_decel", d.brake_decel},
          {"comfort_history", d.comfort_history},
          {"comfort_weight", d.comfort_weight},
          {"consistency_weight", d.consistency_weight},
          {"consistency_horizon", d.consistency_horizon},
          {"consistency_distance", d.consistency_distance}};
}

PdmParams PdmParams::from_json(const nlohmann::json& c) {
  PdmParams p;
  p.lateral_offsets = c.at("lateral_offsets").get<std::vector<double>>();
  p.speed_factors = c.at("speed_factors").get<std::vector<double>>();
  p.idm.min_gap = c.at("min_gap").get<double>();
  p.idm.headway = c.at("headway").get<double>();
  p.idm.accel_max = c.at("accel_max").get<double>();
  p.idm.decel_comfort = c.at("decel").get<double>();
  p.idm.exponent = c.at("exponent").get<double>();
  p.proposal_horizon = c.at("proposal_horizon").get<double>();
  p.unknown_limit_speed = c.at("unknown_limit_speed").get<double>();
  p.map_radius = c.at("map_radius").get<double>();
  p.lookahead = c.at("lookahead").get<double>();
  p.brake_time = c.at("brake_time").get<double>();
  p.brake_max_speed = c.at("brake_max_speed").get<double>();
  p.brake_decel = c.at("brake_decel").get<double>();
  p.comfort_history = c.at("comfort_history").get<int>();
  p.comfort_weight = c.at("comfort_weight").get<double>();
  TDDM_CHECK(p.comfort_weight >= 0, "planner 'pdm-closed': comfort_weight must be >= 0");
  p.consistency_weight = c.at("consistency_weight").get<double>();
  p.consistency_horizon = c.at("consistency_horizon").get<double>();
  p.consistency_distance = c.at("consistency_distance").get<double>();
  TDDM_CHECK(p.comfort_history >= 0, "planner 'pdm-closed': comfort_history must be >= 0");
  TDDM_CHECK(p.consistency_weight >= 0, "planner 'pdm-closed': consistency_weight must be >= 0");
  TDDM_CHECK(p.consistency_horizon > 0 && p.consistency_distance > 0,
             "planner 'pdm-closed': consistency_horizon and consistency_distance must be > 0");
  TDDM_CHECK(!p.lateral_offsets.empty() && !p.speed_factors.empty(), "planner 'pdm-closed': no proposals to make");
  TDDM_CHECK(p.proposal_horizon > 0.5 && p.proposal_horizon <= p.plan_horizon, "planner 'pdm-closed': proposal_horizon ",
             p.proposal_horizon, " must lie in (0.5, ", p.plan_horizon, "]");
  return p;
}

PdmClosedPlanner::PdmClosedPlanner(PdmParams params) : p_(std::move(params)) {
  // TTC inside the scorer: projections at 0.3, 0.6 and 0.9 s, the steps that can fall below 0.95 s.
  ttc_params_ = metric_params_;
  ttc_params_.ttc_step = 0.3;
  ttc_params_.ttc_horizon = 1.2;
}

bool PdmClosedPlanner::update_paths(const data::WorldSnapshot& snap) {
  static const std::vector<int64_t> no_route;
  const auto& route = snap.route_roadblocks ? *snap.route_roadblocks : no_route;
  const double reach = p_.plan_horizon * 40.0 + p_.lookahead;  // up to 40 m/s
  bool rebuilt = false;
  if (!route_.update(*snap.map, route, snap.ego().pose(), reach, &rebuilt)) return false;
  if (!rebuilt && !paths_.empty()) return true;
  paths_.clear();
  paths_.push_back(route_.path());  // the centreline first: progress is measured on it
  for (double offset : p_.lateral_offsets) {
    paths_.emplace_back(*snap.map, route_.lanes(), offset);
    paths_.back().extend_straight(300.0);
  }
  coarse_paths_.clear();
  for (const auto& path : paths_) coarse_paths_.push_back(path.resampled(5.0));
  return true;
}

std::vector<std::vector<AgentFrame>> PdmClosedPlanner::forecast(const data::WorldSnapshot& snap, int steps) const {
  const data::Vec2 center = data::ego_box(snap.ego(), snap.ego_geometry).center;
  std::vector<AgentFrame> now;
  for (const auto& a : snap.agents) {
    const data::AgentState& st = a.now();
    // Agents beyond map_radius of the ego's centre, and tracks the ego has touched before (as the
    // original's collided tracks), are not part of the forecast.
    const double dx = st.x - center.x, dy = st.y - center.y;
    if (!st.valid || dx * dx + dy * dy > p_.map_radius * p_.map_radius) continue;
    if (std::find(collided_.begin(), collided_.end(), a.id) != collided_.end()) continue;
    now.push_back({a.id, a.type, st});
  }
  std::vector<std::vector<AgentFrame>> out(size_t(steps) + 1, now);
  for (int k = 1; k <= steps; ++k)
    for (auto& a : out[size_t(k)]) a.state.x += a.state.vx * kDt * k, a.state.y += a.state.vy * kDt * k;
  return out;
}

// Where each forecast agent lies along a path at each step, for the agents whose box overlaps the
// ego's corridor on it (the projection is searched near the previous step's).
PathOccupancy PdmClosedPlanner::occupancy(const data::WorldSnapshot& snap, int path_index,
                                          const std::vector<std::vector<AgentFrame>>& agents) const {
  const LanePath& path = paths_[size_t(path_index)];
  const EgoState& ego = snap.ego();
  const double half_width = 0.5 * snap.ego_geometry.width;
  PathOccupancy occ;
  occ.s0 = path.project({ego.x, ego.y}).s;
  occ.steps.resize(agents.size());
  const LanePath& coarse = coarse_paths_[size_t(path_index)];
  const double horizon = kDt * double(agents.size() - 1);
  for (size_t i = 0; i < agents[0].size(); ++i) {
    // A coarse look first: an agent far off the path that cannot come close within the horizon is
    // skipped (the 5 m chords sit at most 0.5 m inside the path on the sharpest connectors).
    const data::AgentState& first = agents[0][i].state;
    const data::Projection rough = coarse.project({first.x, first.y}, occ.s0 - 20, occ.s0 + 400);
    if (rough.distance > 10.0 + 0.5 * (first.length + first.width) + std::hypot(first.vx, first.vy) * horizon) continue;
    double hint = rough.s;
    for (size_t k = 0; k < agents.size(); ++k) {
      const data::AgentState& st = agents[k][i].state;
      const double window = k == 0 ? 8.0 : 5.0;  // agents move at most 4 m per step
      const data::Projection pr = path.project({st.x, st.y}, hint - window, hint + window);
      hint = pr.s;
      const double dh = st.heading - pr.heading;
      const double along = 0.5 * (st.length * std::abs(std::cos(dh)) + st.width * std::abs(std::sin(dh)));
      const double across = 0.5 * (st.length * std::abs(std::sin(dh)) + st.width * std::abs(std::cos(dh)));
      if (std::abs(pr.lateral) - across >= half_width) continue;
      occ.steps[k].push_back({pr.s, pr.s - along, st.vx * std::cos(pr.heading) + st.vy * std::sin(pr.heading)});
    }
  }
  return occ;
}

// IDM along path `path` behind the forecast agents and before red lights, from the ego's place on
// it: the arc length reached every 0.1 s, occ.s0 first.
std::vector<double> PdmClosedPlanner::idm_profile(const data::WorldSnapshot& snap, int path_index, double target_speed,
                                                  const PathOccupancy& occ) const {
  const LanePath& path = paths_[size_t(path_index)];
  const data::VehicleGeometry& g = snap.ego_geometry;
  const int steps = int(std::lround(p_.plan_horizon / kDt));
  const double to_front = g.rear_axle_to_center + 0.5 * g.length;
  auto light = [&snap](int64_t id) { return snap.light(id); };
  const double stop = red_light_stop(*snap.map, path, occ.s0 + to_front, p_.lookahead, light);

  IdmParams idm = p_.idm;
  idm.target_speed = target_speed;
  std::vector<double> profile;
  double s = occ.s0, v = snap.ego().vx;
  for (int k = 0; k <= steps; ++k) {
    profile.push_back(s);
    if (k == steps) break;
    const double center = s + g.rear_axle_to_center, front = s + to_front;
    double gap = stop - front, leader_speed = 0.0;
    for (const OnPath& o : occ.steps[size_t(k)])
      if (o.s_center > center && o.s_rear - front < gap) gap = o.s_rear - front, leader_speed = std::max(0.0, o.speed);
    if (gap > p_.lookahead) gap = std::numeric_limits<double>::infinity();
    // As in PDM's batch IDM: the gap is clamped at the minimum gap and the acceleration clipped to
    // [-decel, accel_max] (with exponent 10, a target far below the current speed would otherwise
    // ask for an arbitrarily hard stop).
    const double a = std::min(idm.accel_max, idm_acceleration(idm, v, std::max(gap, idm.min_gap), leader_speed,
                                                              /*decel_limit=*/idm.decel_comfort));
    const double v_next = std::max(0.0, v + a * kDt);
    s += 0.5 * (v + v_next) * kDt;
    v = v_next;
  }
  return profile;
}

// The plan includes t = 0 (the path point beside the ego), so the tracker sees the offset.
Trajectory PdmClosedPlanner::idm_rollout(const data::WorldSnapshot& snap, int path_index, double target_speed,
                                         const PathOccupancy& occ) const {
  const std::vector<double> profile = idm_profile(snap, path_index, target_speed, occ);
  Trajectory plan;
  for (size_t k = 0; k < profile.size(); ++k) {
    plan.t.push_back(kDt * double(k));
    plan.poses.push_back(paths_[size_t(path_index)].at(profile[k]));
  }
  return plan;
}

// The speed limit of the centreline's lane under the ego, or unknown_limit_speed where it has none.
double PdmClosedPlanner::lane_speed_limit(const data::WorldSnapshot& snap) const {
  const EgoState& ego = snap.ego();
  const double limit = snap.map->lanes[size_t(paths_[0].lane_at(paths_[0].project({ego.x, ego.y}).s))].speed_limit;
  return limit > 0 ? limit : p_.unknown_limit_speed;
}

// Every external proposal's path with the IDM timing of the centreline (its leaders and red lights),
// one copy per factor of mix.idm_speed_factors, appended after the external proposals.
void PdmClosedPlanner::add_idm_timed(const data::WorldSnapshot& snap, const std::vector<ExternalProposal>& external,
                                     const ProposalMix& mix, const std::vector<std::vector<AgentFrame>>& agents) {
  if (mix.idm_speed_factors.empty() || external.empty()) return;
  const data::Pose ego = snap.ego().pose();
  const PathOccupancy occ = occupancy(snap, 0, agents);
  const double speed_limit = mix.idm_target_from_plan ? 0.0 : lane_speed_limit(snap);
  // The arc length reached every kDt from the ego's place, one profile per factor; aimed at the
  // limit, every proposal shares them.
  auto profile = [&](double target, size_t f) {
    std::vector<double> s = idm_profile(snap, 0, mix.idm_speed_factors[f] * target, occ);
    for (double& v : s) v -= occ.s0;
    return s;
  };
  std::vector<std::vector<double>> shared;
  if (!mix.idm_target_from_plan)
    for (size_t f = 0; f < mix.idm_speed_factors.size(); ++f) shared.push_back(profile(speed_limit, f));
  for (size_t i = 0; i < external.size(); ++i) {
    const Trajectory& plan = external[i].plan;
    if (plan.poses.empty()) continue;
    const double horizon = plan.t.back();
    const double to_plan_speed = mix.idm_target_from_plan && horizon > 0 ? path_length(plan, ego) / horizon : 0.0;
    std::vector<double> own;
    for (size_t f = 0; f < mix.idm_speed_factors.size(); ++f) {
      const std::vector<double>& s = mix.idm_target_from_plan ? (own = profile(to_plan_speed, f)) : shared[f];
      std::vector<double> t(s.size());
      for (size_t k = 0; k < s.size(); ++k) t[k] = kDt * double(k);
      PdmProposal pr;
      pr.source = int(i), pr.timing = int(f), pr.prior = external[i].prior;
      pr.plan = retime_along(plan, ego, t, s);
      proposals_.push_back(std::move(pr));
    }
  }
}

namespace {
// The threads the scorer's parallel parts may use: the caller's setting (simulate --jobs runs a
// planner per thread, each set to one; for_each_item itself stays serial inside an OpenMP team).
int scorer_threads() { return omp_get_max_threads(); }
}  // namespace

// The tracks the ego touches now have collided already (and are left out from now on).
void PdmClosedPlanner::note_collided_now(const data::WorldSnapshot& snap, const std::vector<AgentFrame>& agents_now) {
  const data::Box ego_now = data::ego_box(snap.ego(), snap.ego_geometry);
  for (const auto& a : agents_now)
    if (data::boxes_overlap(ego_now, a.state.box())) collided_.push_back(a.id);
}

// One proposal's terms from its roll-out: the multipliers (collision, drivable area, direction),
// TTC, comfort with the ego's recent motion, and the raw progress along the centreline. Reads the
// planner's state only; `query` is the calling block's memo.
void PdmClosedPlanner::score_alone(const data::WorldSnapshot& snap, const std::vector<std::vector<AgentFrame>>& agents,
                                   const LatticeMapQuery& query, PdmProposal& pr) const {
  const data::VehicleGeometry& g = snap.ego_geometry;
  const int window = int(std::lround(metric_params_.direction_window_s / kDt));
  const double ego_radius = 0.5 * (g.length + g.width);
  const auto& states = pr.simulated;
  std::vector<EgoMapInfo> info;
  info.reserve(states.size());
  for (const auto& e : states) info.push_back(ego_map_info(query, e, g, /*speed_limit=*/false));

  std::vector<CollisionEvent> events;
  std::vector<int64_t> collided = collided_;
  double ttc = 1e9, outside = 0;
  for (size_t j = 0; j < states.size(); ++j) {
    const data::Box box = data::ego_box(states[j], g);
    std::vector<int64_t> touching;
    for (const AgentFrame& a : agents[j]) {
      // Bounding circles first: most agents are far from the ego.
      const double dx = a.state.x - box.center.x, dy = a.state.y - box.center.y;
      const double reach = ego_radius + 0.5 * (a.state.length + a.state.width);
      if (dx * dx + dy * dy > reach * reach) continue;
      if (!data::boxes_overlap(box, a.state.box())) continue;
      touching.push_back(a.id);
      if (std::find(collided.begin(), collided.end(), a.id) != collided.end()) continue;
      collided.push_back(a.id);
      CollisionEvent e;
      e.step = int(j), e.track_id = a.id, e.type = a.type;
      e.kind = classify_collision(states[j], box, a.state, metric_params_);
      e.at_fault = collision_at_fault(e.kind, info[j]);
      if (e.at_fault) pr.time_to_collision = std::min(pr.time_to_collision, kDt * double(j));
      events.push_back(e);
    }
    ttc = std::min(ttc, time_to_collision(states[j], g, info[j], agents[j], touching, ttc_params_));
    outside = std::max(outside, info[j].outside_drivable);
  }
  pr.metric.collision = collision_score(events, metric_params_);
  pr.metric.drivable = outside >= metric_params_.max_outside_drivable ? 0.0 : 1.0;
  pr.metric.direction = direction_score(worst_reverse_progress(direction_progress(query, states, g), window), metric_params_);
  const bool at_fault = pr.time_to_collision < 1e8;
  pr.metric.ttc = (ttc < metric_params_.ttc_threshold || at_fault) ? 0.0 : 1.0;
  // The ego's past states before the current one, then the roll-out: the comfort check's window.
  const auto& history = snap.ego_history;
  const size_t past = std::min(size_t(p_.comfort_history), history.empty() ? 0 : history.size() - 1);
  std::vector<EgoState> motion;
  motion.reserve(past + states.size());
  if (past > 0) motion.assign(history.end() - 1 - std::ptrdiff_t(past), history.end() - 1);
  motion.insert(motion.end(), states.begin(), states.end());
  pr.metric.comfort = comfort_violation(motion, kDt, metric_params_, past).empty() ? 1.0 : 0.0;
  const Vec2 c0 = data::ego_box(states.front(), g).center, c1 = data::ego_box(states.back(), g).center;
  pr.raw_progress = paths_[0].project(c1).s - paths_[0].project(c0).s;
}

// Every proposal simulated and given its terms. Distinct plans run in parallel, block b taking every
// blocks-th of them with its own map memo (a memo only caches: which block fills which cell changes no
// result, so the bits do not depend on the thread count); twins copy their original's.
void PdmClosedPlanner::simulate_and_score(const data::WorldSnapshot& snap, const std::vector<std::vector<AgentFrame>>& agents) {
  std::vector<size_t> distinct;
  for (size_t i = 0; i < proposals_.size(); ++i)
    if (proposals_[i].same_as < 0) distinct.push_back(i);
  const int threads = scorer_threads();
  const size_t blocks = std::max<size_t>(1, std::min(distinct.size(), size_t(threads)));
  while (block_queries_.size() + 1 < blocks) block_queries_.push_back(std::make_unique<LatticeMapQuery>(*snap.map));
  for_each_item(int64_t(blocks), threads, [&](int64_t b) {
    const LatticeMapQuery& query = b == 0 ? *map_query_ : *block_queries_[size_t(b) - 1];
    for (size_t k = size_t(b); k < distinct.size(); k += blocks) {
      PdmProposal& pr = proposals_[distinct[k]];
      simulate(snap, pr);
      score_alone(snap, agents, query, pr);
    }
  });
  for (PdmProposal& pr : proposals_) {
    if (pr.same_as < 0) continue;
    const PdmProposal& twin = proposals_[size_t(pr.same_as)];
    pr.simulated = twin.simulated;
    pr.metric = twin.metric, pr.time_to_collision = twin.time_to_collision, pr.raw_progress = twin.raw_progress;
  }
}

// The weighted score of every proposal from its terms.
void PdmClosedPlanner::rank(double prior_weight) {
  // Progress normalised by the best progress among proposals that pass the multipliers.
  // The prior term, likewise relative to the call's best prior.
  double best = 0, top_prior = 0;
  for (const auto& pr : proposals_) {
    best = std::max(best, pr.raw_progress * pr.metric.multiplier());
    top_prior = std::max(top_prior, pr.prior);
  }
  for (auto& pr : proposals_) {
    const double multiplier = pr.metric.multiplier();
    pr.metric.progress = best > 0.1 ? pr.raw_progress * multiplier / best : (multiplier > 0 ? 1.0 : 0.0);
    const double prior = top_prior > 0 ? pr.prior / top_prior : 0.0;
    const double wc = p_.consistency_weight;
    pr.consistency = consistency(pr.simulated);
    // nuPlan's weights for progress and TTC (MetricParams); comfort's is PDM's own option.
    const double wp = metric_params_.w_progress, wt = metric_params_.w_ttc, wf = p_.comfort_weight;
    pr.score = multiplier *
               (wp * pr.metric.progress + wt * pr.metric.ttc + wf * pr.metric.comfort + prior_weight * prior +
                wc * pr.consistency) /
               (wp + wt + wf + prior_weight + wc);
  }
}

// 1 - (mean distance to the previous choice's prediction) / consistency_distance, clipped to [0, 1];
// 1 when there is no previous choice (the first call, after a brake or a stop).
double PdmClosedPlanner::consistency(const std::vector<EgoState>& simulated) const {
  if (previous_.empty()) return 1.0;
  const size_t n = std::min({simulated.size(), previous_.size(), size_t(std::lround(p_.consistency_horizon / kDt)) + 1});
  double sum = 0;
  for (size_t k = 0; k < n; ++k) sum += std::hypot(simulated[k].x - previous_[k].x, simulated[k].y - previous_[k].y);
  return std::max(0.0, 1.0 - sum / double(n) / p_.consistency_distance);
}

// Highest score; equal scores go to the higher prior, then to the lower index (deterministic).
size_t PdmClosedPlanner::best_proposal() const {
  size_t best = 0;
  for (size_t i = 1; i < proposals_.size(); ++i) {
    const PdmProposal &a = proposals_[i], &b = proposals_[best];
    if (a.score > b.score || (a.score == b.score && a.prior > b.prior)) best = i;
  }
  return best;
}

// The proposal's first proposal_horizon seconds through the LQR tracker and the bicycle.
void PdmClosedPlanner::simulate(const data::WorldSnapshot& snap, PdmProposal& pr) const {
  const EgoState& ego = snap.ego();
  const int sim_steps = int(std::lround(p_.proposal_horizon / kDt));
  const ReferenceTrajectory ref(pr.plan, ego.pose());
  pr.simulated.reserve(size_t(sim_steps) + 1);
  pr.simulated.push_back(ego);
  for (int k = 0; k < sim_steps; ++k) pr.simulated.push_back(track_step(pr.simulated.back(), ref, kDt * k, tracker_));
}

Trajectory PdmClosedPlanner::brake_plan(const EgoState& ego) const {
  Trajectory plan;
  double s = 0, v = ego.vx;
  const int steps = int(std::lround(p_.plan_horizon / kDt));
  for (int k = 1; k <= steps; ++k) {
    const double v_next = std::max(0.0, v - p_.brake_decel * kDt);
    s += 0.5 * (v + v_next) * kDt;
    v = v_next;
    plan.t.push_back(kDt * k);
    plan.poses.push_back({ego.x + s * std::cos(ego.heading), ego.y + s * std::sin(ego.heading), ego.heading});
  }
  return plan;
}

namespace {

// The bits of a plan's times and poses, hashed (FNV-1a).
uint64_t plan_hash(const Trajectory& plan) {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&h](double v) {
    uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    h = (h ^ bits) * 1099511628211ull;
  };
  for (double t : plan.t) mix(t);
  for (const data::Pose& p : plan.poses) mix(p.x), mix(p.y), mix(p.heading);
  return h;
}

bool same_bits(const Trajectory& a, const Trajectory& b) {
  return a.t.size() == b.t.size() && a.poses.size() == b.poses.size() &&
         std::memcmp(a.t.data(), b.t.data(), sizeof(double) * a.t.size()) == 0 &&
         std::memcmp(a.poses.data(), b.poses.data(), sizeof(data::Pose) * a.poses.size()) == 0;
}

// Proposals whose plans are bit for bit those of an earlier one (IDM timings that agree behind a
// leader or at a stop, for instance) point at it: the roll-out and its score would be the same.
void mark_identical_plans(std::vector<PdmProposal>& proposals) {
  std::vector<uint64_t> hashes(proposals.size());
  for (size_t i = 0; i < proposals.size(); ++i) {
    hashes[i] = plan_hash(proposals[i].plan);
    for (size_t j = 0; j < i && proposals[i].same_as < 0; ++j)
      if (proposals[j].same_as < 0 && hashes[j] == hashes[i] && same_bits(proposals[j].plan, proposals[i].plan))
        proposals[i].same_as = int(j);
  }
}

}  // namespace

Trajectory PdmClosedPlanner::plan_with(const data::WorldSnapshot& snap, const std::vector<ExternalProposal>& external,
                                       const ProposalMix& mix) {
  proposals_.clear();
  chosen_ = -1;
  if (!map_query_ || &map_query_->map() != snap.map) {
    map_query_ = std::make_unique<LatticeMapQuery>(*snap.map);
    block_queries_.clear();
  }
  braked_ = false;
  const EgoState& ego = snap.ego();
  if (!update_paths(snap)) {  // off the lane graph: no centreline to measure progress on
    previous_.clear();
    if (external.empty()) return standing_plan(ego.pose());
    size_t top = 0;
    for (size_t i = 1; i < external.size(); ++i)
      if (external[i].prior > external[top].prior) top = i;
    chosen_ = int(top);
    return external[top].plan;
  }

  const int plan_steps = int(std::lround(p_.plan_horizon / kDt));
  const auto agents = forecast(snap, plan_steps);
  if (mix.centreline) {  // path-major, as the offsets and factors are listed; built in parallel
    const double speed_limit = lane_speed_limit(snap);
    const size_t paths = p_.lateral_offsets.size(), speeds = p_.speed_factors.size();
    std::vector<PathOccupancy> occ(paths);
    for_each_item(int64_t(paths), scorer_threads(), [&](int64_t pi) { occ[size_t(pi)] = occupancy(snap, int(pi) + 1, agents); });
    std::vector<PdmProposal> centre(paths * speeds);
    for_each_item(int64_t(centre.size()), scorer_threads(), [&](int64_t k) {
      const size_t pi = size_t(k) / speeds, si = size_t(k) % speeds;
      PdmProposal& pr = centre[size_t(k)];
      pr.path = int(pi), pr.speed = int(si);
      pr.plan = idm_rollout(snap, int(pi) + 1, p_.speed_factors[si] * speed_limit, occ[pi]);
    });
    for (PdmProposal& pr : centre) proposals_.push_back(std::move(pr));
  }
  TDDM_CHECK(mix.external_timing || !mix.idm_speed_factors.empty(),
             "pdm-closed: external proposals without their own timing need IDM speed factors");
  for (size_t i = 0; mix.external_timing && i < external.size(); ++i) {
    PdmProposal pr;
    pr.source = int(i);
    pr.prior = external[i].prior;
    pr.plan = external[i].plan;
    proposals_.push_back(std::move(pr));
  }
  add_idm_timed(snap, external, mix, agents);
  TDDM_CHECK(!proposals_.empty(), "pdm-closed: no proposals to score (centreline off and no external proposals)");
  mark_identical_plans(proposals_);
  note_collided_now(snap, agents[0]);
  simulate_and_score(snap, agents);
  rank(mix.prior_weight);

  const size_t best = best_proposal();
  if (proposals_[best].time_to_collision <= p_.brake_time && ego.vx <= p_.brake_max_speed) {
    braked_ = true;
    previous_.clear();
    return brake_plan(ego);
  }
  chosen_ = int(best);
  // The roll-out's state k + 1 is where this choice puts the ego k steps after the next call.
  previous_.assign(proposals_[best].simulated.begin() + 1, proposals_[best].simulated.end());
  return proposals_[best].plan;
}

}  // namespace tddm::sim
