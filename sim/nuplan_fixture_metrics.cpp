// The devkit metrics of the fixtures, written from their definitions in nuplan-devkit: the ego-state
// signals with the devkit's filters, its statistics, the open-loop comparisons of the devkit test's
// SimplePlanner trajectories with the expert, and collisions and time to collision through our own
// CLS functions (find_collisions, time_to_collision), which make the same computation.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>

#include "sim/metrics.h"
#include "sim/nuplan_fixture.h"
#include "sim/savgol.h"
#include "util/error.h"

namespace tddm::sim::nuplan {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const data::VehicleGeometry kPacifica{};  // our defaults are the devkit's get_pacifica_parameters()

double round8(double v) { return std::nearbyint(v * 1e8) / 1e8; }  // np.round(x, 8)
std::vector<double> round8(std::vector<double> v) {
  for (double& x : v) x = round8(x);
  return v;
}

double mean(const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size()); }

data::Vec2 center(const data::EgoState& e) { return data::ego_box(e, kPacifica).center; }

void need_states(const Fixture& f, size_t n) {
  TDDM_CHECK(f.ego.size() >= n, f.path, ": metric '", f.metric, "' needs at least ", n, " ego states, the fixture has ",
             f.ego.size());
}

// ---- statistics (MetricBase._compute_time_series_statistic, nan-aware) ----

Statistic series_statistic(const std::string& type, const std::vector<double>& values) {
  std::vector<double> v;
  for (double x : values)
    if (!std::isnan(x)) v.push_back(x);
  TDDM_CHECK(!v.empty(), "nuplan fixture: a time series with no values");
  if (type == "MAX") return {type, *std::max_element(v.begin(), v.end())};
  if (type == "MIN") return {type, *std::min_element(v.begin(), v.end())};
  if (type == "MEAN") return {type, mean(v)};
  return {type, p90_closest_observation(v)};
}

// WithinBoundMetricBase: all values strictly inside the bounds. As in Python, a bound of 0 counts as
// absent, and without bounds there is no status.
std::optional<bool> within(const std::vector<double>& v, std::optional<double> lo, std::optional<double> hi) {
  if (!(lo && *lo != 0) && !(hi && *hi != 0)) return std::nullopt;
  const double l = lo.value_or(-kInf), h = hi.value_or(kInf);
  return std::all_of(v.begin(), v.end(), [&](double x) { return x > l && x < h; });
}

MetricResult bounded_series(const Fixture& f, const std::vector<double>& v, std::optional<double> lo = std::nullopt,
                            std::optional<double> hi = std::nullopt) {
  MetricResult r;
  for (const char* type : {"MAX", "MIN", "MEAN", "P90"}) r.statistics.push_back(series_statistic(type, v));
  if (const auto ok = within(v, lo, hi)) r.statistics.push_back({"BOOLEAN", *ok ? 1.0 : 0.0});
  r.time_series = TimeSeries{f.time_us, v};
  return r;
}

// ---- ego-state signals (state_extractors.py) ----

// approximate_derivatives' sample spacing: the mean step of strictly increasing time stamps.
double mean_step_s(const Fixture& f) {
  for (size_t k = 1; k < f.time_us.size(); ++k)
    TDDM_CHECK(f.time_us[k] > f.time_us[k - 1], f.path, ": ego time stamps must increase (state ", k, ")");
  return double(f.time_us.back() - f.time_us.front()) * 1e-6 / double(f.time_us.size() - 1);
}

// extract_ego_acceleration: Savitzky-Golay smoothing (window 8, order 2). 'x' and 'y' are the
// devkit's centre-of-box accelerations, the rear axle's plus 1.461 m x (yaw rate^2 + yaw
// acceleration) along x; fixture states have no angular velocity, so they are the rear axle's.
std::vector<double> acceleration(const Fixture& f, char coordinate) {
  need_states(f, 3);
  std::vector<double> a;
  for (const auto& e : f.ego) a.push_back(coordinate == 'x' ? e.ax : coordinate == 'y' ? e.ay : std::hypot(e.ax, e.ay));
  return round8(scipy_savgol(a, std::min<int>(8, int(a.size())), 2, 0, 1.0));
}

// extract_ego_jerk: the derivative (window 15, order 2) of the already smoothed acceleration.
std::vector<double> jerk(const Fixture& f, char coordinate) {
  const std::vector<double> a = acceleration(f, coordinate);
  return round8(scipy_savgol(a, std::min<int>(15, int(a.size())), 2, 1, mean_step_s(f)));
}

// extract_ego_yaw_rate: derivatives of the unwrapped heading (window 5; order 2 for the rate, 3 for
// the acceleration). Our comfort metric filters the heading the same way.
std::vector<double> yaw_derivative(const Fixture& f, int deriv, int order) {
  need_states(f, size_t(order) + 1);
  std::vector<double> h;
  double adjust = 0;  // phase_unwrap: successive steps brought within pi
  for (size_t k = 0; k < f.ego.size(); ++k) {
    if (k > 0) adjust += std::nearbyint((f.ego[k].heading - f.ego[k - 1].heading) / (2 * M_PI));
    h.push_back(f.ego[k].heading - 2 * M_PI * adjust);
  }
  return round8(savgol(h, std::min<int>(5, int(h.size())), order, deriv, mean_step_s(f)));
}

std::vector<MetricResult> ego_is_comfortable(const Fixture& f) {
  // The six bounds of the devkit's test (the CLS thresholds).
  const bool ok = *within(jerk(f, 'm'), -8.37, 8.37) && *within(acceleration(f, 'y'), -4.89, 4.89) &&
                  *within(acceleration(f, 'x'), -4.05, 2.40) && *within(jerk(f, 'x'), -4.13, 4.13) &&
                  *within(yaw_derivative(f, 2, 3), -1.93, 1.93) && *within(yaw_derivative(f, 1, 2), -0.95, 0.95);
  return {MetricResult{{{"BOOLEAN", ok ? 1.0 : 0.0}}, std::nullopt}};
}

std::vector<MetricResult> ego_mean_speed(const Fixture& f) {
  std::vector<double> v;
  for (const auto& e : f.ego) v.push_back(e.speed());
  return {MetricResult{{{"VALUE", mean(v)}}, std::nullopt}};
}

// ---- comparisons with the expert ----

void need_expert(const Fixture& f) {
  TDDM_CHECK(!f.expert.empty(), f.path, ": key 'expert_ego_states' is missing or empty (metric '", f.metric,
             "' compares the ego with the expert)");
}

// EgoExpertL2Error(WithYaw): centre distance per state (+ weight x |heading difference|).
std::vector<MetricResult> expert_l2(const Fixture& f, double heading_weight) {
  need_expert(f);
  const size_t n = f.ego.size();
  TDDM_CHECK(n == f.expert.size() || n + 1 == f.expert.size(), f.path, ": ", n, " ego states but ", f.expert.size(),
             " in 'expert_ego_states' (the devkit needs as many, or one more)");
  std::vector<double> error;
  for (size_t k = 0; k < n; ++k) {
    double d = (center(f.ego[k]) - center(f.expert[k])).norm();
    if (heading_weight != 0) d += heading_weight * std::abs(data::wrap_angle(f.ego[k].heading - f.expert[k].heading));
    error.push_back(d);
  }
  MetricResult r;
  for (const char* type : {"MAX", "MEAN", "P90"}) r.statistics.push_back(series_statistic(type, error));
  r.time_series = TimeSeries{f.time_us, error};
  return {r};
}

struct Planned {
  int64_t time_us = 0;
  data::EgoState state;
};

// The trajectory the devkit test gives every sample: SimplePlanner (10 s at 1 s, acceleration 0,
// max_velocity 5) through its KinematicBicycleModel with zero steering. Above 5 m/s the planner sets
// the acceleration reaching 5 m/s in one step; the model's command filter then keeps the state's
// acceleration, which therefore persists on later steps.
std::vector<Planned> simple_planner(const data::EgoState& ego, int64_t t0) {
  data::EgoState s = ego;
  s.ax = 0, s.ay = 0;
  std::vector<Planned> out{{t0, s}};
  for (int k = 1; k <= 10; ++k) {
    if (s.speed() > 5.0) s.ax = 5.0 - s.speed();
    s.x += s.vx * std::cos(s.heading);  // forward Euler over 1 s, rear axle along its heading
    s.y += s.vx * std::sin(s.heading);
    s.vx += s.ax, s.vy = 0;
    out.push_back({t0 + int64_t(k) * 1000000, s});
  }
  return out;
}

data::EgoState planned_at(const std::vector<Planned>& traj, int64_t t) {
  size_t i = 1;
  while (i + 1 < traj.size() && traj[i].time_us < t) ++i;
  const Planned &a = traj[i - 1], &b = traj[i];
  const double u = double(t - a.time_us) / double(b.time_us - a.time_us);
  data::EgoState s = a.state;
  s.x += u * (b.state.x - a.state.x), s.y += u * (b.state.y - a.state.y);
  s.heading += u * data::wrap_angle(b.state.heading - a.state.heading);
  return s;
}

// PlannerExpertAverageL2ErrorStatistics' errors, per horizon (rows) and sampled frame (columns).
struct OpenLoop {
  std::vector<std::vector<double>> ade, max_de, fde, ahe, fhe;
  std::vector<int64_t> time_us;
};

const std::vector<int> kHorizons = {3, 5, 8};  // s, compared at 1 Hz (the devkit test's parameters)

OpenLoop open_loop_errors(const Fixture& f) {
  need_expert(f);
  const int frequency = 1, H = kHorizons.back();
  const int step = int((1.0 / f.database_interval) / frequency);
  TDDM_CHECK(step >= 1, f.path, ": the states are ", f.database_interval, " s apart, more than the 1 s comparison step");
  std::vector<size_t> sampled;
  for (size_t k = 0; k < f.ego.size(); k += size_t(step)) sampled.push_back(k);
  // The expert sampled at the step, then the mock scenario's future of the last sample (the test's
  // get_ego_future_trajectory: H states after it at stride H / (H / frequency)).
  std::vector<data::EgoState> expert;
  std::vector<int64_t> expert_t;
  for (size_t k = 0; k < f.expert.size(); k += size_t(step)) expert.push_back(f.expert[k]), expert_t.push_back(f.expert_time_us[k]);
  const int samples = H / frequency, stride = H / samples;
  for (size_t k = sampled.back() + size_t(stride), taken = 0; k <= sampled.back() + size_t(H) && k < f.expert.size() &&
                                                              taken < size_t(samples); k += size_t(stride), ++taken)
    expert.push_back(f.expert[k]), expert_t.push_back(f.expert_time_us[k]);

  OpenLoop o;
  for (auto* m : {&o.ade, &o.max_de, &o.fde, &o.ahe, &o.fhe}) m->assign(kHorizons.size(), std::vector<double>(sampled.size()));
  for (size_t frame = 0; frame < sampled.size(); ++frame) {
    const auto plan = simple_planner(f.ego[sampled[frame]], f.time_us[sampled[frame]]);
    TDDM_CHECK(frame + H < expert.size() && expert_t[frame + H] <= plan.back().time_us && expert_t[frame] >= plan.front().time_us,
               f.path, ": 'expert_ego_states' do not cover ", H, " s after frame ", frame, " at the plan's times");
    std::vector<double> distance, heading;
    for (size_t i = 1; i <= size_t(H); ++i) {
      const data::EgoState p = planned_at(plan, expert_t[frame + i]), &e = expert[frame + i];
      distance.push_back((center(p) - center(e)).norm());
      heading.push_back(std::abs(data::wrap_angle(p.heading - e.heading)));
    }
    for (size_t h = 0; h < kHorizons.size(); ++h) {
      const size_t n = size_t(kHorizons[h] / frequency);
      const std::vector<double> d(distance.begin(), distance.begin() + n), a(heading.begin(), heading.begin() + n);
      o.ade[h][frame] = mean(d), o.max_de[h][frame] = *std::max_element(d.begin(), d.end()), o.fde[h][frame] = d.back();
      o.ahe[h][frame] = mean(a), o.fhe[h][frame] = a.back();
    }
  }
  o.time_us.assign(expert_t.begin(), expert_t.begin() + std::ptrdiff_t(sampled.size()));
  return o;
}

// _construct_open_loop_metric_results: the mean per horizon, mean <= threshold, the overall mean, and
// the per-frame mean over horizons as time series.
std::vector<MetricResult> open_loop_result(const std::vector<std::vector<double>>& m, const std::vector<int64_t>& t,
                                           double threshold) {
  MetricResult r;
  std::vector<double> all, per_frame(m[0].size(), 0.0);
  for (const auto& row : m) {
    r.statistics.push_back({"MEAN", mean(row)});
    all.insert(all.end(), row.begin(), row.end());
    for (size_t k = 0; k < row.size(); ++k) per_frame[k] += row[k] / double(m.size());
  }
  r.statistics.push_back({"BOOLEAN", mean(all) <= threshold ? 1.0 : 0.0});
  r.statistics.push_back({"MEAN", mean(all)});
  r.time_series = TimeSeries{t, per_frame};
  return {r};
}

std::vector<MetricResult> miss_rate(const Fixture& f) {
  const OpenLoop o = open_loop_errors(f);
  const double max_displacement[] = {6, 8, 16}, max_miss_rate = 0.3;
  MetricResult r;
  bool ok = true;
  for (size_t h = 0; h < kHorizons.size(); ++h) {
    double misses = 0;
    for (double d : o.max_de[h]) misses += d > max_displacement[h] ? 1 : 0;
    const double rate = misses / double(o.max_de[h].size());
    r.statistics.push_back({"RATIO", rate});
    ok = ok && rate <= max_miss_rate;
  }
  r.statistics.push_back({"BOOLEAN", ok ? 1.0 : 0.0});
  return {r};
}

// ---- collisions and time to collision, through our CLS functions ----

std::vector<CollisionEvent> collisions(const Fixture& f, const MapFacts& facts) {
  data::Scenario scenario;  // only its ego geometry (the Pacifica) is read
  SimLog log;
  log.scenario = &scenario;
  log.dt = f.database_interval;
  log.ego = f.ego;
  log.agents = f.agents;
  EgoMapInfo info;
  info.in_single_lane = !facts.ego_in_multiple_lanes;
  info.in_intersection = facts.ego_in_intersection;
  return find_collisions(log, std::vector<EgoMapInfo>(f.ego.size(), info), MetricParams{});
}

const data::AgentState& agent_state(const Fixture& f, const CollisionEvent& e) {
  for (const AgentFrame& a : f.agents[size_t(e.step)])
    if (a.id == e.track_id) return a.state;
  fail(f.path, ": collided track ", e.track_id, " not found");
}

// ego_delta_v_collision: equal masses, so half the magnitude of the velocity difference.
double collision_energy(const data::EgoState& ego, const data::AgentState& other) {
  const double v = ego.speed(), w = std::hypot(other.vx, other.vy);
  return 0.5 * std::sqrt(v * v + w * w - 2 * v * w * std::cos(ego.heading - other.heading));
}

std::vector<MetricResult> at_fault_collisions(const Fixture& f, const MapFacts& facts) {
  std::vector<double> energy[3];  // per AgentClass
  for (const CollisionEvent& e : collisions(f, facts))
    if (e.at_fault) energy[int(agent_class(e.type))].push_back(collision_energy(f.ego[size_t(e.step)], agent_state(f, e)));
  const double total = double(energy[0].size() + energy[1].size() + energy[2].size());
  MetricResult r;
  r.statistics = {{"BOOLEAN", total == 0 ? 1.0 : 0.0}, {"COUNT", total}};
  const AgentClass order[] = {AgentClass::Vru, AgentClass::Vehicle, AgentClass::Object};  // the devkit's order
  for (AgentClass c : order) r.statistics.push_back({"COUNT", double(energy[int(c)].size())});
  for (AgentClass c : order) {
    const auto& v = energy[int(c)];
    if (v.empty()) continue;
    r.statistics.push_back({"MAX", *std::max_element(v.begin(), v.end())});
    r.statistics.push_back({"MIN", *std::min_element(v.begin(), v.end())});
    r.statistics.push_back({"MEAN", mean(v)});
  }
  return {r};
}

double parameter(const Fixture& f, const char* key) {
  const auto it = f.metric_parameters.find(key);
  TDDM_CHECK(it != f.metric_parameters.end(), f.path, ": key 'metric_parameters.", key, "' is missing");
  TDDM_CHECK(it->is_number(), f.path, ": key 'metric_parameters.", key, "' must be a number");
  return it->get<double>();
}

// TimeToCollisionStatistics: 0 at an at-fault collision; else our time_to_collision over the tracks
// that have not collided yet (collided tracks stay out for the rest of the run).
std::vector<MetricResult> time_to_collision_metric(const Fixture& f, const MapFacts& facts) {
  MetricParams p;
  p.ttc_step = parameter(f, "time_step_size");
  p.ttc_horizon = parameter(f, "time_horizon");
  const double least_min_ttc = parameter(f, "least_min_ttc");
  TDDM_CHECK(p.ttc_step > 0 && p.ttc_horizon > 0, f.path, ": key 'metric_parameters.time_step_size' and 'time_horizon' must be > 0");
  const auto events = collisions(f, facts);
  EgoMapInfo info;
  info.in_single_lane = !facts.ego_in_multiple_lanes;
  info.in_intersection = facts.ego_in_intersection;
  std::vector<double> ttc;
  for (size_t k = 0; k < f.ego.size(); ++k) {
    std::vector<int64_t> collided;
    bool at_fault_now = false;
    for (const auto& e : events)
      if (size_t(e.step) <= k) collided.push_back(e.track_id), at_fault_now = at_fault_now || (e.at_fault && size_t(e.step) == k);
    const double t = at_fault_now ? 0.0 : time_to_collision(f.ego[k], kPacifica, info, f.agents[k], collided, p);
    ttc.push_back(t >= 1e9 ? kInf : t);
  }
  const bool ok = std::all_of(ttc.begin(), ttc.end(), [&](double t) { return least_min_ttc < t; });
  MetricResult r;
  r.statistics = {{"MIN", *std::min_element(ttc.begin(), ttc.end())}, {"BOOLEAN", ok ? 1.0 : 0.0}};
  r.time_series = TimeSeries{f.time_us, ttc};
  return {r};
}

// ---- the table ----

using Compute = std::function<std::vector<MetricResult>(const Fixture&, const MapFacts&)>;

struct Entry {
  MetricInfo info;
  Compute compute;
};

Compute plain(std::function<std::vector<MetricResult>(const Fixture&)> fn) {
  return [fn](const Fixture& f, const MapFacts&) { return fn(f); };
}

Compute series(std::function<std::vector<double>(const Fixture&)> signal, std::optional<double> lo, std::optional<double> hi) {
  return [=](const Fixture& f, const MapFacts&) { return std::vector<MetricResult>{bounded_series(f, signal(f), lo, hi)}; };
}

Compute open_loop(std::vector<std::vector<double>> OpenLoop::*errors, double threshold) {
  return [=](const Fixture& f, const MapFacts&) {
    const OpenLoop o = open_loop_errors(f);
    return open_loop_result(o.*errors, o.time_us, threshold);
  };
}

const std::optional<double> kNone = std::nullopt;

const std::vector<Entry>& entries() {
  static const std::vector<Entry> table = {
      {{"drivable_area_compliance", "DrivableAreaComplianceStatistics", "max_violation_threshold 0.3 (lane change 0.3)",
        "the drivable-area layer and the lanes holding the ego's corners"}, nullptr},
      {{"driving_direction_compliance", "DrivingDirectionComplianceStatistics", "2 m / 6 m (15 m in one case), 1 s",
        "the baselines of the lanes the ego drives in"}, nullptr},
      {{"ego_acceleration", "EgoAccelerationStatistics", "no bound", ""},
       series([](const Fixture& f) { return acceleration(f, 'm'); }, kNone, kNone)},
      {{"ego_expert_l2_error", "EgoExpertL2ErrorStatistics", "discount_factor 1", ""},
       plain([](const Fixture& f) { return expert_l2(f, 0.0); })},
      {{"ego_expert_l2_error_with_yaw", "EgoExpertL2ErrorWithYawStatistics", "discount_factor 1, heading_diff_weight 2.5", ""},
       plain([](const Fixture& f) { return expert_l2(f, 2.5); })},
      {{"ego_is_comfortable", "EgoIsComfortableStatistics", "the CLS bounds (jerk 8.37, lat. acc. 4.89, lon. acc. -4.05/2.40, "
        "lon. jerk 4.13, yaw acc. 1.93, yaw rate 0.95)", "",
        "the devkit test never computes the six bound metrics it combines, so each keeps its initial status False: "
        "its expected false does not come from the scene"}, plain(ego_is_comfortable)},
      {{"ego_is_making_progress", "EgoIsMakingProgressStatistics", "min_progress_threshold 0.2",
        "the expert route's lane baselines (through ego_progress_along_expert_route)"}, nullptr},
      {{"ego_jerk", "EgoJerkStatistics", "max_abs_mag_jerk 7.0", ""},
       series([](const Fixture& f) { return jerk(f, 'm'); }, -7.0, 7.0)},
      {{"ego_lane_change", "EgoLaneChangeStatistics", "max_fail_rate 0.3", "the lanes holding the ego's corners"}, nullptr},
      {{"ego_lat_acceleration", "EgoLatAccelerationStatistics", "max_abs_lat_accel 10.0", ""},
       series([](const Fixture& f) { return acceleration(f, 'y'); }, -10.0, 10.0)},
      {{"ego_lat_jerk", "EgoLatJerkStatistics", "no bound", ""}, series([](const Fixture& f) { return jerk(f, 'y'); }, kNone, kNone)},
      {{"ego_lon_acceleration", "EgoLonAccelerationStatistics", "min_lon_accel 0.0, max_lon_accel 10.0", ""},
       series([](const Fixture& f) { return acceleration(f, 'x'); }, 0.0, 10.0)},
      {{"ego_lon_jerk", "EgoLonJerkStatistics", "max_abs_lon_jerk 8.0", ""},
       series([](const Fixture& f) { return jerk(f, 'x'); }, -8.0, 8.0)},
      {{"ego_mean_speed", "EgoMeanSpeedStatistics", "none", ""}, plain(ego_mean_speed)},
      {{"ego_progress_along_expert_route", "EgoProgressAlongExpertRouteStatistics", "score_progress_threshold 2",
        "the route roadblocks' lane baselines"}, nullptr},
      {{"ego_yaw_acceleration", "EgoYawAccelerationStatistics", "max_abs_yaw_accel 3.0", ""},
       series([](const Fixture& f) { return yaw_derivative(f, 2, 3); }, -3.0, 3.0)},
      {{"ego_yaw_rate", "EgoYawRateStatistics", "max_abs_yaw_rate 5.0", ""},
       series([](const Fixture& f) { return yaw_derivative(f, 1, 2); }, -5.0, 5.0)},
      {{"no_ego_at_fault_collision", "EgoAtFaultCollisionStatistics", "lane change 0.3 (its facts: every combination)", ""},
       at_fault_collisions},
      {{"planner_expert_average_heading_error_within_bound", "PlannerExpertAverageHeadingErrorStatistics",
        "horizons 3, 5, 8 s at 1 Hz, max_average_heading_error_threshold 0.8", ""}, open_loop(&OpenLoop::ahe, 0.8)},
      {{"planner_expert_average_l2_error_within_bound", "PlannerExpertAverageL2ErrorStatistics",
        "horizons 3, 5, 8 s at 1 Hz, max_average_l2_error_threshold 8", ""}, open_loop(&OpenLoop::ade, 8.0)},
      {{"planner_expert_final_heading_error_within_bound", "PlannerExpertFinalHeadingErrorStatistics",
        "horizons 3, 5, 8 s at 1 Hz, max_final_heading_error_threshold 0.8", ""}, open_loop(&OpenLoop::fhe, 0.8)},
      {{"planner_expert_final_l2_error_within_bound", "PlannerExpertFinalL2ErrorStatistics",
        "horizons 3, 5, 8 s at 1 Hz, max_final_l2_error_threshold 8", ""}, open_loop(&OpenLoop::fde, 8.0)},
      {{"planner_miss_rate_within_bound", "PlannerMissRateStatistics",
        "horizons 3, 5, 8 s at 1 Hz, max_displacement_threshold 6, 8, 16, max_miss_rate_threshold 0.3", ""}, plain(miss_rate)},
      {{"speed_limit_compliance", "SpeedLimitComplianceStatistics", "max_violation_threshold 1, max_overspeed 2.23",
        "the speed limits of the lanes the ego drives in"}, nullptr},
      {{"time_to_collision_within_bound", "TimeToCollisionStatistics",
        "the fixture's metric_parameters (0.1 s steps, 5 s horizon, least_min_ttc 0.95)", ""}, time_to_collision_metric},
  };
  return table;
}

const Entry& entry(const std::string& folder, const std::string& path) {
  for (const Entry& e : entries())
    if (e.info.folder == folder) return e;
  std::string known;
  for (const Entry& e : entries()) known += (known.empty() ? "" : ", ") + e.info.folder;
  fail(path, ": unknown devkit metric '", folder, "' (the fixture's folder name, or --metric: one of ", known, ")");
}

bool same(const std::vector<MetricResult>& a, const std::vector<MetricResult>& b) {
  auto eq = [](double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); };
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].statistics.size() != b[i].statistics.size() || bool(a[i].time_series) != bool(b[i].time_series)) return false;
    for (size_t k = 0; k < a[i].statistics.size(); ++k)
      if (a[i].statistics[k].type != b[i].statistics[k].type || !eq(a[i].statistics[k].value, b[i].statistics[k].value)) return false;
    if (a[i].time_series && !std::equal(a[i].time_series->values.begin(), a[i].time_series->values.end(),
                                        b[i].time_series->values.begin(), b[i].time_series->values.end(), eq))
      return false;
  }
  return true;
}

}  // namespace

const std::vector<MetricInfo>& metric_table() {
  static const std::vector<MetricInfo> table = [] {
    std::vector<MetricInfo> t;
    for (const Entry& e : entries()) t.push_back(e.info);
    return t;
  }();
  return table;
}

const MetricInfo& metric_info(const std::string& folder, const std::string& path) { return entry(folder, path).info; }

std::vector<MetricResult> compute(const Fixture& f, const MapFacts& facts) {
  const Entry& e = entry(f.metric, f.path);
  TDDM_CHECK(e.info.needs_map.empty(), f.path, ": metric '", f.metric, "' reads nuPlan's map (", e.info.needs_map,
             "), which is not available here; the fixture is not reproduced");
  return e.compute(f, facts);
}

std::vector<MetricResult> compute(const Fixture& f) {
  const std::vector<MetricResult> base = compute(f, MapFacts{});
  for (const MapFacts facts : {MapFacts{true, false}, MapFacts{false, true}, MapFacts{true, true}})
    TDDM_CHECK(same(base, compute(f, facts)), f.path, ": the result of '", f.metric, "' depends on nuPlan's map (it changes when the ego is ",
               facts.ego_in_multiple_lanes ? "between lanes" : "in one lane", facts.ego_in_intersection ? " in an intersection" : "",
               "); the map is not available here, so the fixture is not reproduced");
  return base;
}

// ---- numeric helpers ----

double p90_closest_observation(std::vector<double> v) {
  TDDM_CHECK(!v.empty(), "p90_closest_observation: no values");
  std::sort(v.begin(), v.end());
  // numpy 1.23 (the devkit's pin): virtual index n q - 1.5; at a whole index, the lower neighbour when
  // it is even (newer numpy: odd), else the upper one.
  const double index = double(v.size()) * 0.9 - 1 - 0.5;
  const double below = std::floor(index);
  const bool take_below = index == below && std::fmod(below, 2.0) == 0;
  const std::ptrdiff_t i = std::ptrdiff_t(take_below ? below : below + 1);
  return v[size_t(std::clamp<std::ptrdiff_t>(i, 0, std::ptrdiff_t(v.size()) - 1))];
}

namespace {

// The deriv-th derivative at fractional position `at` of the least-squares polynomial through w samples.
double fit_at(const double* x, int w, int order, int deriv, double at, double delta) {
  Eigen::MatrixXd V(w, order + 1);
  Eigen::VectorXd y(w);
  for (int j = 0; j < w; ++j) {
    double power = 1;
    for (int m = 0; m <= order; ++m) V(j, m) = power, power *= double(j) - at;
    y(j) = x[j];
  }
  const Eigen::VectorXd c = V.colPivHouseholderQr().solve(y);
  double factorial = 1;
  for (int m = 2; m <= deriv; ++m) factorial *= m;
  return deriv <= order ? factorial * c(deriv) / std::pow(delta, deriv) : 0.0;
}

}  // namespace

std::vector<double> scipy_savgol(const std::vector<double>& x, int window, int order, int deriv, double delta) {
  const int n = int(x.size());
  TDDM_CHECK(window >= 1 && window <= n && order < window, "savgol_filter: window ", window, " and order ", order,
             " do not fit ", n, " samples (scipy needs order < window <= samples)");
  std::vector<double> out = savgol(x, window, order, deriv, delta);
  if (window % 2 == 1 || window == n) return out;
  // scipy's even window: samples i - w/2 + 1 ... i + w/2, evaluated at their middle, i + 0.5; only the
  // first and last w/2 samples come from the end windows (at the samples themselves, as ours).
  const int half = window / 2;
  for (int i = half; i < n - half; ++i) out[size_t(i)] = fit_at(x.data() + i - half + 1, window, order, deriv, half - 0.5, delta);
  return out;
}

}  // namespace tddm::sim::nuplan
