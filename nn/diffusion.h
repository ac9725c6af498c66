// The VP linear noise schedule of Diffusion Planner and TDDM (beta from 0.1 to 20 over t in [0, 1]) and the
// log-SNR quantities DPM-Solver++ needs (section 4). Shared by the trainer and the sampler.
#pragma once
#include <cmath>

namespace tddm::nn {

struct VpSchedule {
  double beta_min = 0.1, beta_max = 20.0;

  // log alpha_t = -t^2 (beta_max - beta_min) / 4 - beta_min t / 2
  double log_alpha(double t) const { return -t * t * (beta_max - beta_min) / 4.0 - beta_min * t / 2.0; }
  double alpha(double t) const { return std::exp(log_alpha(t)); }
  double sigma(double t) const { return std::sqrt(std::max(0.0, 1.0 - std::exp(2.0 * log_alpha(t)))); }
  // lambda_t = log(alpha_t / sigma_t)
  double lambda(double t) const { return log_alpha(t) - std::log(sigma(t)); }
  // The t with lambda(t) = lam: with Lm = log(exp(-2 lam) + 1), t = 2 Lm / (b0 + sqrt(b0^2 + 2 (b1 - b0) Lm)).
  double t_of_lambda(double lam) const {
    const double lm = std::log1p(std::exp(-2.0 * lam));
    return 2.0 * lm / (beta_min + std::sqrt(beta_min * beta_min + 2.0 * (beta_max - beta_min) * lm));
  }
};

}  // namespace tddm::nn
