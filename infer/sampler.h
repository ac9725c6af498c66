// TDDM's sampler (the paper's section 4.2; docs/training.md, Inference): DPM-Solver++ over the
// anchors with top-score pruning and asymmetric temporal classifier-free guidance.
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
#include "nn/sampler_options.h"

namespace tddm::infer {

// The settings (every key, default and range): nn/sampler_options.h.
using SamplerOptions = nn::SamplerOptions;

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
