// Open-loop evaluation on scene-tensor samples: displacement errors at 2, 4 and 8 s, miss rate, collisions
// with the logged agents and off-lane rate, per scenario type, for TDDM and two references (constant
// velocity, and the anchor nearest to the constant-velocity extrapolation).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "data/anchors.h"
#include "data/geometry.h"
#include "data/scene.h"
#include "util/config.h"

namespace tddm::infer {

struct OpenLoopMetrics {
  int count = 0;
  double ade2 = 0, ade4 = 0, ade8 = 0, fde2 = 0, fde4 = 0, fde8 = 0;
  double miss = 0;       // share with FDE at 8 s > 2 m
  double collision = 0;  // share whose plan overlaps a logged agent's future box
  double off_lane = 0;   // share with a plan point outside every lane polygon of the sample
  // Anchor classification (TDDM rows only): share of samples whose kept anchor (first path; last
  // path, the conditional one under asymmetric CFG) is the anchor nearest to the expert's future.
  int anchor_count = 0;
  double anchor_first = 0, anchor_last = 0;
  void add(const OpenLoopMetrics& o);
  OpenLoopMetrics mean() const;
};

// The metrics of one plan (80 ego-frame rear-axle poses) against a raw sample.
OpenLoopMetrics score_plan(const std::vector<data::Pose>& plan, const data::SceneSample& s, double ego_length = 5.176,
                           double ego_width = 2.297, double rear_axle_to_center = 1.461);

// Constant velocity from the sample's current ego state.
std::vector<data::Pose> constant_velocity_plan(const data::SceneSample& s);
// The anchor (metres) nearest to a plan in L2 over (x, y), and its index.
std::vector<data::Pose> nearest_anchor(const data::Anchors& anchors, const std::vector<data::Pose>& plan);
int nearest_anchor_index(const data::Anchors& anchors, const std::vector<data::Pose>& plan);
// The expert's logged future of a sample (80 rear-axle poses, ego frame).
std::vector<data::Pose> expert_future(const data::SceneSample& s);

struct OpenLoopTable {
  // planner -> type -> metrics ("all" for every sample)
  std::map<std::string, std::map<std::string, OpenLoopMetrics>> rows;
  std::string markdown() const;
  json to_json() const;
};

// An open-loop evaluation of a model folder over a scenes file: the table (rows tddm,
// constant-velocity, cv-nearest-anchor, expert-nearest-anchor; columns all and each type or
// scenario) and every evaluated sample's plan beside the expert's. Samples 0, every, 2 every, ...
// below max_samples (0: all); one planner per job, the same numbers for any job count.
struct OpenLoopOptions {
  int jobs = 1;
  int64_t max_samples = 0;
  int64_t every = 1;
  bool by_scenario = false;  // columns per scenario id instead of per type (recorded scenes: "unlabelled")
  std::vector<std::string> overrides;  // sampler keys, inference.KEY=VALUE
};

struct OpenLoopRun {
  OpenLoopTable table;
  int64_t evaluated = 0;
  struct Sample {
    int64_t index = 0;  // in the scenes file
    std::string scenario_id;
    int64_t frame = 0;
    std::vector<data::Pose> plan, expert;
  };
  std::vector<Sample> samples;  // in sample order
  // One line per sample and future step: plan beside expert (ego frame, metres).
  std::string plans_csv() const;
};

OpenLoopRun evaluate_open_loop(const std::string& model, const std::string& scenes, const OpenLoopOptions& opt);

}  // namespace tddm::infer
