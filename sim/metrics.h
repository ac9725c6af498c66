// nuPlan's closed-loop score (CLS) as nuplan-devkit computes it: four multiplier metrics, four
// weighted ones, scenario score = product(multipliers) x weighted mean. docs/simulation.md lists the
// rules as implemented and every simplification.
#pragma once
#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

#include "sim/map_query.h"
#include "sim/sim_log.h"

namespace tddm::sim {

struct MetricParams {
  // collisions
  double stopped_speed = 0.05;           // m/s: ego / other "stopped"
  double behind_angle_deg = 150.0;       // other behind ego beyond this bearing
  int max_vehicle_collisions = 0, max_vru_collisions = 0, max_object_collisions = 1;
  // drivable area and direction
  double max_outside_drivable = 0.3;     // m, a corner this far outside fails
  double direction_window_s = 1.0;
  double direction_ok = 2.0, direction_violation = 6.0;  // m of progress against the lane
  // progress
  double min_progress_ratio = 0.2;
  double progress_distance_threshold = 2.0;  // m
  // time to collision
  double ttc_threshold = 0.95;           // s
  double ttc_horizon = 3.0, ttc_step = 0.1;  // projections at 0.1 ... 2.9 s
  double ttc_stopped_speed = 5e-3;       // m/s: no TTC while ego is this slow
  double ahead_angle_deg = 30.0;         // "ahead" of ego: within this bearing
  // speed limit
  double max_overspeed = 2.23;           // m/s, normaliser of the overspeed integral
  // comfort (bounds on Savitzky-Golay smoothed signals)
  double min_lon_accel = -4.05, max_lon_accel = 2.40, max_lat_accel = 4.89;
  double max_jerk = 8.37, max_lon_jerk = 4.13, max_yaw_rate = 0.95, max_yaw_accel = 1.93;
  // weights of the weighted metrics
  double w_progress = 5, w_ttc = 5, w_speed_limit = 4, w_comfort = 2;
};

enum class CollisionKind { StoppedEgo, StoppedTrack, ActiveFront, ActiveRear, ActiveLateral };
const char* collision_kind_name(CollisionKind k);

enum class AgentClass { Vehicle, Vru, Object };
AgentClass agent_class(data::AgentType t);

struct CollisionEvent {
  int step = 0;
  int64_t track_id = -1;
  data::AgentType type = data::AgentType::Vehicle;
  CollisionKind kind = CollisionKind::ActiveFront;
  bool at_fault = false;
};

// The names of the eight metrics, multipliers first, in table order.
inline constexpr std::array<const char*, 8> kMetricNames = {
    "no_ego_at_fault_collisions", "drivable_area_compliance", "driving_direction_compliance",
    "ego_is_making_progress",     "ego_progress_along_expert_route", "time_to_collision_within_bound",
    "speed_limit_compliance",     "ego_is_comfortable"};

struct ScenarioMetrics {
  std::array<double, 8> value{1, 1, 1, 1, 1, 1, 1, 1};  // in kMetricNames order, each in [0, 1]
  double score = 1;

  // Diagnostics (what the values were computed from).
  std::vector<CollisionEvent> collisions;  // first contact per track
  int at_fault_collisions = 0;
  double max_outside_drivable = 0;   // m
  int max_outside_step = -1;
  double worst_reverse_progress = 0; // m against the lane in the worst window
  double ego_progress = 0, expert_progress = 0, progress_ratio = 1;
  double min_ttc = 1e9;              // s, over steps and relevant agents (1e9: none within horizon)
  int min_ttc_step = -1;
  double overspeed_integral = 0;     // m (sum of overspeed x dt)
  std::string comfort_violation;     // first quantity out of bounds, empty if comfortable

  double& operator[](size_t i) { return value[i]; }
  double operator[](size_t i) const { return value[i]; }
};

// All metrics of one run.
ScenarioMetrics evaluate_metrics(const SimLog& log, const MetricParams& p = {});

// Non-reactive scores of a given ego drive over the scenario's simulated window (one state per frame
// of [sim_start_frame, sim_start_frame + simulated_steps]), and of the scenario's own expert log: the
// world generator's check that an expert drive passes the rules it will be measured by.
ScenarioMetrics score_ego_states(const data::Scenario& s, const std::vector<data::EgoState>& ego,
                                 const MetricParams& p = {});
ScenarioMetrics score_log(const data::Scenario& s, const MetricParams& p = {});

// The scenario score of eight metric values: product of the first four x weighted mean of the rest.
double combine_metrics(const std::array<double, 8>& value, const MetricParams& p = {});

nlohmann::json metrics_to_json(const ScenarioMetrics& m);
// The inverse of metrics_to_json (bit-exact: JSON numbers round-trip doubles).
ScenarioMetrics metrics_from_json(const nlohmann::json& j);

// ---- the individual metrics (exposed for tests and PDM-Closed) ----

struct EgoMapInfo {
  double outside_drivable = 0;  // m, worst corner
  bool in_single_lane = false;  // fully inside one lane or lanes connected to it
  bool in_intersection = false; // the box centre lies in a lane connector
  double speed_limit = 0;       // of the matched lane, 0 = unknown
};
// speed_limit = false skips the lane match that only the speed-limit metric needs.
EgoMapInfo ego_map_info(const data::Map& map, const data::EgoState& ego, const data::VehicleGeometry& g,
                        bool speed_limit = true);
EgoMapInfo ego_map_info(const MapQuery& query, const data::EgoState& ego, const data::VehicleGeometry& g,
                        bool speed_limit = true);

// The classification of one contact and whether the ego is at fault for it (appendix B's order).
CollisionKind classify_collision(const data::EgoState& ego, const data::Box& ego_box, const data::AgentState& other,
                                 const MetricParams& p);
bool collision_at_fault(CollisionKind kind, const EgoMapInfo& info);

// Collisions of the whole run; at_fault_count per AgentClass through the return value's events.
std::vector<CollisionEvent> find_collisions(const SimLog& log, const std::vector<EgoMapInfo>& info,
                                            const MetricParams& p);
double collision_score(const std::vector<CollisionEvent>& events, const MetricParams& p);
// Minimum time to collision at one step against the relevant agents (1e9 if none).
double time_to_collision(const data::EgoState& ego, const data::VehicleGeometry& g, const EgoMapInfo& info,
                         const std::vector<AgentFrame>& agents, const std::vector<int64_t>& in_collision,
                         const MetricParams& p);
// Progress along the driving direction of the lanes between consecutive states (one per step,
// first 0), and the worst sum over a window.
std::vector<double> direction_progress(const data::Map& map, const std::vector<data::EgoState>& ego,
                                       const data::VehicleGeometry& g);
std::vector<double> direction_progress(const MapQuery& query, const std::vector<data::EgoState>& ego,
                                       const data::VehicleGeometry& g);
double worst_reverse_progress(const std::vector<double>& progress, int window);
double direction_score(double worst_reverse, const MetricParams& p);
// Progress of a state sequence along the expert's route (its driven path, extended at both ends).
class ExpertRoute {
 public:
  explicit ExpertRoute(const data::Scenario& s);
  // Arc length of the projection of p, searched near s_hint (negative: before the route's start).
  double project(data::Vec2 p, double s_hint) const;
  double progress(const std::vector<data::EgoState>& states) const;
  double expert_progress() const { return expert_progress_; }

 private:
  data::Polyline path_;
  std::vector<double> arc_;
  double origin_ = 0;  // arc length of the expert's position at the first simulated frame
  double expert_progress_ = 0;
};
double progress_ratio(double ego_progress, double expert_progress, const MetricParams& p);
// The comfort check of a state sequence sampled at dt; returns the first violated quantity or "".
// Only the filtered values at samples first, first + 1, ... are checked (the earlier samples still
// feed the filters): PDM-Closed passes the ego's past states before a proposal this way.
std::string comfort_violation(const std::vector<data::EgoState>& ego, double dt, const MetricParams& p,
                              size_t first = 0);
double speed_limit_score(const std::vector<data::EgoState>& ego, const std::vector<EgoMapInfo>& info, double dt,
                         const MetricParams& p, double* overspeed_integral = nullptr);

}  // namespace tddm::sim
