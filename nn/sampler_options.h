// The sampler's settings (infer/sampler.h runs them): declared once here, below both the trainer,
// which stores every one of them with a run (config key "inference"), and the planner, which reads
// them from a model folder's config.json and from `inference.KEY=value` overrides.
#pragma once
#include <cstdint>
#include <string>

#include "util/fields.h"

namespace tddm::nn {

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

  // Every key, its member and its range.
  static const Fields<SamplerOptions>& fields();
  // From JSON over the defaults; unknown keys, wrong types and bad ranges are errors naming
  // `prefix` + key in `where`.
  static SamplerOptions from_json(const json& j, const std::string& where, const std::string& prefix = "");
  json to_json() const { return fields().write(*this); }
  // Every range, also those that involve two keys (t_min < t_max, t_far <= t_max).
  void check(const std::string& where, const std::string& prefix = "") const;
};

}  // namespace tddm::nn
