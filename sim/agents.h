// The other road users during a simulation. Non-reactive: every track replays its log. Reactive
// (docs/simulation.md): vehicles present at the start drive along their lanes with IDM (target speed =
// lane limit, min gap 1 m, headway 1.5 s, a_max 1, b 2, exponent 4), following the nearest vehicle
// or the ego ahead and stopping at red lights; pedestrians, bicycles, static objects and vehicles
// off the lane graph replay their log.
#pragma once
#include <memory>
#include <vector>

#include "data/snapshot.h"
#include "sim/idm.h"
#include "sim/route.h"
#include "sim/sim_log.h"

namespace tddm::sim {

struct ReactiveParams {
  IdmParams idm{/*target_speed=*/10.0, /*min_gap=*/1.0, /*headway=*/1.5, /*accel_max=*/1.0,
                /*decel_comfort=*/2.0, /*exponent=*/4.0};
  double unknown_limit_speed = 10.0;  // m/s, target on lanes with no known limit
  double offset_time_constant = 1.0;  // s, initial lateral offsets from the centreline fade out
  double match_distance = 3.0;        // m, how far off a lane a vehicle may be and still follow it
};

class AgentWorld {
 public:
  virtual ~AgentWorld() = default;
  // Agents present at the current frame.
  virtual std::vector<AgentFrame> current() const = 0;
  // Their kHistoryFrames-long histories ending at the current frame (invalid where unobserved).
  virtual std::vector<data::AgentHistory> histories() const = 0;
  // Moves from the current frame to the next; `ego` is the ego's state at the current frame.
  virtual void advance(const data::EgoState& ego) = 0;
  virtual int64_t frame() const = 0;
};

// Log replay of every track, starting at `start_frame`.
std::unique_ptr<AgentWorld> make_log_agents(const data::Scenario& s, int64_t start_frame);
// IDM agents as above, starting at `start_frame`.
std::unique_ptr<AgentWorld> make_reactive_agents(const data::Scenario& s, int64_t start_frame,
                                                 const ReactiveParams& params = {});

}  // namespace tddm::sim
