// tddm-hybrid: the learnt planner proposes, PDM-Closed's scorer chooses. Every planning call solves
// all M anchors to the end, or the `anchors` best scored (infer.keep: no top-score pruning to one;
// both CFG paths fused per anchor as in plain TDDM),
// optionally widens each plan with lateral offsets and speed scalings, and hands them, each with the
// model's probability of its anchor, to sim::PdmClosedPlanner::plan_with, the one selection routine
// that pdm-closed uses too (forecasts, tracker roll-outs, multipliers and weighted terms, emergency
// brake). PDM's own centre-line proposals can join the pool.
#pragma once
#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "infer/planner.h"
#include "sim/pdm_closed.h"

namespace tddm::infer {

struct HybridParams {
  // Defaults chosen on the dev split (docs/simulation.md): the 5 most probable anchors, each also
  // shifted 1 m to either side, 15 proposals as PDM-Closed's.
  int anchors = 5;                            // model plans per call: the K best-scored anchors, 0 all M
  bool centreline = false;                    // add PDM's 15 centre-line proposals
  std::vector<double> lateral_offsets{0.0, -1.0, 1.0};  // m, left positive: copies of each model plan
  std::vector<double> speed_factors{1.0};     // arc length scaled per copy
  // 0: the model's probability only breaks ties between equal scores; w > 0: it is a weighted term
  // beside progress (5), TTC (5) and comfort (2).
  double model_score_weight = 0.0;
  // Each proposal re-timed along its path so that its speed changes by at most accel_max up and
  // decel_max down (m/s^2) from the ego's speed (sim::limit_acceleration); 0: as the model planned.
  double accel_max = 0.0, decel_max = 0.0;
  // Copies of every (widened) model plan driven with PDM's IDM timing along the centreline, aimed at
  // factor x the target (sim::ProposalMix::idm_speed_factors); empty: none. idm_target "plan": the
  // plan's own mean speed; "limit": the lane's speed limit, as PDM's centre-line proposals.
  std::vector<double> idm_speed_factors{};
  std::string idm_target = "plan";
  bool model_timing = true;  // false: only the IDM-timed copies (the model's paths, PDM's timing)
  sim::PdmParams pdm;                         // the scorer's settings (key "pdm", as pdm-closed's)

  static nlohmann::json defaults();
  static HybridParams from_json(const nlohmann::json& config);
};

class HybridPlanner : public sim::Planner {
 public:
  // overrides: infer.key=value for the sampler, anything else for HybridParams (e.g.
  // centreline=true, pdm.speed_factors=[0.5,1.0]).
  HybridPlanner(const std::string& dir, const std::vector<std::string>& overrides = {});
  std::string name() const override { return "tddm-hybrid"; }
  void reset(const data::Scenario& scenario) override;
  sim::Trajectory plan(const data::WorldSnapshot& snapshot) override;
  // calls, model_chosen (calls returning a model proposal), model_top_chosen (... the one of the
  // model's most probable anchor), idm_timed_chosen (... one of its IDM-timed copies), centreline_chosen, braked, stopped, uncomfortable_chosen (calls
  // whose choice failed the scorer's comfort check on its own roll-out).
  std::map<std::string, double> counters() const override { return counters_; }
  const sim::PdmClosedPlanner& scorer() const { return scorer_; }
  const HybridParams& params() const { return p_; }
  // The model's proposals of one call, world frame, widened, with their priors.
  std::vector<sim::ExternalProposal> proposals(const data::WorldSnapshot& snapshot);

 private:
  HybridParams p_;
  std::unique_ptr<TddmPlanner> model_;
  sim::PdmClosedPlanner scorer_;
  std::map<std::string, double> counters_;
};

// Makes `--planner tddm-hybrid --model DIR [key=value ...]` known to the simulator's registry.
void register_hybrid_planner();

}  // namespace tddm::infer
