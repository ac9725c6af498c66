#include "infer/hybrid.h"

#include <algorithm>

#include "data/features.h"
#include "sim/proposals.h"
#include "sim/registry.h"
#include "util/error.h"

namespace tddm::infer {

namespace {

// The sampler's overrides (infer.*) and the rest; the number of anchors kept is the hybrid's key.
void split_overrides(const std::vector<std::string>& all, std::vector<std::string>& sampler, std::vector<std::string>& own) {
  for (const auto& o : all) (o.rfind("inference.", 0) == 0 ? sampler : own).push_back(o);
  for (const auto& o : sampler)
    TDDM_CHECK(o.rfind("inference.keep=", 0) != 0, "planner 'tddm-hybrid': inference.keep is set by the key 'anchors'");
}

}  // namespace

nlohmann::json HybridParams::defaults() {
  HybridParams d;
  return {{"anchors", d.anchors},
          {"centreline", d.centreline},
          {"lateral_offsets", d.lateral_offsets},
          {"speed_factors", d.speed_factors},
          {"model_score_weight", d.model_score_weight},
          {"accel_max", d.accel_max},
          {"decel_max", d.decel_max},
          {"idm_speed_factors", d.idm_speed_factors},
          {"idm_target", d.idm_target},
          {"model_timing", d.model_timing},
          {"pdm", sim::PdmParams::defaults()}};
}

HybridParams HybridParams::from_json(const nlohmann::json& c) {
  HybridParams p;
  p.anchors = c.at("anchors").get<int>();
  TDDM_CHECK(p.anchors >= 0, "planner 'tddm-hybrid': key 'anchors' must be >= 0 (0: all)");
  p.centreline = c.at("centreline").get<bool>();
  p.lateral_offsets = c.at("lateral_offsets").get<std::vector<double>>();
  p.speed_factors = c.at("speed_factors").get<std::vector<double>>();
  p.model_score_weight = c.at("model_score_weight").get<double>();
  p.accel_max = c.at("accel_max").get<double>();
  p.decel_max = c.at("decel_max").get<double>();
  TDDM_CHECK(p.accel_max >= 0 && p.decel_max >= 0 && (p.accel_max > 0) == (p.decel_max > 0),
             "planner 'tddm-hybrid': keys 'accel_max' and 'decel_max' must both be > 0, or both 0 (off)");
  p.idm_speed_factors = c.at("idm_speed_factors").get<std::vector<double>>();
  for (double f : p.idm_speed_factors)
    TDDM_CHECK(f > 0, "planner 'tddm-hybrid': key 'idm_speed_factors' holds ", f, ", must be > 0");
  p.idm_target = c.at("idm_target").get<std::string>();
  TDDM_CHECK(p.idm_target == "plan" || p.idm_target == "limit", "planner 'tddm-hybrid': key 'idm_target' is '",
             p.idm_target, "', must be 'plan' or 'limit'");
  p.model_timing = c.at("model_timing").get<bool>();
  TDDM_CHECK(p.model_timing || !p.idm_speed_factors.empty(),
             "planner 'tddm-hybrid': model_timing=false needs idm_speed_factors (the pool would be empty)");
  p.pdm = sim::PdmParams::from_json(c.at("pdm"));
  TDDM_CHECK(!p.lateral_offsets.empty() && !p.speed_factors.empty(),
             "planner 'tddm-hybrid': keys 'lateral_offsets' and 'speed_factors' need at least one value");
  for (double f : p.speed_factors) TDDM_CHECK(f > 0, "planner 'tddm-hybrid': key 'speed_factors' holds ", f, ", must be > 0");
  TDDM_CHECK(p.model_score_weight >= 0, "planner 'tddm-hybrid': key 'model_score_weight' must be >= 0");
  return p;
}

HybridPlanner::HybridPlanner(const std::string& dir, const std::vector<std::string>& overrides) {
  std::vector<std::string> sampler, own;
  split_overrides(overrides, sampler, own);
  p_ = HybridParams::from_json(sim::planner_config(HybridParams::defaults(), own, "tddm-hybrid"));
  sampler.push_back("inference.keep=" + std::to_string(p_.anchors));
  model_ = std::make_unique<TddmPlanner>(dir, sampler);
  scorer_ = sim::PdmClosedPlanner(p_.pdm);
}

void HybridPlanner::reset(const data::Scenario& scenario) {
  scorer_.reset(scenario);
  counters_.clear();
}

std::vector<sim::ExternalProposal> HybridPlanner::proposals(const data::WorldSnapshot& snapshot) {
  const PlanOutput out = model_->plan_sample(data::build_scene(snapshot));
  const data::Pose ego_pose = snapshot.ego().pose();
  std::vector<sim::ExternalProposal> pool;
  for (size_t m = 0; m < out.proposals.size(); ++m) {
    const sim::Trajectory plan = world_trajectory(out.proposals[m], ego_pose);
    for (double offset : p_.lateral_offsets)
      for (double factor : p_.speed_factors) {
        sim::Trajectory copy = sim::widen_proposal(plan, ego_pose, offset, factor);
        if (p_.accel_max > 0) copy = sim::limit_acceleration(copy, ego_pose, snapshot.ego().vx, p_.accel_max, p_.decel_max);
        pool.push_back({std::move(copy), out.proposal_probability[m]});
      }
  }
  return pool;
}

sim::Trajectory HybridPlanner::plan(const data::WorldSnapshot& snapshot) {
  const std::vector<sim::ExternalProposal> pool = proposals(snapshot);
  const sim::ProposalMix mix{p_.centreline, p_.model_score_weight, p_.idm_speed_factors, p_.idm_target == "plan", p_.model_timing};
  const sim::Trajectory plan = scorer_.plan_with(snapshot, pool, mix);
  counters_["calls"] += 1;
  const int chosen = scorer_.chosen();
  // The scored proposal returned; none after a stop or a brake, or off the lane graph (where `chosen`
  // indexes the pool itself).
  const sim::PdmProposal* picked =
      chosen >= 0 && !scorer_.proposals().empty() ? &scorer_.proposals()[size_t(chosen)] : nullptr;
  // Calls whose choice fails the comfort check on its own roll-out (with the ego's recent past).
  if (picked && picked->metric.comfort == 0) counters_["uncomfortable_chosen"] += 1;
  if (scorer_.braked()) counters_["braked"] += 1;
  else if (chosen < 0) counters_["stopped"] += 1;
  else if (!picked || picked->source >= 0) {
    counters_["model_chosen"] += 1;
    if (picked && picked->timing >= 0) counters_["idm_timed_chosen"] += 1;
    // The model's own first choice (its most probable anchor, any widening copy)?
    double top = 0;
    for (const auto& p : pool) top = std::max(top, p.prior);
    const double prior = picked ? picked->prior : pool[size_t(chosen)].prior;
    if (prior == top) counters_["model_top_chosen"] += 1;
  } else {
    counters_["centreline_chosen"] += 1;
  }
  return plan;
}

void register_hybrid_planner() {
  sim::register_planner("tddm-hybrid", [](const sim::PlannerArgs& a) -> std::unique_ptr<sim::Planner> {
    TDDM_CHECK(!a.model_dir.empty(), "planner 'tddm-hybrid' needs --model DIR (a folder written by tddm export)");
    return std::make_unique<HybridPlanner>(a.model_dir, a.overrides);
  });
}

}  // namespace tddm::infer
