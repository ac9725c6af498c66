// Sensitivity probes: how a plan answers a controlled change of its scene. The lateral-shift probe
// moves every scene element (lanes, route lanes, agents, statics) `shift` metres to the ego's left
// (or turns it about the ego) and measures how far the plan follows. A planner that reads lateral geometry plans its way back
// onto the shifted lane (the plan's offset at 8 s near `shift`); one that is blind to it does not move.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "data/scene.h"
#include "infer/planner.h"

namespace tddm::infer {

struct ShiftResponse {
  int count = 0;
  double dy[3] = {0, 0, 0};        // mean lateral displacement of the plan at 2, 4 and 8 s (metres)
  double expected[3] = {0, 0, 0};  // what a plan that moved with the scene would show there
};

struct ShiftProbe {
  double shift = 0;
  double rotate = 0;  // radians, counter-clockwise about the ego
  std::map<std::string, ShiftResponse> by_type;  // "all" for every sample
  std::string markdown() const;
};

// Plans each sample as it is and with everything shifted `shift` metres left and rotated `rotate`
// radians counter-clockwise about the ego; samples are taken in order.
ShiftProbe lateral_shift_probe(TddmPlanner& planner, const std::vector<data::SceneSample>& samples, double shift,
                               double rotate = 0.0);

}  // namespace tddm::infer
