// PDM-Closed (Dauner et al., 2023; docs/simulation.md), the strongest rule-based planner of the paper's
// Table 1. Every step: the route's centreline (successor lanes, no lane change) and its +-1 m offsets
// x 5 IDM target speeds (0.2 ... 1.0 x the speed limit; acceleration clipped to [-b, a_max]) = 15
// proposals; agents forecast at constant
// velocity; each proposal's first 4 s simulated through the LQR tracker and bicycle and scored with
// the CLS rules (at-fault collision, drivable area, driving direction as multipliers; progress 5,
// TTC 5, comfort 2); the best proposal's 8 s IDM trajectory is returned, or an emergency brake when
// it collides within 2 s at low speed. docs/simulation.md lists what differs from the original.
#pragma once
#include <nlohmann/json.hpp>

#include <memory>
#include <vector>

#include "sim/bicycle.h"
#include "sim/idm.h"
#include "sim/map_query.h"
#include "sim/metrics.h"
#include "sim/planner.h"
#include "sim/route.h"
#include "sim/tracker.h"

namespace tddm::sim {

struct PdmParams {
  std::vector<double> lateral_offsets{0.0, -1.0, 1.0};  // m, left positive
  std::vector<double> speed_factors{0.2, 0.4, 0.6, 0.8, 1.0};
  IdmParams idm{/*target_speed=*/0.0, /*min_gap=*/1.0, /*headway=*/1.5, /*accel_max=*/1.5,
                /*decel_comfort=*/3.0, /*exponent=*/10.0};
  double proposal_horizon = 4.0;       // s simulated and scored
  double plan_horizon = 8.0;           // s returned
  double unknown_limit_speed = 15.0;   // m/s where the lane has no known limit
  double map_radius = 200.0;           // m around the ego's centre: agents farther away are not forecast
  double lookahead = 100.0;            // m searched for leaders and red lights
  double brake_time = 2.0;             // s: an at-fault collision this soon ...
  double brake_max_speed = 5.0;        // m/s: ... at this speed or below brakes
  double brake_decel = 4.05;           // m/s^2
  // Comfort of a proposal is judged on the ego's last comfort_history past states followed by the
  // proposal (only from the current state on), so a proposal whose acceleration breaks with the
  // ego's current motion fails it; 0 scores the proposal alone.
  int comfort_history = 10;
  // The comfort term's weight beside progress 5 and TTC 5 (PDM-Closed: 2). One uncomfortable choice
  // fails a whole run's comfort metric, while one call's progress gain is small, so a proposer whose
  // plans differ in acceleration (tddm-hybrid) may want it heavier.
  double comfort_weight = 2.0;
  // Consistency with the last call's choice: the mean distance between a proposal's simulated
  // positions and those the chosen proposal of the previous call predicted for the same times, over
  // consistency_horizon seconds, scored 1 - d / consistency_distance (at least 0) as a weighted term of
  // weight consistency_weight beside progress 5, TTC 5 and comfort (0 = off, PDM-Closed's own rule).
  // It keeps a planner from switching between plans of different speed every call (the jerk the
  // comfort metric sees over a whole run, which no single proposal shows).
  double consistency_weight = 0;
  double consistency_horizon = 2.0;   // s
  double consistency_distance = 2.0;  // m
  static nlohmann::json defaults();
  static PdmParams from_json(const nlohmann::json& config);
};

// A proposal made by another planner (tddm-hybrid's model plans): a world-frame plan and the
// proposer's own score of it (a probability; 0 when it has none).
struct ExternalProposal {
  Trajectory plan;
  double prior = 0;
};

// Which proposals plan_with() ranks, and how the proposer's score enters the ranking.
struct ProposalMix {
  bool centreline = true;   // PDM's own centre-line proposals beside the external ones
  // 0: the prior only breaks ties; w > 0: the prior, divided by the largest prior of the call, is a
  // weighted term beside progress (5), TTC (5) and comfort (2), inside the multipliers.
  double prior_weight = 0;
  // Re-timed copies of every external proposal: its path driven with the IDM speed profile of the
  // centre-line proposals (behind the forecast leaders, stopping at red lights), one per factor, aimed
  // at factor x the target below; empty: none. The external plan itself stays in the pool.
  std::vector<double> idm_speed_factors;
  // true: the target is the external plan's own mean speed (its path length over its horizon);
  // false: the lane's speed limit, as for the centre-line proposals.
  bool idm_target_from_plan = true;
  // false: the external proposals enter the pool only through their IDM-timed copies (their paths,
  // PDM's timing); needs idm_speed_factors.
  bool external_timing = true;
};

// One proposal: its plan (t = 0 first for the centre-line ones), its simulated states and its score.
// One proposal's metrics over the forecast: nuPlan's multipliers (collision, drivable area, driving
// direction) and weighted terms (progress normalised by the call's best, TTC, comfort), each in [0, 1].
struct ProposalMetrics {
  double collision = 0, drivable = 0, direction = 0;
  double progress = 0, ttc = 0, comfort = 0;
  double multiplier() const { return collision * drivable * direction; }
};

struct PdmProposal {
  int source = -1;        // -1: a centre-line proposal; else the index of the external proposal
  int path = 0;           // index into lateral_offsets (centre-line proposals)
  int speed = 0;          // index into speed_factors (centre-line proposals)
  int timing = -1;        // external proposals: -1 their own timing, else the index into idm_speed_factors
  double prior = 0;       // the proposer's score (external proposals)
  Trajectory plan;
  std::vector<data::EgoState> simulated;
  ProposalMetrics metric;
  double consistency = 0;          // [0, 1]: agreement with the previous call's choice (1 with none)
  double raw_progress = 0;         // m along the centreline
  double score = 0;
  double time_to_collision = 1e9;  // s to the first at-fault collision
  int same_as = -1;                // an earlier proposal with a bit-identical plan: simulated and scored once
};

// Agents along one proposal path over the forecast: per step, those overlapping the ego's corridor.
struct OnPath {
  double s_center = 0, s_rear = 0, speed = 0;  // arc lengths of the box centre and rear, speed along
};
struct PathOccupancy {
  double s0 = 0;  // the ego's rear axle along the path now
  std::vector<std::vector<OnPath>> steps;
};

class PdmClosedPlanner : public Planner {
 public:
  explicit PdmClosedPlanner(PdmParams params = {});
  std::string name() const override { return "pdm-closed"; }
  void reset(const data::Scenario&) override {
    route_.reset();
    collided_.clear();
    paths_.clear();
    map_query_.reset();
    block_queries_.clear();
    previous_.clear();
  }
  Trajectory plan(const data::WorldSnapshot& snap) override { return plan_with(snap, {}, {}); }
  // The selection of every PDM-style planner: the centre-line proposals (if mix.centreline) and the
  // external ones, simulated through the tracker, scored and ranked (score, then prior, then the lower
  // index); the best one's plan, or an emergency brake. Off the lane graph: the external proposal with
  // the highest prior (progress cannot be measured), or a stop when there is none.
  Trajectory plan_with(const data::WorldSnapshot& snap, const std::vector<ExternalProposal>& external, const ProposalMix& mix);
  // The proposals of the last call (empty after a stop or off the lane graph) and the index of the one
  // returned: into proposals(), or into `external` when proposals() is empty; -1 after a stop or an
  // emergency brake.
  const std::vector<PdmProposal>& proposals() const { return proposals_; }
  int chosen() const { return chosen_; }
  bool braked() const { return braked_; }

 private:
  bool update_paths(const data::WorldSnapshot& snap);  // false: the ego is on no lane
  std::vector<std::vector<AgentFrame>> forecast(const data::WorldSnapshot& snap, int steps) const;
  PathOccupancy occupancy(const data::WorldSnapshot& snap, int path,
                          const std::vector<std::vector<AgentFrame>>& agents) const;
  // Arc lengths along paths_[path] every 0.1 s from now (occ.s0 first) of IDM aimed at target_speed.
  std::vector<double> idm_profile(const data::WorldSnapshot& snap, int path, double target_speed, const PathOccupancy& occ) const;
  Trajectory idm_rollout(const data::WorldSnapshot& snap, int path, double target_speed, const PathOccupancy& occ) const;
  double lane_speed_limit(const data::WorldSnapshot& snap) const;
  void add_idm_timed(const data::WorldSnapshot& snap, const std::vector<ExternalProposal>& external, const ProposalMix& mix,
                     const std::vector<std::vector<AgentFrame>>& agents);
  void simulate(const data::WorldSnapshot& snap, PdmProposal& proposal) const;
  void note_collided_now(const data::WorldSnapshot& snap, const std::vector<AgentFrame>& agents_now);
  void score_alone(const data::WorldSnapshot& snap, const std::vector<std::vector<AgentFrame>>& agents,
                   const LatticeMapQuery& query, PdmProposal& proposal) const;
  void simulate_and_score(const data::WorldSnapshot& snap, const std::vector<std::vector<AgentFrame>>& agents);
  void rank(double prior_weight);
  size_t best_proposal() const;
  double consistency(const std::vector<data::EgoState>& simulated) const;
  Trajectory brake_plan(const data::EgoState& ego) const;

  PdmParams p_;
  MetricParams metric_params_, ttc_params_;
  LqrTracker tracker_;
  std::unique_ptr<LatticeMapQuery> map_query_;  // lane membership and drivable area, memoised per scenario
  std::vector<std::unique_ptr<LatticeMapQuery>> block_queries_;  // the same for parallel blocks 1, 2, ...
  std::vector<LanePath> paths_;                 // the centreline, then one per lateral offset
  std::vector<LanePath> coarse_paths_;          // the same with points every 5 m
  RouteFollower route_;
  std::vector<int64_t> collided_;  // tracks the ego has touched in this scenario: ignored from then on
  std::vector<PdmProposal> proposals_;
  std::vector<data::EgoState> previous_;  // the last call's chosen roll-out, from its second state on
  int chosen_ = -1;
  bool braked_ = false;
};

}  // namespace tddm::sim
