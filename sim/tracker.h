// The LQR trajectory tracker of nuPlan's closed-loop simulation (docs/simulation.md), decoupled into a
// longitudinal and a lateral sub-problem, each solved as a one-step LQR over a 1 s look-ahead:
//   longitudinal: v_N = v_0 + (N dt) a, cost q (v_N - v_ref)^2 + r a^2  =>  a = (10/11)(v_ref - v_0)
//   lateral:      state [lateral error, heading error, steering], input steering rate held over the
//                 N = 10 steps of the linearised, time-varying kinematics; Q = diag(1, 10, 0), R = 1.
// Velocity and curvature references come from a regularised least-squares fit of the planned poses.
#pragma once
#include "data/scenario.h"
#include "sim/bicycle.h"
#include "sim/planner.h"

namespace tddm::sim {

struct TrackerParams {
  double dt = 0.1;              // discretisation of the LQR problems
  int horizon = 10;             // look-ahead steps (1 s)
  double q_longitudinal = 10.0, r_longitudinal = 1.0;
  double q_lateral_error = 1.0, q_heading_error = 10.0, q_steering = 0.0, r_lateral = 1.0;
  double jerk_penalty = 1e-4;            // regularisation of the velocity fit
  double curvature_rate_penalty = 1e-2;  // regularisation of the curvature fit
  double stopping_gain = 0.5;            // P controller used near standstill
  double stopping_velocity = 0.2;        // m/s
  double wheelbase = 3.089;
};

// A plan as the tracker reads it. When the planner gives no pose at t = 0, the reference at t = 0 is
// the ego's foot point on the line through the first planned pose along its heading (nuPlan prepends
// the ego state itself, which hides lateral offsets of the plan from the tracker: see
// docs/simulation.md). Interpolates poses linearly (headings along the shorter arc); holds the last
// pose past the end.
class ReferenceTrajectory {
 public:
  ReferenceTrajectory() = default;
  ReferenceTrajectory(const Trajectory& plan, const data::Pose& ego_now);
  data::Pose at(double t) const;
  double end_time() const { return t_.empty() ? 0.0 : t_.back(); }
  bool empty() const { return t_.empty(); }

 private:
  std::vector<double> t_;
  std::vector<data::Pose> poses_;
  double step_ = 0;  // > 0 when the times are evenly spaced
};

// Checks a planner's output: finite, times strictly increasing and positive (or 0 first), at least
// one pose. Throws naming the planner.
void check_trajectory(const Trajectory& plan, const std::string& planner_name);

class LqrTracker {
 public:
  explicit LqrTracker(TrackerParams params = {});
  // The command that tracks `ref` from `ego` at time `now` (seconds on the reference's clock).
  BicycleCommand command(const data::EgoState& ego, const ReferenceTrajectory& ref, double now = 0.0) const;
  const TrackerParams& params() const { return p_; }

 private:
  TrackerParams p_;
};

// Tracker + bicycle for one step: the ego state dt later.
data::EgoState track_step(const data::EgoState& ego, const ReferenceTrajectory& ref, double now,
                          const LqrTracker& tracker, const BicycleParams& bicycle = {}, double dt = 0.1);

}  // namespace tddm::sim
