// The planner interface of the simulator: a world snapshot in, a trajectory out. The baselines, the
// PDM-Closed planner and the learnt TDDM planner all implement it; the simulator knows nothing else.
#pragma once
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "data/scenario.h"
#include "data/snapshot.h"

namespace tddm::sim {

// World-frame rear-axle poses at times t (seconds after now), t = 0.1 ... 8.0 for an 8 s plan.
struct Trajectory {
  std::vector<double> t;
  std::vector<data::Pose> poses;
};

class Planner {
 public:
  virtual ~Planner() = default;
  virtual std::string name() const = 0;
  // Called once before a scenario's simulation starts (log replay reads the expert log here).
  virtual void reset(const data::Scenario& scenario) {}
  virtual Trajectory plan(const data::WorldSnapshot& snapshot) = 0;
  // Counts the planner keeps since reset() (tddm-hybrid: calls, calls that chose a model proposal);
  // the simulator sums them over scenarios into summary.json's "planner_counters".
  virtual std::map<std::string, double> counters() const { return {}; }
};

}  // namespace tddm::sim
