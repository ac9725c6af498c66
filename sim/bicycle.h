// The ego's motion model (docs/simulation.md): a kinematic bicycle about the rear axle with first-order
// lags on acceleration (0.2 s) and steering angle (0.05 s) and a steering limit of pi/3. The world's
// expert driver may reuse it so that expert logs obey the same dynamics as simulated egos.
#pragma once
#include "data/scenario.h"

namespace tddm::sim {

struct BicycleParams {
  double wheelbase = 3.089;          // m, Chrysler Pacifica
  double max_steering = M_PI / 3.0;  // rad
  double accel_time_constant = 0.2;  // s
  double steering_time_constant = 0.05;
  bool allow_reverse = false;        // false: speed is clamped at 0 (no planner here drives backwards)
};

// Commands from the tracker: desired longitudinal acceleration and steering rate.
struct BicycleCommand {
  double accel = 0;          // m/s^2
  double steering_rate = 0;  // rad/s
};

// One step of dt seconds. The commands pass through the lags first; position and heading integrate
// with the current speed and steering (forward Euler), speed with the lagged acceleration. The
// returned state carries the lagged acceleration in ax, the lateral acceleration v * yaw_rate in ay,
// the new steering angle and the yaw rate implied by them.
data::EgoState propagate_bicycle(const data::EgoState& state, const BicycleCommand& cmd, double dt,
                                 const BicycleParams& params = {});

// The yaw rate of a state's speed and steering angle.
double bicycle_yaw_rate(double speed, double steering, const BicycleParams& params = {});

}  // namespace tddm::sim
