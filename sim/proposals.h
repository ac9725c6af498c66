// Widening a proposal the way PDM widens its centreline: the same path shifted sideways, the same
// path driven at a scaled speed. Used by tddm-hybrid to give the scorer more than the model's M plans.
#pragma once
#include "data/geometry.h"
#include "sim/planner.h"

namespace tddm::sim {

// `plan` (world frame, t > 0, evenly or unevenly timed) driven from `ego_now`: every pose moved
// `lateral` metres to the left of its heading, and the arc length reached at each time multiplied by
// `speed_factor` (> 0; past the plan's end the path goes on straight along its last heading).
// lateral 0 and speed_factor 1 return the plan unchanged.
Trajectory widen_proposal(const Trajectory& plan, const data::Pose& ego_now, double lateral, double speed_factor);

// `plan` re-timed along its own path: its speed profile, starting from the ego's `speed`, with each
// step's change clipped to accel_max (up) and decel_max (down) m/s^2. A model plan that would ask the
// tracker for an impossible start (a fast anchor 20 m ahead after 0.1 s) becomes one it can follow,
// and its progress is what the ego could make. A plan within the limits comes back unchanged.
Trajectory limit_acceleration(const Trajectory& plan, const data::Pose& ego_now, double speed, double accel_max,
                              double decel_max);

}  // namespace tddm::sim
