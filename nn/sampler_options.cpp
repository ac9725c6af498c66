#include "nn/sampler_options.h"

namespace tddm::nn {

const Fields<SamplerOptions>& SamplerOptions::fields() {
  using S = SamplerOptions;
  static const Fields<S> f = Fields<S>()
                                 .add("steps", &S::steps, at_least(1))
                                 .add("order", &S::order, within(1, 2))
                                 .add("t_max", &S::t_max, within(0.0, 1.0))
                                 .add("t_min", &S::t_min, finite_positive())
                                 .add("t_far", &S::t_far, finite_positive())
                                 .add("cfg_scale", &S::cfg_scale)
                                 .add("asymmetric_cfg", &S::asymmetric_cfg)
                                 .add("fuse_every_step", &S::fuse_every_step)
                                 .add("shared_anchor", &S::shared_anchor)
                                 .add("far_term", &S::far_term, one_of({"prediction", "anchor"}))
                                 .add("final", &S::final, one_of({"denoised", "state"}))
                                 .add("seed", &S::seed)
                                 .add("keep", &S::keep, at_least(0));
  return f;
}

namespace {

void check_pairs(const SamplerOptions& o, const std::string& where, const std::string& prefix) {
  TDDM_CHECK(o.t_min < o.t_max, where, ": keys '", prefix, "t_min' < '", prefix, "t_max' <= 1 required");
  TDDM_CHECK(o.t_far <= o.t_max, where, ": key '", prefix, "t_far' must lie in (0, t_max]");
  TDDM_CHECK(std::isfinite(o.cfg_scale), where, ": key '", prefix, "cfg_scale' must be a number");
}

}  // namespace

SamplerOptions SamplerOptions::from_json(const json& j, const std::string& where, const std::string& prefix) {
  SamplerOptions o = fields().read(j, where, prefix);  // checks each key's range
  check_pairs(o, where, prefix);
  return o;
}

void SamplerOptions::check(const std::string& where, const std::string& prefix) const {
  fields().check(*this, where, prefix);
  check_pairs(*this, where, prefix);
}

}  // namespace tddm::nn
