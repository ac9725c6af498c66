// TDDM's training objective (the paper's Algorithm 1): anchor label k*, grouped
// timesteps (independent per group, or shared), fresh Gaussian noise on every anchor, the L1 +
// continuity + BCE loss on the model's clean-trajectory and score predictions.
#pragma once
#include <vector>

#include "data/loader.h"
#include "nn/diffusion.h"
#include "nn/model.h"
#include "train/config.h"
#include "util/rng.h"

namespace tddm::train {

using nn::Var;

// What one step feeds the model besides the scene.
struct NoisedInputs {
  std::vector<int64_t> label;  // [B] k*: the anchor nearest to the ground truth (L2 over x, y)
  std::vector<float> t;        // [B * M * G] timestep of each anchor's group (the same for all anchors)
  std::vector<float> noisy;    // [B, M, 80, 4] alpha_t anchor + sigma_t eps
};

struct LossTerms {
  Var total;
  double l1 = 0, continuity = 0, bce = 0;
  double kept_slot = 0;  // the loss.kept_slot term before its weight (0 when off)
  double accuracy = 0;  // share of samples whose top logit is k*
};

class Objective {
 public:
  // anchors: [M, 80, 4] normalized (x, y, cos, sin); current_pose: the normalized (0, 0, heading 0).
  Objective(const TrainConfig& cfg, std::vector<float> anchors, std::vector<float> current_pose);

  int64_t anchors() const { return M_; }
  const std::vector<float>& anchor_values() const { return anchors_; }
  // k* of each sample of the batch.
  std::vector<int64_t> labels(const data::SceneBatch& b) const;
  // Draws timesteps and noise for a batch from rng.
  NoisedInputs noise(const data::SceneBatch& b, Rng& rng) const;
  // Every group of every anchor at the same t (e.g. t_max: the unconditional path's first call).
  NoisedInputs noise_at(const data::SceneBatch& b, double t, Rng& rng) const;
  // The loss of the model's outputs against the batch's ground truth.
  LossTerms loss(nn::Context& ctx, const nn::DecoderOutput& out, const data::SceneBatch& b, const NoisedInputs& in) const;
  // Ground truth per segment with its overlap point: [B, N (L + 1), 4] (the current pose first).
  std::vector<float> segment_targets(const data::SceneBatch& b) const;

 private:
  void noise_anchors(NoisedInputs& in, int64_t B, Rng& rng) const;
  Var channel_weighted_l1(nn::Context& ctx, Var pred, const std::vector<float>& target) const;
  Var kept_slot_l1(nn::Context& ctx, const nn::DecoderOutput& out, const std::vector<int64_t>& top,
                   const std::vector<int64_t>& label, const std::vector<float>& target) const;

  nn::VpSchedule sched_;
  ObjectiveConfig obj_;
  int64_t M_, N_, G_, L_;
  std::vector<float> anchors_, current_;
};

}  // namespace tddm::train
