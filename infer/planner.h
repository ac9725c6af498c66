// The learnt planner end to end, behind the simulator's planner interface: world snapshot -> feature
// builder -> normalization -> sampler -> de-normalization -> ego frame to world frame, 8 s at 10 Hz with
// headings. It also keeps what it saw for inspection: every anchor's first-call score and prediction.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "data/augment.h"
#include "data/scene.h"
#include "infer/model_folder.h"
#include "infer/sampler.h"
#include "sim/planner.h"

namespace tddm::infer {

struct PlanOutput {
  std::vector<data::Pose> plan;                       // 80 rear-axle poses, ego frame (t = 0.1 ... 8.0 s)
  // Every kept row's fused plan (one with TDDM's pruning; infer.keep=K: the K best-scored anchors,
  // best first), ego frame, and its anchor's probability (softmax of the first call's scores on the
  // conditional path, or the only path); `plan` is the first of them.
  std::vector<std::vector<data::Pose>> proposals;
  std::vector<double> proposal_probability;
  std::vector<std::vector<data::Pose>> path_plans;    // per CFG path, ego frame
  std::vector<float> first_scores;                    // per path x M anchors: the first call's logits
  std::vector<std::vector<data::Pose>> first_predictions;  // per path x M anchors, ego frame
  std::vector<int> kept_anchor;                       // per path
  SampleTrace trace;                                  // normalized, call by call
};

class TddmPlanner : public sim::Planner {
 public:
  // dir: a model folder (tddm export); overrides: infer.key=value for the sampler.
  TddmPlanner(const std::string& dir, const std::vector<std::string>& overrides = {});
  std::string name() const override { return "tddm"; }
  sim::Trajectory plan(const data::WorldSnapshot& snapshot) override;
  // Plans from raw scene tensors (the feature builder's output, or a dataset sample).
  PlanOutput plan_sample(const data::SceneSample& raw, const std::vector<int>* forced_kept = nullptr);
  const PlanOutput& last() const { return last_; }
  const ModelFolder& folder() const { return folder_; }
  // What the model sees of a sample (its config's encoder.ego_state_min_speed, encoder.ego_route_pose).
  data::InputRules input_rules() const {
    return {folder_.model_config.encoder.ego_state_min_speed, folder_.model_config.encoder.ego_route_pose};
  }
  // The noise of every call (fixed: the same scene gives the same plan); replaceable for tests.
  SamplerNoise& noise() { return noise_; }
  const SamplerNoise& noise_view() const { return noise_; }

 private:
  std::vector<data::Pose> to_poses(const float* normalized) const;

  ModelFolder folder_;
  std::unique_ptr<Sampler> sampler_;
  SamplerNoise noise_;
  ag::Tape<float> tape_;
  PlanOutput last_;
};

// An ego-frame plan (t = 0.1 ... 8.0 s at 10 Hz) as the simulator's world-frame trajectory.
sim::Trajectory world_trajectory(const std::vector<data::Pose>& plan, const data::Pose& ego_pose);

// Makes `--planner tddm --model DIR [infer.key=value ...]` known to the simulator's registry.
void register_tddm_planner();

}  // namespace tddm::infer
