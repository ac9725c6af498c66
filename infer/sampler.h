// TDDM's sampler (spec section 4): DPM-Solver++ over the anchors with top-score pruning and
// asymmetric temporal classifier-free guidance.
//
// Two paths share one batched forward per step. Unconditional: every group starts at t_max.
// Conditional: the near-term groups (the first G/2) start at t_max, the far-term groups are held at the
// weakly noised anchor (t_far, noise drawn once) and only the near-term groups are advanced. After the
// first call each path keeps its top-scored anchor (its solver history gathered to it), so later
// calls propagate one trajectory per path. Fusion: final = uncond + w (cond - uncond), once on the two
// final trajectories (or at every step). asymmetric_cfg off (or G < 2): the unconditional path alone.
#pragma once
#include <string>
#include <vector>

#include "nn/diffusion.h"
#include "nn/model.h"

namespace tddm::infer {

struct SamplerOptions {
  int steps = 2;
  int order = 2;              // 1: first-order steps only
  double t_max = 1.0, t_min = 1e-3;
  double t_far = 1e-3;        // the conditional path's far-term timestep
  double cfg_scale = 1.25;    // w
  bool asymmetric_cfg = true;
  bool fuse_every_step = false;
  bool shared_anchor = false;  // both paths keep the anchor with the best mean score of the two paths
  // The conditional path's far-term part of its final trajectory: the last model prediction for it
  // ("prediction") or the held, weakly noised anchor ("anchor").
  std::string far_term = "prediction";
  // A path's final trajectory: "denoised", the last step's data estimate D (the limit t -> 0 of that
  // step's update), or "state", the solver's state at t_min. The state keeps sigma(t_min) = 0.0105 of
  // the initial noise, about 0.3 m per coordinate with x's std of 30 m: a point-to-point zigzag the
  // tracker steers after.
  std::string final = "denoised";
  uint64_t seed = 0;
  // Anchors kept per path after the first call: 1 is TDDM's top-score pruning; K > 1 keeps the K
  // best scored on the conditional path (the same K on both paths, fused per anchor), 0 every anchor,
  // for planners that choose among the plans themselves (tddm-hybrid).
  int keep = 1;

  // From {"steps", "order", "t_max", "t_min", "t_far", "cfg_scale", "asymmetric_cfg", "fuse_every_step",
  // "shared_anchor", "far_term", "final", "seed", "keep"}; unknown keys are errors naming `where`.
  static SamplerOptions from_json(const json& j, const std::string& where);
  json to_json() const;
};

// What one model call saw and said (rows = paths x anchors still alive, path-major).
struct SamplerCall {
  double t = 0;
  std::vector<float> x;       // [rows, 80, 4] the noisy inputs
  std::vector<float> t_in;    // [rows, G]
  std::vector<float> x0;      // [rows, 80, 4] the model's clean plans (overlap points dropped)
  std::vector<float> logits;  // [rows]
  std::vector<int> kept;      // per path: the row (within the path) kept after this call
};

struct SampleTrace {
  int paths = 1;
  int rows = 1;                            // trajectories per path: 1, or the kept anchors (keep != 1)
  std::vector<int64_t> row_anchor;         // keep != 1: the anchor of each row, best scored first
  std::vector<float> final_traj;           // [rows, 80, 4] normalized, fused
  std::vector<std::vector<float>> path_traj;  // per path [rows, 80, 4]
  std::vector<int> kept_anchor;            // per path: the anchor kept at the first call
  std::vector<SamplerCall> calls;
};

// The noise of a planning call: per path [M, 80, 4] (the conditional path's far-term entries are the
// held noise).
struct SamplerNoise {
  std::vector<std::vector<float>> eps;
  static SamplerNoise draw(uint64_t seed, int paths, int64_t anchors, int64_t points);
};

class Sampler {
 public:
  // anchors: [M, 80, 4] normalized.
  Sampler(const nn::TddmModel& model, std::vector<float> anchors, SamplerOptions opt);
  const SamplerOptions& options() const { return opt_; }
  int paths() const;
  // Samples one scene (enc.batch() == 1). forced_kept (tests, the PyTorch round trip): per path the
  // anchor to keep at the first call instead of the top-scored one.
  SampleTrace sample(nn::Context& ctx, const nn::Encoded& enc, const nn::Decoder::Cache& cache, const SamplerNoise& noise,
                     const std::vector<int>* forced_kept = nullptr) const;

 private:
  const nn::TddmModel& model_;
  std::vector<float> anchors_;
  SamplerOptions opt_;
  nn::VpSchedule sched_;
};

}  // namespace tddm::infer
