#include "infer/planner.h"

#include <algorithm>
#include <cmath>

#include "data/batch.h"
#include "data/features.h"
#include "sim/registry.h"
#include "util/error.h"

namespace tddm::infer {

TddmPlanner::TddmPlanner(const std::string& dir, const std::vector<std::string>& overrides)
    : folder_(load_model_folder(dir, overrides)) {
  sampler_ = std::make_unique<Sampler>(*folder_.model, folder_.anchors.normalized(folder_.stats), folder_.sampler);
  noise_ = SamplerNoise::draw(folder_.sampler.seed, 2, folder_.model_config.decoder.anchors, folder_.model_config.future);
}

std::vector<data::Pose> TddmPlanner::to_poses(const float* normalized) const {
  const int T = folder_.model_config.future;
  std::vector<float> xyh(size_t(T) * 3);
  folder_.stats.denormalize_trajectory(normalized, size_t(T), xyh.data());
  std::vector<data::Pose> out(static_cast<size_t>(T));
  for (int t = 0; t < T; ++t) out[t] = {xyh[t * 3], xyh[t * 3 + 1], xyh[t * 3 + 2]};
  return out;
}

PlanOutput TddmPlanner::plan_sample(const data::SceneSample& raw, const std::vector<int>* forced_kept) {
  data::SceneBatch batch = data::empty_batch(1);
  data::SceneSample s = raw;
  data::put_sample(batch, 0, s, folder_.stats, 0, false, input_rules());  // normalized as in training
  tape_.reset();
  ag::NoGradGuard<float> guard(tape_);
  nn::Context ctx{tape_, folder_.model->params()};
  nn::Encoded enc = folder_.model->encode(ctx, nn::scene_inputs(batch));
  nn::Decoder::Cache cache = folder_.model->precompute(ctx, enc);  // once per planning call
  PlanOutput out;
  out.trace = sampler_->sample(ctx, enc, cache, noise_, forced_kept);
  const int64_t W = int64_t(folder_.model_config.future) * 4;
  const SamplerCall& first = out.trace.calls.front();
  const int rows = out.trace.rows;
  // One plan to show: the only row, or (keep != 1) row 0, the best-scored anchor on the last path.
  out.plan = to_poses(out.trace.final_traj.data());
  for (const auto& p : out.trace.path_traj) out.path_plans.push_back(to_poses(p.data()));
  // Proposals: every row's fused plan with its anchor's probability (softmax of the first call's
  // scores on the last path, the conditional one).
  const int64_t M = int64_t(first.logits.size()) / out.trace.paths;
  const float* lg = &first.logits[size_t((out.trace.paths - 1) * M)];
  const double top = *std::max_element(lg, lg + M);
  double sum = 0;
  for (int64_t m = 0; m < M; ++m) sum += std::exp(double(lg[m]) - top);
  for (int r = 0; r < rows; ++r) {
    const int64_t anchor = rows == 1 ? out.trace.kept_anchor.back() : out.trace.row_anchor[size_t(r)];
    out.proposals.push_back(r == 0 ? out.plan : to_poses(&out.trace.final_traj[size_t(r * W)]));
    out.proposal_probability.push_back(std::exp(double(lg[anchor]) - top) / sum);
  }
  out.kept_anchor = out.trace.kept_anchor;
  out.first_scores = first.logits;
  for (size_t r = 0; r < first.logits.size(); ++r) out.first_predictions.push_back(to_poses(&first.x0[r * W]));
  last_ = out;
  return out;
}

sim::Trajectory world_trajectory(const std::vector<data::Pose>& plan, const data::Pose& ego_pose) {
  const data::Frame ego(ego_pose);
  sim::Trajectory traj;
  for (size_t t = 0; t < plan.size(); ++t) {
    traj.t.push_back(0.1 * double(t + 1));
    traj.poses.push_back(ego.to_world(plan[t]));
  }
  return traj;
}

sim::Trajectory TddmPlanner::plan(const data::WorldSnapshot& snapshot) {
  return world_trajectory(plan_sample(data::build_scene(snapshot)).plan, snapshot.ego().pose());
}

void register_tddm_planner() {
  sim::register_planner("tddm", [](const sim::PlannerArgs& a) -> std::unique_ptr<sim::Planner> {
    TDDM_CHECK(!a.model_dir.empty(), "planner 'tddm' needs --model DIR (a folder written by tddm export)");
    return std::make_unique<TddmPlanner>(a.model_dir, a.overrides);
  });
}

}  // namespace tddm::infer
