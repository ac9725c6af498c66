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

// `plan`'s path driven with another speed profile: `s[k]` metres along it (from the ego, s[0] = 0)
// at time `t[k]` (t[0] = 0); the poses of t[1..] come back. PDM-Closed gives a model plan the IDM
// timing of its centre-line proposals this way (tddm-hybrid's `idm_speed_factors`): the model's
// geometry, a speed that keeps behind the forecast leaders and stops at red lights.
Trajectory retime_along(const Trajectory& plan, const data::Pose& ego_now, const std::vector<double>& t,
                        const std::vector<double>& s);

// Arc length of `plan`'s path from the ego to its last pose (m).
double path_length(const Trajectory& plan, const data::Pose& ego_now);

}  // namespace tddm::sim
